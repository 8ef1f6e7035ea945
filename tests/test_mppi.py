import math

import pytest
import torch

from torch_mppi.controllers import MPPI, SystemNoiseMPPI, free_energy, mppi_weights, path_integral_gain
from torch_mppi.costs import Cost, QuadraticState, swingup_cost
from torch_mppi.lqr import finite_horizon_lqr
from torch_mppi.noise import GaussianNoise
from torch_mppi.systems import Acrobot, LinearSystem, Pendulum, TwoLinkArm

F64 = torch.float64


def test_weights_are_the_softmax_of_minus_cost_over_lambda():
    S = torch.tensor([[3.0, 1.0, 2.0, 7.0], [0.0, 0.0, 1.0, 1.0]], dtype=F64)
    for lam in (0.3, 1.0, 5.0):
        expected = torch.exp(-S / lam) / torch.exp(-S / lam).sum(-1, keepdim=True)
        torch.testing.assert_close(mppi_weights(S, lam), expected)
    # numerically safe for costs whose exp would underflow
    w = mppi_weights(S + 1e5, 0.01)
    assert torch.isfinite(w).all() and torch.allclose(w.sum(-1), torch.ones(2, dtype=F64))
    torch.testing.assert_close(
        free_energy(S, 2.0), -2.0 * torch.log(torch.exp(-S / 2.0).mean(-1))
    )


def test_non_finite_costs_get_zero_weight():
    S = torch.tensor([[1.0, float("nan"), 2.0, float("inf")], [float("nan")] * 4], dtype=F64)
    w = mppi_weights(S, 1.0)
    assert w[0, 1] == 0 and w[0, 3] == 0 and torch.allclose(w[0].sum(), torch.tensor(1.0, dtype=F64))
    assert torch.equal(w[1], torch.zeros(4, dtype=F64))


class FirstControlCost(Cost):
    """A cost that depends on the first control only: S = (u - 1)^2 summed (for update checks)."""

    def running(self, x, u):
        return (u[..., 0] - 1.0) ** 2


def one_update(lam):
    system = Pendulum(dtype=F64, u_max=1e3)
    ctrl = MPPI(system, FirstControlCost(), GaussianNoise(1, std=1.0, dtype=F64), num_samples=500, horizon=3,
                dt=0.1, lambda_=lam, temperature="absolute", keep_nominal=False, keep_zero=False, seed=3)
    u, info = ctrl.command(system.hanging())
    return u, ctrl.last_samples, info


def test_large_lambda_gives_the_mean_noise_small_lambda_the_best_sample():
    u, samples, info = one_update(1e9)
    torch.testing.assert_close(u, samples.eps[:, 0].mean(0), rtol=0, atol=1e-9)
    assert float(info.ess) == pytest.approx(500, rel=1e-6)
    u, samples, info = one_update(1e-9)
    best = samples.cost.argmin()
    torch.testing.assert_close(u, samples.eps[best, 0], rtol=0, atol=1e-12)
    assert float(info.ess) == pytest.approx(1.0)


def lqr_problem():
    A = torch.tensor([[0.0, 1.0], [0.0, 0.0]], dtype=F64)  # double integrator
    B = torch.tensor([[0.0], [1.0]], dtype=F64)
    system = LinearSystem(A, B)
    Q, Qf = torch.diag(torch.tensor([2.0, 0.5], dtype=F64)), torch.diag(torch.tensor([4.0, 1.0], dtype=F64))
    cost = QuadraticState(system, Q) + QuadraticState(system, Qf, stage="terminal")
    return system, cost, Q, Qf


