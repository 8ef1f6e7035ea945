"""The controller family: each variant's update against its definition, the shared sampling pieces, the registry."""

import ast
import math
from pathlib import Path

import pytest
import torch

from torch_mppi import CEM, MPPI, ColoredNoise, GaussianNoise, LogMPPI, PredictiveSampling, SmoothMPPI, TsallisMPPI
from torch_mppi.controllers import CONTROLLERS, SamplingController, mppi_weights, tsallis_log_weights
from torch_mppi.controllers.base import Samples, cubic_matrix
from torch_mppi.costs import Cost, swingup_cost
from torch_mppi.noise import power_law_filter
from torch_mppi.systems import Acrobot, CartPole, Pendulum

F64 = torch.float64
REPO = Path(__file__).resolve().parents[1]
VARIANTS = [MPPI, PredictiveSampling, CEM, SmoothMPPI, LogMPPI, TsallisMPPI]


class ControlBowl(Cost):
    """``sum_t (u_t - 3)^2``: a bowl in the controls alone, its minimiser the plan 3 everywhere."""

    def running(self, x, u):
        return (u[..., 0] - 3.0) ** 2


def bowl_controller(cls, **kwargs):
    system = Pendulum(dtype=F64, u_max=100.0)
    settings = dict(num_samples=200, horizon=1, dt=0.1, keep_nominal=False, keep_zero=False, seed=2)
    settings.update(kwargs)
    return system, cls(system, ControlBowl(), GaussianNoise(1, std=2.0, dtype=F64), **settings)


def test_predictive_sampling_keeps_the_lowest_cost_sample():
    system, ctrl = bowl_controller(PredictiveSampling, horizon=4, keep_nominal=True)
    ctrl.reset(plan=torch.zeros(4, 1, dtype=F64))
    x = system.hanging()
    for _ in range(3):
        before = ctrl.plan.clone()
        u, info = ctrl.command(x)
        s = ctrl.last_samples
        best = int(s.cost.argmin())
        torch.testing.assert_close(ctrl.last_updated_plan, s.knots[best], rtol=0, atol=0)
        torch.testing.assert_close(s.knots[0], before, rtol=0, atol=0)  # the nominal is a candidate
        assert float(info.ess) == 1.0 and float(ctrl.last_weights[best]) == 1.0


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=pytest.mark.compile)])
@pytest.mark.parametrize("cls", [MPPI, LogMPPI, SmoothMPPI], ids=lambda c: c.__name__)
def test_sample_zero_is_the_plan_and_sample_one_the_zero_control(cls, compiled):
    model = CartPole(dtype=F64)
    ctrl = cls(model, swingup_cost(model), GaussianNoise(1, std=10.0, dtype=F64), num_samples=32, horizon=5,
               dt=0.05, compile=compiled)
    ctrl.reset(plan=torch.linspace(-3.0, 3.0, 5, dtype=F64).reshape(5, 1))
    ctrl.command(model.hanging())
    s = ctrl.last_samples
    torch.testing.assert_close(s.knots[0], s.plan, rtol=0, atol=0)
    assert torch.equal(s.knots[1], torch.zeros_like(s.knots[1]))
    assert bool((s.knots[2:] != s.plan).any(dim=(-2, -1)).all())  # every other sample perturbed


def test_cem_converges_to_the_minimiser_of_a_bowl_and_its_std_shrinks():
    system, ctrl = bowl_controller(CEM, num_elites=20, alpha=0.7, min_std=1e-6, iterations=25, control_dt=0.1)
    u, info = ctrl.command(system.hanging())
    assert abs(float(u) - 3.0) < 1e-3
    assert float(info.std) < 0.01 * 2.0  # from the noise's std 2
    assert ctrl.state.std.shape == ctrl.plan.shape  # the adapted std is part of the state


def test_cem_elites_mean_and_std_are_the_smoothed_elite_statistics():
    system, ctrl = bowl_controller(CEM, num_elites=10, alpha=0.5, min_std=0.0, horizon=3)
    ctrl.reset()
    state = ctrl.state
    knots = torch.randn(200, 3, 1, dtype=F64)
    cost = torch.rand(200, dtype=F64)
    samples = Samples(knots=knots, cost=cost, states=None, clamped=torch.zeros(()), plan=state.plan)
    new, extras = ctrl.update(state, samples)
    elite = knots[cost.argsort()[:10]]
    torch.testing.assert_close(new.plan, 0.5 * state.plan + 0.5 * elite.mean(0))
    torch.testing.assert_close(new.std, 0.5 * state.std + 0.5 * elite.std(0, unbiased=False))
    assert float(extras["elite_threshold"]) == float(cost.sort().values[9])


