"""torch_mppi.plants.mujoco: E MuJoCo episodes of a system's twin (a URDF's rigid-body system, the closed-form
acrobot, two-link arm and cart-pole), each with its episode's masses, stepped from a batch of states and controls,
give the states of the torch system integrated alike (RK4 at MuJoCo's timestep), in the controller's convention;
the closed loop with ``plant=mujoco`` is the closed loop with the model's plant where both integrate alike."""

from __future__ import annotations

import pytest
import torch
from hydra_util import compose_cfg

from torch_mppi import MPPI, GaussianNoise, mismatched, simulate, swingup_cost
from torch_mppi.build import ConfigError, build
from torch_mppi.integrators import rk4
from torch_mppi.systems import Acrobot, Arm7Torque, CartPole, RigidBodySystem, TwoLinkArm

pytest.importorskip("mujoco")
from torch_mppi.plants.mujoco import MujocoPlant  # noqa: E402

F64 = torch.float64


@pytest.mark.parametrize(("system", "tol"), [
    (RigidBodySystem("acrobot", dtype=F64), 1e-9),  # the same RK4 steps, the same forces
    (Arm7Torque(dtype=F64), 1e-9),  # armature, damping, gravity compensation (MuJoCo's gravcomp)
], ids=["acrobot", "arm7_torque"])
def test_mujoco_episodes_follow_the_rigid_body_model(system, tol):
    episodes, h, dt = 3, 2e-3, 0.02
    plant = MujocoPlant(system, episodes=episodes, timestep=h)
    g = torch.Generator().manual_seed(7)
    x = system.hanging() + 0.3 * torch.randn(episodes, system.nx, generator=g, dtype=F64)
    ours = theirs = x
    for _ in range(6):  # 0.12 s: six control periods of random torques
        u = torch.randn(episodes, system.nu, generator=g, dtype=F64)
        theirs = plant.step(theirs, u, dt)
        for _ in range(round(dt / h)):
            ours = rk4(system, ours, u, h)
    assert (ours - x).abs().max() > 0.01  # it moved
    torch.testing.assert_close(theirs, ours, rtol=tol, atol=tol)


@pytest.mark.parametrize(("system", "tol"), [
    (Acrobot(dtype=F64), 1e-12),
    (TwoLinkArm(dtype=F64), 1e-12),
    (CartPole(dtype=F64), 1e-8),  # (the pole's point mass has an inertia of 1e-10 m2 l^2 in MuJoCo)
    (RigidBodySystem("acrobot", dtype=F64), 1e-12),
    (Arm7Torque(dtype=F64), 1e-12),  # the drives compensate the nominal gravity, the links are heavier or lighter
], ids=["acrobot", "two_link_arm", "cartpole", "acrobot_urdf", "arm7_torque"])
def test_each_episode_has_its_own_masses(system, tol):
    episodes, h, dt = 3, 2e-3, 0.02
    plant = mismatched(system, 0.3, mode="uniform", batch_shape=(episodes,), generator=torch.Generator().manual_seed(0))
    twin = MujocoPlant(plant, episodes=episodes, timestep=h)
    g = torch.Generator().manual_seed(1)
    x = system.hanging() + 0.3 * torch.randn(episodes, system.nx, generator=g, dtype=F64)
    ours = theirs = nominal = x
    for _ in range(6):
        u = torch.randn(episodes, system.nu, generator=g, dtype=F64)
        theirs = twin.step(theirs, u, dt)
        for _ in range(round(dt / h)):
            ours, nominal = rk4(plant, ours, u, h), rk4(system, nominal, u, h)
    assert (ours - x).abs().max() > 0.01
    assert (ours - nominal).abs().amax(-1).min() > 1e-4  # every episode's masses are its own
    torch.testing.assert_close(theirs, ours, rtol=tol, atol=tol)


def test_the_closed_loop_against_mujoco_is_the_closed_loop_against_the_model():
    """MuJoCo stepping RK4 at the control period is the model's plant: the same episode to rounding (float64),
    control noise, process noise and mismatched masses included."""
    model = Acrobot(u_max=20.0, dtype=F64)
    plant = mismatched(model, 0.1, mode="uniform", batch_shape=(2,), generator=torch.Generator().manual_seed(3))
    x0 = model.hanging().expand(2, -1)
    episodes = []
    for stepped in (plant, MujocoPlant(plant, episodes=2, timestep=0.01)):
        ctrl = MPPI(model, swingup_cost(model), GaussianNoise(model.nu, std=3.0, dtype=F64), num_samples=64,
                    horizon=10, dt=0.05, control_dt=0.01, lambda_=0.1, seed=0)
        episodes.append(simulate(ctrl, stepped, x0, 0.5, control_noise_std=1.0, process_noise_std=0.1, seed=4))
    ours, theirs = episodes
    assert (ours.states[..., -1, :] - x0).abs().max() > 0.05
    torch.testing.assert_close(theirs.states, ours.states, rtol=1e-10, atol=1e-10)
    torch.testing.assert_close(theirs.costs, ours.costs, rtol=1e-10, atol=1e-10)


def test_the_app_builds_mujoco_plants_and_refuses_what_it_cannot():
    built = build(compose_cfg("+task=acrobot20", "plant=mujoco", "sim.episodes=3"))
    assert isinstance(built.plant, MujocoPlant) and built.plant.episodes == 3
    assert built.plant.system.params["m1"].shape == (3,)  # (the task's masses 10% heavier, in every episode)
    assert build(compose_cfg("+task=acrobot20")).plant.__class__.__name__ == "Acrobot"
    with pytest.raises(ConfigError, match=r"^config error: plant=mujoco is not accepted for system=pendulum: MuJoCo"):
        build(compose_cfg("system=pendulum", "plant=mujoco"))
    with pytest.raises(ConfigError, match=r"^config error: plant=mujoco is not accepted with model=learned"):
        build(compose_cfg("system=cartpole", "model=learned", "plant=mujoco"))
    with pytest.raises(ConfigError, match=r"^config error: plant.timestep=0.003 is not accepted: sim.dt / sim"):
        build(compose_cfg("plant=mujoco", "plant.timestep=0.003"))
    with pytest.raises(ConfigError, match=r"^config error: plant.integrator='rk45' is not accepted: RK4, Euler, impl"):
        build(compose_cfg("plant=mujoco", "plant.integrator=rk45"))
    with pytest.raises(ConfigError, match=r"^config error: plant.name='ode' is not accepted: it must be one of"):
        build(compose_cfg("plant=mujoco", "plant.name=ode"))


def test_without_mujoco_the_app_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "mujoco", None)
    with pytest.raises(ConfigError, match=r"^config error: plant=mujoco needs the mujoco package, which is not"):
        build(compose_cfg("plant=mujoco"))


def test_refusals_name_the_value():
    system = RigidBodySystem("acrobot", dtype=F64)
    plant = MujocoPlant(system, episodes=2, timestep=1e-3)
    with pytest.raises(ValueError, match=r"^x has 1 and u 1 episodes: 2 are stepped$"):
        plant.step(system.hanging(), torch.zeros(1, dtype=F64), 0.01)
    with pytest.raises(ValueError, match=r"^dt=0.0105 is not accepted: a whole number of MuJoCo steps"):
        plant.step(system.hanging().expand(2, -1), torch.zeros(2, 1, dtype=F64), 0.0105)
    with pytest.raises(ValueError, match=r"^integrator='rk45' is not accepted: RK4, Euler, implicitfast are$"):
        MujocoPlant(system, integrator="rk45")