@pytest.mark.slow
def test_mppi_first_control_approaches_finite_horizon_lqr():
    """Sampling from N(0, Sigma) and weighting by exp(-S / lambda) has, for a linear system and a quadratic
    state cost, the mean of the tilted Gaussian: the minimiser of S + lambda/2 sum u^T Sigma^-1 u, i.e. the
    LQR solution with R = lambda/2 Sigma^-1 (Riccati recursion), to which the K-sample estimate converges."""
    system, cost, Q, Qf = lqr_problem()
    dt, N, lam, std = 0.1, 10, 1.0, 1.0
    x0 = torch.tensor([1.0, 0.0], dtype=F64)
    Ad, Bd = torch.eye(2, dtype=F64) + dt * system.A, dt * system.Bu
    R = torch.eye(1, dtype=F64) * lam / (2 * std**2)
    gains, _ = finite_horizon_lqr(Ad, Bd, dt * Q, R, dt * Q + Qf, N)
    u_lqr = -(gains[0] @ x0)
    errors = {}
    for K in (30, 300, 3000, 30000):
        errs = []
        for seed in range(24):  # with 6 seeds the order of K = 3000 and 30000 was down to the noise stream
            ctrl = MPPI(system, cost, GaussianNoise(1, std=std, dtype=F64), num_samples=K, horizon=N, dt=dt,
                        lambda_=lam, temperature="absolute", integrator="euler", keep_nominal=False,
                        keep_zero=False, seed=seed)
            u, _ = ctrl.command(x0)
            errs.append(float((u - u_lqr).abs()))
        errors[K] = sum(errs) / len(errs)
    ks = sorted(errors)
    assert all(errors[a] > errors[b] for a, b in zip(ks, ks[1:])), errors
    assert errors[30000] < 0.03 * float(u_lqr.abs()), (errors, u_lqr)


def test_path_integral_gain_reduces_to_the_control_channel_update():
    for system, L in (
        (Acrobot(dtype=F64), torch.tensor([[3.0]], dtype=F64)),
        (TwoLinkArm(dtype=F64), torch.tensor([[2.0, 0.0], [0.7, 1.5]], dtype=F64)),
    ):
        x = torch.randn(5, 4, dtype=F64)
        G = system.G(x)
        gain = path_integral_gain(G, G @ L)  # noise through the control channel: B = G L
        torch.testing.assert_close(gain, L.expand(5, *L.shape))
        # the eq. 2.16 update with that gain equals the standard weighted mean of eps = L z
        z = torch.randn(5, 64, system.nu, dtype=F64)
        w = torch.softmax(torch.randn(5, 64, dtype=F64), -1)
        standard = torch.einsum("bk,bku->bu", w, z @ L.T)
        eq216 = (gain @ torch.einsum("bk,bku->bu", w, z).unsqueeze(-1)).squeeze(-1)
        torch.testing.assert_close(eq216, standard)


def test_bounds_are_never_exceeded_and_clamped_noise_is_used():
    system = Acrobot(dtype=F64, u_max=2.0)
    ctrl = MPPI(system, swingup_cost(system), GaussianNoise(1, std=5.0, dtype=F64), num_samples=64, horizon=5,
                dt=0.05, seed=0)
    x = system.hanging()
    for _ in range(20):
        u, info = ctrl.command(x)
        assert float(u.abs().max()) <= 2.0
        s = ctrl.last_samples
        assert float(s.knots.abs().max()) <= 2.0 + 1e-12
        assert float(info.clamped) > 0.3  # std 5 against a bound of 2
        x = x + 0.05 * system.dynamics(x, u)