def correlated_cem(**kwargs):
    """CEM on the two-link arm with knot noise correlated between its two torques (a common part)."""
    from torch_mppi.systems import TwoLinkArm

    system = TwoLinkArm(dtype=F64)
    factor = torch.tensor([[0.5, 0.0], [0.4, 0.3]], dtype=F64)  # Sigma = L L^T, correlation 0.8
    settings = dict(num_samples=20000, horizon=2, dt=0.1, keep_nominal=False, keep_zero=False, seed=3,
                    elite_fraction=0.5, alpha=0.5, min_std=0.0)
    settings.update(kwargs)
    return system, factor, CEM(system, swingup_cost(system), GaussianNoise(2, factor=factor, dtype=F64), **settings)


def test_cem_with_correlated_noise_samples_its_covariance_and_adapts_along_its_factor():
    """A square factor L: the first samples have the noise's covariance L L^T (not its diagonal alone); the update
    maps the elites' deviations back through L^-1 and smooths their std along each column of L."""
    system, factor, ctrl = correlated_cem()
    x = system.hanging()
    ctrl.reset()
    state = ctrl.state
    torch.testing.assert_close(state.std, torch.ones(2, 2, dtype=F64), rtol=0, atol=0)
    ctrl.command(x)
    s = ctrl.last_samples
    deviation = (s.knots - state.plan).reshape(-1, 2, 2)
    for knot in range(2):
        cov = torch.cov(deviation[:, knot].T)
        torch.testing.assert_close(cov, factor @ factor.T, rtol=0, atol=0.01)  # (K = 20000: within 3 sigma)
    new, _ = ctrl.update(state, s)  # (the state after the command is this one shifted by a knot)
    elites = s.knots[s.cost.argsort()[:ctrl.num_elites]]
    along = (elites - elites.mean(0)) @ torch.linalg.inv(factor).T
    torch.testing.assert_close(new.std, 0.5 * state.std + 0.5 * along.std(0, unbiased=False))
    torch.testing.assert_close(new.plan, 0.5 * state.plan + 0.5 * elites.mean(0))
    torch.testing.assert_close(ctrl.state.std[0], new.std[1], rtol=0, atol=0)


def test_cem_floors_the_std_along_each_column_in_the_controls_units_and_a_diagonal_noise_has_no_basis():
    _, factor, ctrl = correlated_cem(num_samples=200, min_std=10.0)
    ctrl.command(torch.zeros(4, dtype=F64))
    new, _ = ctrl.update(ctrl.init_state(), ctrl.last_samples)
    torch.testing.assert_close(new.std * torch.linalg.vector_norm(factor, dim=0), torch.full((2, 2), 10.0, dtype=F64))
    system = Pendulum(dtype=F64)
    diagonal = CEM(system, ControlBowl(), GaussianNoise(1, sigma=torch.tensor([[4.0]], dtype=F64), dtype=F64),
                   num_samples=8, horizon=2)
    assert diagonal.basis is None and float(diagonal.init_state().std[0, 0]) == 2.0  # the noise's std, as before


def test_tsallis_weights_tend_to_mppi_weights_as_q_tends_to_one():
    cost = torch.rand(3, 500, dtype=F64) * 10
    lam = torch.tensor([0.5, 1.0, 3.0], dtype=F64)
    expected = mppi_weights(cost, lam)
    for q in (1.0 + 1e-9, 1.0 - 1e-9):
        got = torch.softmax(tsallis_log_weights(cost, lam, q), dim=-1)
        torch.testing.assert_close(got, expected, rtol=0, atol=1e-6)


def test_tsallis_weights_vanish_past_the_elite_threshold():
    cost = torch.tensor([0.0, 0.5, 0.9, 1.1, 5.0], dtype=F64)
    w = torch.softmax(tsallis_log_weights(cost, torch.tensor(0.5, dtype=F64), 1.5), -1)  # threshold 0.5 / 0.5 = 1
    assert torch.all(w[:3] > 0) and torch.all(w[3:] == 0)
    y = cost[:3] / 0.5
    torch.testing.assert_close(w[:3], (1 - 0.5 * y) ** 2 / ((1 - 0.5 * y) ** 2).sum())  # [1 + (q-1)(-y)]^(1/(q-1))


