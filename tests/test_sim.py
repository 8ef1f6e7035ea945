import math

import pytest
import torch

from torch_mppi import MPPI, GaussianNoise, evaluate, mismatched, simulate, swingup_cost
from torch_mppi.metrics import swingup_time
from torch_mppi.sim import Episode
from torch_mppi.systems import Acrobot, CartPole, Pendulum


def swingup_controller(model, std, K=256, seed=0, state=None):
    return MPPI(model, swingup_cost(model, state=state), GaussianNoise(model.nu, std=std), num_samples=K,
                horizon=10, dt=0.05, control_dt=0.01, lambda_=0.1, temperature="relative",
                information_cost=False, seed=seed)


@pytest.mark.slow
def test_cartpole_swings_up_with_perturbations():
    model = CartPole(u_max=50.0)
    ctrl = swingup_controller(model, std=20.0, state=[1.0, 0.0, 0.0, 0.0])
    plant = mismatched(model, 0.1)
    ep = simulate(ctrl, plant, model.hanging().expand(2, 4), 4.0, control_noise_std=1.0, seed=0)
    m = evaluate(plant, ep)
    assert bool(m["success"].all()), m["swingup_time"]
    assert float(ep.commands.abs().max()) <= 50.0


@pytest.mark.slow
def test_acrobot_swings_up_with_perturbations():
    model = Acrobot(u_max=20.0)
    ctrl = swingup_controller(model, std=3.0)
    plant = mismatched(model, 0.1)
    ep = simulate(ctrl, plant, model.hanging().expand(2, 4), 5.5, control_noise_std=1.0, seed=0)
    m = evaluate(plant, ep)
    assert bool(m["success"].all()), m["swingup_time"]
    assert float(m["swingup_time"].max()) < 4.5
    assert float(ep.commands.abs().max()) <= 20.0


def test_same_seed_gives_the_identical_episode():
    model = Pendulum(dtype=torch.float64)
    runs = []
    for _ in range(2):
        ctrl = swingup_controller(model, std=2.0, K=32, seed=7)
        runs.append(simulate(ctrl, mismatched(model, 0.1), model.hanging(), 0.3, control_noise_std=0.5,
                             process_noise_std=0.1, seed=3))
    a, b = runs
    for name in ("states", "commands", "applied", "costs"):
        assert torch.equal(getattr(a, name), getattr(b, name)), name
    other = simulate(swingup_controller(model, std=2.0, K=32, seed=8), model, model.hanging(), 0.3)
    assert not torch.equal(a.commands, other.commands)


def test_episode_arrays_and_control_noise():
    model = Pendulum(dtype=torch.float64)
    ctrl = swingup_controller(model, std=2.0, K=16)
    ep = simulate(ctrl, model, model.hanging().expand(3, 2), 0.5, control_noise_std=2.0, seed=1)
    T = 50
    assert ep.states.shape == (3, T + 1, 2) and ep.commands.shape == (3, T, 1) and ep.costs.shape == (3, T)
    assert ep.time.shape == (T + 1,) and ep.compute_time.shape == (T,)
    assert set(ep.diagnostics) >= {"ess", "free_energy", "min_cost", "mean_cost", "clamped", "nonfinite"}
    assert ep.diagnostics["ess"].shape == (3, T)
    noise = (ep.applied - ep.commands).flatten()
    assert float(noise.std()) == pytest.approx(2.0, rel=0.15)


def test_mismatch_scales_masses_and_their_inertias():
    model = Acrobot(dtype=torch.float64)
    plant = mismatched(model, 0.1)
    assert float(plant.m1) == pytest.approx(1.1) and float(plant.I2) == pytest.approx(1.1 / 3)
    assert float(plant.l1) == 1.0
    drawn = mismatched(model, 0.2, mode="uniform", batch_shape=(50,), generator=torch.Generator().manual_seed(0))
    assert drawn.m2.shape == (50,) and float((drawn.m2 - 1).abs().max()) <= 0.2
    with pytest.raises(ValueError, match="mismatch parameter 'mass'"):
        mismatched(model, 0.1, names=["mass"])


def fake_episode(heights_up):
    """An acrobot episode whose state is upright exactly where ``heights_up`` is True."""
    model = Acrobot(dtype=torch.float64)
    up = torch.tensor(heights_up)
    states = torch.where(up[:, None], model.upright(), model.hanging())
    T = len(heights_up) - 1
    zeros = torch.zeros(T, 1, dtype=torch.float64)
    return model, Episode(time=torch.arange(T + 1, dtype=torch.float64) * 0.5, states=states, commands=zeros,
                          applied=zeros, costs=torch.zeros(T, dtype=torch.float64), dt=0.5)


def test_success_and_swingup_time_follow_the_conventions():
    model, ep = fake_episode([False, True, False, True, True, True, True])  # t = 0 .. 3 s
    assert float(swingup_time(model, ep)) == 1.5
    assert bool(evaluate(model, ep)["success"])
    model, ep = fake_episode([False, True, True, True, True, True, False])
    assert math.isnan(float(swingup_time(model, ep))) and not bool(evaluate(model, ep)["success"])
    model, ep = fake_episode([False, False, False, False, False, True, True])  # up only for the last 0.5 s
    assert float(swingup_time(model, ep)) == 2.5 and not bool(evaluate(model, ep)["success"])


def test_energy_and_effort_integrals():
    model = Pendulum(dtype=torch.float64)
    T, dt = 10, 0.1
    states = torch.zeros(T + 1, 2, dtype=torch.float64)
    states[:, 1] = 2.0  # thetadot = 2
    u = torch.full((T, 1), 3.0, dtype=torch.float64)
    ep = Episode(time=torch.arange(T + 1, dtype=torch.float64) * dt, states=states, commands=u, applied=u,
                 costs=torch.zeros(T, dtype=torch.float64), dt=dt)
    m = evaluate(model, ep)
    assert float(m["energy"]) == pytest.approx(3.0 * 2.0 * T * dt)
    assert float(m["effort"]) == pytest.approx(9.0 * T * dt)
    assert float(m["smoothness"]) == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [({"duration": 0.0}, "duration=0.0"), ({"duration": 1.0, "dt": -0.01}, "dt=-0.01"),
     ({"duration": 1.0, "control_noise_std": -1.0}, "control_noise_std=-1.0")],
)
def test_bad_episode_settings_are_refused(kwargs, match):
    model = Pendulum()
    with pytest.raises(ValueError, match=match):
        simulate(swingup_controller(model, std=1.0, K=4), model, model.hanging(), **kwargs)


def test_wilson_interval_and_aggregate():
    from torch_mppi.metrics import aggregate, wilson_interval

    lo, hi = wilson_interval(19, 20)
    assert lo == pytest.approx(0.7639, abs=1e-3) and hi == pytest.approx(0.9911, abs=1e-3)  # textbook values
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    per = {"success": torch.tensor([True, False, True, True]),
           "swingup_time": torch.tensor([3.0, float("nan"), 5.0, 4.0]),
           "energy": torch.tensor([1.0, 2.0, 3.0, 4.0]), "effort": torch.ones(4), "smoothness": torch.zeros(4),
           "cost": torch.tensor([1.0, 1.0, 1.0, 5.0])}
    agg = aggregate(per)
    assert agg["episodes"] == 4 and agg["successes"] == 3 and agg["success"] == 0.75
    assert agg["swingup_time"] == 4.0 and agg["swingup_time_worst"] == 5.0
    assert agg["energy"] == 2.5 and agg["cost"] == 2.0
    assert agg["success_ci95"] == list(wilson_interval(3, 4))