def test_shift_and_knot_interpolation():
    system = Pendulum(dtype=F64, u_max=100.0)
    noise = GaussianNoise(1, std=1.0, dtype=F64)
    ctrl = MPPI(system, swingup_cost(system), noise, num_samples=4, horizon=6, dt=0.05, u_init=0.5)
    ramp = torch.arange(6, dtype=F64).reshape(6, 1)
    ctrl.reset(plan=ramp)
    ctrl.state = ctrl.shift(ctrl.state)
    torch.testing.assert_close(ctrl.plan[:, 0], torch.tensor([1, 2, 3, 4, 5, 0.5], dtype=F64))
    # a fifth of a knot five times equals one knot on a linear plan (away from the end)
    # (the tail's u_init reaches one knot further back with each fractional shift)
    fine = MPPI(system, swingup_cost(system), noise, num_samples=4, horizon=12, dt=0.05, control_dt=0.01)
    fine.reset(plan=torch.arange(12, dtype=F64).reshape(12, 1))
    for _ in range(5):
        fine.state = fine.shift(fine.state)
    torch.testing.assert_close(fine.plan[:7, 0], torch.arange(1, 8, dtype=F64))
    # knots to model steps: held, or linearly interpolated, over 2 substeps
    held = MPPI(system, swingup_cost(system), noise, num_samples=4, horizon=3, dt=0.1, substeps=2)
    lin = MPPI(system, swingup_cost(system), noise, num_samples=4, horizon=3, dt=0.1, substeps=2,
               interpolation="linear")
    knots = torch.tensor([[0.0], [2.0], [4.0]], dtype=F64)
    torch.testing.assert_close(held.knots_to_controls(knots)[:, 0], torch.tensor([0, 0, 2, 2, 4, 4], dtype=F64))
    torch.testing.assert_close(lin.knots_to_controls(knots)[:, 0], torch.tensor([0, 1, 2, 3, 4, 4], dtype=F64))


class Diverging(Pendulum):
    """A deliberately broken model: any control above ``threshold`` makes the state NaN."""

    threshold = 0.0

    def dynamics(self, x, u):
        out = super().dynamics(x, u)
        return torch.where(u > self.threshold, torch.full_like(out, float("nan")), out)


def test_non_finite_rollouts_get_zero_weight_and_the_command_stays_finite():
    model = Diverging(dtype=F64)
    ctrl = MPPI(model, swingup_cost(Pendulum(dtype=F64)), GaussianNoise(1, std=1.0, dtype=F64), num_samples=256,
                horizon=4, dt=0.05, seed=0, keep_zero=False, keep_nominal=False)
    u, info = ctrl.command(model.hanging())
    assert torch.isfinite(u).all()
    assert 0 < int(info.nonfinite) < 256 and int(info.kept_plan) == 0
    s = ctrl.last_samples
    bad = ~torch.isfinite(s.cost)
    assert bool((s.knots.amax((-1, -2)) > 0)[bad].all())  # exactly the diverging ones were dropped
    assert float(u) <= 0.0  # a weighted mean of finite samples only: all their controls are <= 0


def test_all_non_finite_keeps_the_previous_plan():
    model = Diverging(dtype=F64)
    model.threshold = -math.inf
    ctrl = MPPI(model, swingup_cost(Pendulum(dtype=F64)), GaussianNoise(1, std=1.0, dtype=F64), num_samples=32,
                horizon=4, dt=0.05, seed=0)
    plan = torch.full((4, 1), 0.25, dtype=F64)
    ctrl.reset(plan=plan)
    u, info = ctrl.command(model.hanging())
    assert float(u) == 0.25 and int(info.kept_plan) == 1 and ctrl.kept_plan_count == 1
    assert torch.isfinite(u).all()
    assert int(info.nonfinite) == 32 and float(info.ess) == 0.0  # every sample dropped: none carries weight
    assert not math.isfinite(float(info.min_cost))
    u, info = ctrl.command(model.hanging())
    assert torch.isfinite(u).all() and ctrl.kept_plan_count == 2