def test_smooth_mppi_controls_are_the_integrated_sampled_rates():
    system = Pendulum(dtype=F64, u_max=1e6)
    ctrl = SmoothMPPI(system, ControlBowl(), GaussianNoise(1, std=0.5, dtype=F64), num_samples=16, horizon=6, dt=0.1,
                      keep_nominal=False, keep_zero=False, seed=4)
    ctrl.reset(plan=torch.linspace(0, 1, 6, dtype=F64).reshape(6, 1))
    state = ctrl.state
    drawn = ctrl.draw(())
    knots = ctrl.perturb(state, drawn, torch.tensor(1.0, dtype=F64))  # (K, N, nu)
    rates = ctrl.rates(state.last, state.plan) + ctrl.perturbations(drawn, (), torch.tensor(1.0, dtype=F64)) / 0.1
    torch.testing.assert_close(knots, state.last + 0.1 * torch.cumsum(rates, dim=-2))
    bounded = SmoothMPPI(system, ControlBowl(), GaussianNoise(1, std=5.0, dtype=F64), num_samples=64, horizon=6,
                         dt=0.1, rate_max=2.0, seed=4)
    bounded.reset()
    k = bounded.perturb(bounded.state, bounded.draw(()), torch.tensor(1.0, dtype=F64))
    assert float(bounded.rates(bounded.state.last, k).abs().max()) <= 2.0 + 1e-9


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 9, 10, 17, 97, 100])
def test_cumulative_sum_traced_for_compiling_is_torchs_cumsum(n):
    from torch_mppi.fastmath import as_numbers, blocked_cumsum

    x = torch.randn(n, 3, 7, dtype=torch.float64, generator=torch.Generator().manual_seed(n))
    with as_numbers():  # torch.cumsum itself: the blocked form, as compiled code computes it
        traced = torch.cumsum(x, 0)
    torch.testing.assert_close(blocked_cumsum(x), torch.cumsum(x, 0), rtol=0, atol=1e-12)
    assert traced.shape == x.shape
    torch.testing.assert_close(traced, torch.cumsum(x, 0), rtol=0, atol=1e-12)
    with as_numbers():  # along another dimension: torch's own
        assert torch.equal(torch.cumsum(x, 1), x.cumsum(1))


def test_smooth_mppi_shift_carries_the_control_before_the_first_knot():
    system = Pendulum(dtype=F64, u_max=100.0)
    ctrl = SmoothMPPI(system, ControlBowl(), GaussianNoise(1, std=1.0, dtype=F64), num_samples=4, horizon=12,
                      dt=0.05, control_dt=0.01, u_init=0.0)
    ctrl.reset(plan=torch.arange(1, 13, dtype=F64).reshape(12, 1))
    state = ctrl.state  # last = u_init = 0: the sequence last, plan is 0, 1, ..., 12
    for _ in range(5):
        state = ctrl.shift(state)  # a fifth of a knot each (the entering u_init spreads back from the end)
    assert float(state.last) == pytest.approx(1.0)  # one knot on: the old first knot
    torch.testing.assert_close(state.plan[:5, 0], torch.arange(2, 7, dtype=F64))


