"""Faults injected into the model and the cost: every controller's command stays finite, the faulty samples are
counted, and where every sample fails the previous plan is kept."""

import math
import warnings

import pytest
import torch

from torch_mppi import GaussianNoise, swingup_cost
from torch_mppi.controllers import CONTROLLERS
from torch_mppi.faults import FaultyModel, OverflowingCost, sample_mask
from torch_mppi.systems import CartPole

K = 64
VARIANTS = ["mppi", "predictive_sampling", "cem", "smooth_mppi", "log_mppi", "tsallis_mppi"]


def make(name, model, cost, dtype=torch.float64, compile=False):
    return CONTROLLERS[name](model, cost, GaussianNoise(1, std=10.0, dtype=dtype), num_samples=K, horizon=4, dt=0.05,
                             control_dt=0.01, integrator="euler", seed=3, compile=compile)


def check(ctrl, expected_bad, commands=3):
    x = torch.tensor([[0.0, 0.0, 0.2, 0.0], [0.1, 0.0, 3.0, 0.1]], dtype=ctrl.model.dtype)
    for _ in range(commands):
        before = ctrl.plan
        u, info = ctrl.command(x)
        assert torch.isfinite(u).all() and torch.isfinite(ctrl.plan).all()
        assert info.nonfinite.tolist() == [expected_bad] * 2
        if expected_bad == K:
            assert info.kept_plan.tolist() == [1, 1]
            if before is not None:
                torch.testing.assert_close(u, before[:, 0])  # the previous plan's first control
        else:
            assert info.kept_plan.tolist() == [0, 0]
    return ctrl


@pytest.mark.parametrize("name", VARIANTS)
@pytest.mark.parametrize("share, value", [(0.01, math.nan), (0.5, math.nan), (0.5, math.inf), (1.0, math.nan)])
def test_a_model_that_goes_non_finite_in_some_samples(name, share, value):
    base = CartPole(dtype=torch.float64)
    model = FaultyModel(base, share, K, value=value)
    check(make(name, model, swingup_cost(base)), int(sample_mask(K, share).sum()))


@pytest.mark.parametrize("name", VARIANTS)
def test_a_cost_that_overflows(name):
    base = CartPole(dtype=torch.float32)
    cost = OverflowingCost(swingup_cost(base), 0.5, K)
    check(make(name, base, cost, dtype=torch.float32), K // 2)


def test_a_model_that_raises_is_not_hidden():
    base = CartPole(dtype=torch.float64)
    ctrl = make("mppi", FaultyModel(base, 0.0, K, raises=True), swingup_cost(base))
    with pytest.raises(RuntimeError, match="injected fault"):
        ctrl.command(base.hanging())


@pytest.mark.compile
@pytest.mark.parametrize("name", ["mppi", "cem"])
def test_compiled_commands_survive_half_non_finite_samples(name):
    base = CartPole(dtype=torch.float64)
    model = FaultyModel(base, 0.5, K)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no fallback to eager
        ctrl = check(make(name, model, swingup_cost(base), compile=True), K // 2)
    assert ctrl.compiled


def test_a_plant_that_diverges_ends_the_episode_and_keeps_every_step():
    from torch_mppi import MPPI, simulate
    from torch_mppi.costs import ControlQuadratic
    from torch_mppi.systems import LinearSystem

    A, B = torch.tensor([[300.0]]), torch.tensor([[1.0]])  # x grows as exp(300 t): float32 overflows in 0.3 s
    model = LinearSystem(A, B)
    ctrl = MPPI(model, ControlQuadratic(1, 1.0), GaussianNoise(1, std=1.0), num_samples=16, horizon=3, dt=0.01)
    episode = simulate(ctrl, model, torch.tensor([1.0]), duration=2.0, dt=0.01)
    n = episode.commands.shape[-2]
    assert episode.diverged and 5 < n < 200 and episode.states.shape[-2] == n + 1
    assert not torch.isfinite(episode.states[-1]).all() and torch.isfinite(episode.states[:-1]).all()
    assert torch.isfinite(episode.commands).all()