def make(**overrides):
    system = Pendulum(dtype=F64)
    kwargs = dict(num_samples=8, horizon=4, dt=0.05)
    kwargs.update(overrides)
    noise = kwargs.pop("noise", GaussianNoise(1, std=1.0, dtype=F64))
    return MPPI(system, swingup_cost(system), noise, **kwargs)


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"lambda_": 0.0}, r"lambda_=0.0 .*> 0"),
        ({"lambda_": -1.0}, r"lambda_=-1.0"),
        ({"num_samples": 0}, r"num_samples=0 .*>= 1"),
        ({"horizon": 0}, r"horizon=0 .*>= 1"),
        ({"dt": 0.0}, r"dt=0.0 .*> 0"),
        ({"dt": -0.1}, r"dt=-0.1"),
        ({"u_min": 1.0, "u_max": 1.0}, r"u_min=\[1.0\] and u_max=\[1.0\]"),
        ({"integrator": "verlet"}, r"integrator='verlet'"),
        ({"temperature": "hot"}, r"temperature='hot'"),
        ({"interpolation": "quintic"}, r"interpolation='quintic'"),
        ({"control_dt": 1.0}, r"control_dt=1.0 .*horizon \* dt"),
        ({"noise": GaussianNoise(2, std=1.0)}, r"noise has nu=2"),
    ],
)
def test_bad_settings_are_refused_before_any_rollout(overrides, match):
    with pytest.raises(ValueError, match=match):
        make(**overrides)


def test_bad_states_are_refused():
    ctrl = make()
    with pytest.raises(ValueError, match=r"x has shape \(3,\).*\(\.\.\., 2\)"):
        ctrl.command(torch.zeros(3, dtype=F64))
    with pytest.raises(ValueError, match="x has dtype torch.float32"):
        ctrl.command(torch.zeros(2, dtype=torch.float32))
    with pytest.raises(ValueError, match="x has dtype torch.int64"):
        ctrl.command(torch.zeros(2, dtype=torch.int64))


def test_noise_through_B_equals_the_control_channel_update_when_B_is_G_L():
    """On a linear system with Euler steps, noise ``B z sqrt(dt)`` with ``B = G L`` moves the state exactly as
    the control perturbation ``L z / sqrt(dt)``; eq. 2.16's update must then equal the standard one."""
    L = torch.tensor([[2.0, 0.0], [0.5, 1.0]], dtype=F64)
    A = torch.tensor([[0.0, 1.0, 0.0], [-1.0, -0.2, 0.3], [0.0, 0.0, -0.5]], dtype=F64)
    G = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.2, 1.0]], dtype=F64)
    dt = 0.05

    class NoisyLinear(LinearSystem):
        def B(self, x):
            return (G @ L).expand(x.shape[:-1] + (3, 2))

    system = NoisyLinear(A, G)
    cost = QuadraticState(system, [1.0, 0.5, 2.0]) + QuadraticState(system, [3.0, 1.0, 1.0], stage="terminal")
    common = dict(num_samples=400, horizon=8, dt=dt, lambda_=0.5, temperature="absolute", integrator="euler",
                  keep_nominal=False, keep_zero=False, information_cost=False, seed=11)
    standard = MPPI(system, cost, GaussianNoise(2, sigma=L @ L.T / dt, dtype=F64), **common)
    through_b = SystemNoiseMPPI(system, cost, GaussianNoise(2, std=1.0, dtype=F64), **common)
    x = torch.tensor([1.0, -0.5, 0.3], dtype=F64)
    for _ in range(3):
        u1, _ = standard.command(x)
        u2, _ = through_b.command(x)
        torch.testing.assert_close(u2, u1)
        torch.testing.assert_close(through_b.last_samples.cost, standard.last_samples.cost)
        x = x + dt * system.dynamics(x, u1)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_weights_are_softmax_without_subnormal_numbers(dtype):
    """Costs spread over hundreds of temperatures: the weights are the softmax's to its rounding, and none of them
    (nor their squares, the effective sample size's) is a subnormal number."""
    order = torch.randperm(4096, generator=torch.Generator().manual_seed(0))
    cost = torch.linspace(0.0, 2000.0, 4096, dtype=dtype)[order]
    w = mppi_weights(cost, 1.0)
    tiny = torch.finfo(dtype).tiny
    for values in (w, w * w):
        nonzero = values[values != 0]
        assert bool((nonzero >= tiny).all())
    assert float(w.sum()) == pytest.approx(1.0, abs=10 * torch.finfo(dtype).eps)
    torch.testing.assert_close(w, torch.softmax(-cost, dim=-1), rtol=0, atol=10 * torch.finfo(dtype).eps)