@pytest.mark.parametrize("beta", [0.0, 1.0, 2.0])
def test_colored_noise_has_the_power_law_spectrum_and_the_given_std(beta):
    n, samples = 128, 4000
    noise = ColoredNoise(1, std=2.0, beta=beta, dtype=F64)
    eps = noise.sample((n, samples), torch.Generator().manual_seed(1))[..., 0]  # (N, samples)
    assert float(eps.std()) == pytest.approx(2.0, rel=0.03)
    power = (torch.fft.rfft(eps - eps.mean(0), dim=0).abs() ** 2).mean(-1)[1 : n // 2]
    f = torch.fft.rfftfreq(n, dtype=F64)[1 : n // 2]
    slope = torch.linalg.lstsq(torch.stack((f.log(), torch.ones_like(f)), -1), power.log().unsqueeze(-1)).solution[0]
    assert abs(float(slope) + beta) < 0.15


def test_colored_noise_filter_is_the_fft_filter_and_white_at_beta_zero():
    C = power_law_filter(8, 0.0)
    torch.testing.assert_close(C, torch.eye(16, dtype=F64)[:8])  # white: the noise itself
    C1 = power_law_filter(8, 1.0)
    torch.testing.assert_close(C1.norm(dim=-1), torch.ones(8, dtype=F64))


def test_cubic_interpolation_passes_through_the_knots_and_is_c1():
    n = 6
    knots = torch.tensor([0.0, 2.0, -1.0, 4.0, 3.0, 3.5], dtype=F64)
    at_knots = cubic_matrix(torch.arange(n, dtype=F64), n) @ knots
    torch.testing.assert_close(at_knots, knots)
    h = 1e-6
    for i in range(1, n - 1):
        t = torch.tensor([i - h, i, i + h], dtype=F64)
        left, mid, right = cubic_matrix(t, n) @ knots
        slope_left, slope_right = (mid - left) / h, (right - mid) / h
        assert float(abs(slope_left - slope_right)) < 1e-4  # continuous first derivative
        assert float(abs(slope_left - (knots[i + 1] - knots[i - 1]) / 2)) < 1e-4  # Catmull-Rom tangent
    system = Pendulum(dtype=F64)
    ctrl = MPPI(system, ControlBowl(), GaussianNoise(1, std=1.0, dtype=F64), horizon=n, substeps=4,
                interpolation="cubic")
    controls = ctrl.knots_to_controls(knots.reshape(n, 1))
    torch.testing.assert_close(controls[::4, 0], knots)


@pytest.mark.slow
@pytest.mark.parametrize("cls", [MPPI, LogMPPI, SmoothMPPI, TsallisMPPI], ids=lambda c: c.__name__)
def test_ess_temperature_meets_its_target_in_closed_loop(cls):
    model = Acrobot(dtype=torch.float32)
    ctrl = cls(model, swingup_cost(model), GaussianNoise(1, std=3.0), num_samples=256, horizon=10, dt=0.05,
               control_dt=0.01, temperature="ess", ess_target=0.1, seed=0)
    x = model.hanging()
    shares = []
    for _ in range(100):
        u, info = ctrl.command(x)
        shares.append(float(info.ess) / 256)
        x = x + 0.01 * model.dynamics(x, u)
    within = sum(abs(s - 0.1) <= 0.01 for s in shares) / len(shares)
    assert within >= 0.9


def test_log_mppi_perturbations_keep_the_covariance_with_heavier_tails():
    system = Pendulum(dtype=F64, u_max=1e6)
    ctrl = LogMPPI(system, ControlBowl(), GaussianNoise(1, std=2.0, dtype=F64), num_samples=20000, horizon=4,
                   lognormal_sigma=0.6, keep_nominal=False, keep_zero=False)
    ctrl.reset()
    eps = ctrl.perturb(ctrl.state, ctrl.draw(()), torch.tensor(1.0, dtype=F64))
    assert float(eps.std()) == pytest.approx(2.0, rel=0.05)
    kurtosis = float(((eps / eps.std()) ** 4).mean())
    assert kurtosis > 4.0  # a normal's is 3


@pytest.mark.parametrize(
    "cls, kwargs, name",
    [
        (CEM, {"num_elites": 300}, "num_elites"),
        (CEM, {"alpha": 0.0}, "alpha"),
        (CEM, {"alpha": 1.5}, "alpha"),
        (CEM, {"elite_fraction": 0.0}, "elite_fraction"),
        (TsallisMPPI, {"q": 0.0}, "q"),
        (TsallisMPPI, {"q": -1.0}, "q"),
        (MPPI, {"temperature": "ess", "ess_target": 1.0}, "ess_target"),
        (MPPI, {"ess_target": 0.0}, "ess_target"),
        (MPPI, {"iterations": 0}, "iterations"),
        (CEM, {"iterations": 0}, "iterations"),
        (MPPI, {"noise_decay": 0.0}, "noise_decay"),
        (SmoothMPPI, {"rate_max": -1.0}, "rate_max"),
        (SmoothMPPI, {"rate_cost": -1.0}, "rate_cost"),
        (LogMPPI, {"lognormal_sigma": 0.0}, "lognormal_sigma"),
        (MPPI, {"interpolation": "spline"}, "interpolation"),
    ],
)
def test_bad_parameters_are_one_line_errors_naming_the_parameter(cls, kwargs, name):
    system = Pendulum(dtype=F64)
    with pytest.raises(ValueError) as err:
        cls(system, ControlBowl(), GaussianNoise(1, std=1.0, dtype=F64), num_samples=100, **kwargs)
    message = str(err.value)
    assert message.startswith(f"{name}=") and "\n" not in message


def test_colored_noise_refuses_a_negative_beta():
    with pytest.raises(ValueError, match=r"^beta=-0.5 is not accepted"):
        ColoredNoise(1, std=1.0, beta=-0.5)


def test_every_variant_is_registered_with_a_config_file():
    for name, cls in CONTROLLERS.items():
        assert cls.name == name and (REPO / "conf" / "controller" / f"{name}.yaml").exists()
    assert {"mppi", "predictive_sampling", "cem", "smooth_mppi", "log_mppi", "tsallis_mppi"} <= set(CONTROLLERS)


def test_a_new_variant_is_one_class():
    class Greedy(SamplingController):
        name = "test_greedy"

        def perturb(self, state, drawn, scale):
            return state.plan.unsqueeze(-3) + self.perturbations(drawn, state.plan.shape[:-2], scale)

        def update(self, state, samples):
            w = torch.softmax(-samples.cost * 1e6, -1)
            return type(state)(torch.einsum("...k,...knu->...nu", w, samples.knots)), {"weights": w}

    try:
        assert CONTROLLERS["test_greedy"] is Greedy
        system = CartPole(dtype=F64)
        u, info = Greedy(system, swingup_cost(system), GaussianNoise(1, std=5.0, dtype=F64), num_samples=32).command(
            system.hanging())
        assert u.shape == (1,) and math.isfinite(float(info.ess))
    finally:
        CONTROLLERS.pop("test_greedy")


def test_the_controllers_never_import_the_compiler():
    for path in (REPO / "torch_mppi" / "controllers").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            assert not any(n.startswith(("torch_mppi.compiled", "torch_mppi.inductor")) for n in names), path


@pytest.mark.parametrize("cls", VARIANTS, ids=lambda c: c.__name__)
def test_every_variant_runs_batched_over_episodes(cls):
    model = CartPole(dtype=F64)
    ctrl = cls(model, swingup_cost(model), GaussianNoise(1, std=10.0, dtype=F64), num_samples=64, horizon=5,
               dt=0.05, control_dt=0.01, iterations=2, noise_decay=0.5)
    x = model.hanging().expand(3, 4) + torch.tensor([[0.0], [0.1], [0.2]], dtype=F64)
    u, info = ctrl.command(x)
    assert u.shape == (3, 1) and torch.isfinite(u).all()
    assert info.ess.shape == (3,) and ctrl.plan.shape == (3, 5, 1)
    single = cls(model, swingup_cost(model), GaussianNoise(1, std=10.0, dtype=F64), num_samples=64, horizon=5,
                 dt=0.05, control_dt=0.01, iterations=2, noise_decay=0.5)
    assert single.command(x[0])[0].shape == (1,)


@pytest.mark.compile
def test_the_worked_example_of_the_docs_runs_eagerly_and_compiled_alike():
    text = (REPO / "docs" / "controllers.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    namespace: dict = {}
    exec(compile(code, "docs/controllers.md", "exec"), namespace)  # noqa: S102
    try:
        cls = CONTROLLERS["greedy_mppi"]
        model = CartPole(dtype=F64)
        a, b = (cls(model, swingup_cost(model), GaussianNoise(1, std=10.0, dtype=F64), num_samples=32, horizon=4,
                    integrator="euler", step=0.3, compile=c) for c in (False, True))
        x = model.hanging()
        for _ in range(3):
            ua, ia = a.command(x)
            ub, ib = b.command(x)
            torch.testing.assert_close(ua, ub, rtol=1e-9, atol=1e-9)
            torch.testing.assert_close(a.state.best_cost, b.state.best_cost, rtol=1e-9, atol=1e-9)
        assert b.compiled and float(ia.best_cost) == float(a.state.best_cost)
    finally:
        CONTROLLERS.pop("greedy_mppi", None)


def test_the_system_noise_form_says_it_runs_eagerly():
    from torch_mppi.controllers import SystemNoiseMPPI

    system = Pendulum(dtype=F64)
    with pytest.warns(RuntimeWarning, match="runs eagerly"):
        ctrl = SystemNoiseMPPI(system, swingup_cost(system), GaussianNoise(1, std=1.0, dtype=F64), num_samples=16,
                               compile=True)
    ctrl.command(system.hanging())
    assert not ctrl.compiled and ctrl.compile_seconds == 0.0
