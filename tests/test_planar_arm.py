import pytest
import torch

from torch_mppi import MPPI, GaussianNoise, simulate
from torch_mppi.costs import ReachCost, reach_cost
from torch_mppi.systems import Arm7, PlanarArm

F64 = torch.float64


@pytest.fixture(autouse=True)
def _one_thread(_seeded):
    torch.set_num_threads(1)  # tiny FK batches: one thread is faster and steady on a shared machine


def test_joint_velocity_dynamics_and_bounds_from_the_urdf():
    arm = PlanarArm(dtype=F64)
    x, u = torch.randn(4, 3, dtype=F64), torch.randn(4, 3, dtype=F64)
    torch.testing.assert_close(arm.dynamics(x, u), u)
    torch.testing.assert_close(arm.f(x), torch.zeros_like(x))
    torch.testing.assert_close(arm.G(x), torch.eye(3, dtype=F64).expand(4, 3, 3))
    assert arm.u_max.tolist() == [2.0, 2.0, 2.0] and arm.u_min.tolist() == [-2.0, -2.0, -2.0]
    assert arm.state_names == ("joint1", "joint2", "joint3")
    assert PlanarArm(u_max=0.5).u_max.tolist() == [0.5] * 3
    a64 = PlanarArm().to(dtype=F64)
    assert a64.end_effector(a64.hanging()).dtype == F64


def test_reach_cost_takes_plane_or_world_targets():
    arm = PlanarArm(dtype=F64)
    x = torch.randn(6, 3, dtype=F64)
    plane = ReachCost(arm, [0.4, 0.5]).value(x)
    torch.testing.assert_close(plane, ((arm.tip(x) - torch.tensor([0.4, 0.5], dtype=F64)) ** 2).sum(-1))
    torch.testing.assert_close(ReachCost(arm, [0.4, 0.0, 0.5]).value(x), plane)
    with pytest.raises(ValueError, match="accepted"):
        ReachCost(arm, [1.0])


def reach(arm, target, duration, samples=128):
    ctrl = MPPI(arm, reach_cost(arm, target), GaussianNoise(arm.nu, std=1.0), num_samples=samples, horizon=10,
                dt=0.05, control_dt=0.05, lambda_=0.1, information_cost=False, seed=1)
    episode = simulate(ctrl, arm, arm.hanging(), duration=duration)
    return episode, torch.as_tensor(target, dtype=arm.dtype)


def test_mppi_reaches_a_target_with_the_planar_arm():
    arm = PlanarArm()
    episode, target = reach(arm, [0.3, 0.8], duration=2.5)
    start, end = arm.tip(episode.states[0]), arm.tip(episode.states[-1])
    assert float((start - target).norm()) > 0.7
    assert float((end - target).norm()) < 0.05
    assert float(episode.commands.abs().max()) <= 2.0 + 1e-6


def test_mppi_reaches_a_target_with_the_seven_joint_arm():
    arm = Arm7()
    episode, target = reach(arm, [0.45, 0.25, 0.45], duration=2.0)
    start, end = arm.end_effector(episode.states[0]), arm.end_effector(episode.states[-1])
    assert float((start - target).norm()) > 0.25
    assert float((end - target).norm()) < 0.05
