import math
import warnings

import pytest
import torch
from graphs import traced_only

import torch_mppi.compiled as compiled
from torch_mppi import MPPI, GaussianNoise
from torch_mppi.costs import (
    CappedQuadratic,
    ControlQuadratic,
    EnergyError,
    FunctionCost,
    QuadraticState,
    TipDistance,
    as_cost,
    swingup_cost,
)
from torch_mppi.lqr import dare, discretize, linearize, upright_lqr_value
from torch_mppi.systems import Acrobot, CartPole

F64 = torch.float64


def test_quadratic_state_wraps_angles_and_composes():
    ac = Acrobot(dtype=F64)
    q = QuadraticState(ac, [1.0, 0.0, 2.0, 0.0])
    x = torch.tensor([[math.pi + 0.1 - 2 * math.pi, 0.0, 0.2, 0.0]], dtype=F64)
    torch.testing.assert_close(q.running(x, torch.zeros(1, 1, dtype=F64)), torch.tensor([0.01 + 2 * 0.04], dtype=F64))
    total = 2.0 * q + ControlQuadratic(1, 4.0, dtype=F64)
    u = torch.tensor([[3.0]], dtype=F64)
    torch.testing.assert_close(total.running(x, u), torch.tensor([2 * 0.09 + 0.5 * 4 * 9], dtype=F64))
    assert float(total.terminal(x)) == 0.0  # a running term has no terminal part
    plain = QuadraticState(ac, [1.0, 0.0, 0.0, 0.0], wrap=False)
    torch.testing.assert_close(plain.running(x, torch.zeros(1, 1, dtype=F64)), torch.tensor([(0.1 - 2 * math.pi) ** 2],
                               dtype=F64))


def test_capped_quadratic_and_energy_terms():
    ac = Acrobot(dtype=F64)
    capped = CappedQuadratic(ac, torch.eye(4, dtype=F64) * 100, cap=5.0)
    assert float(capped.terminal(ac.hanging())) == 5.0
    assert float(capped.terminal(ac.upright())) == 0.0
    energy = EnergyError(ac)
    assert float(energy.terminal(ac.upright())) == 0.0
    assert float(energy.terminal(ac.hanging())) == 4.0  # E = -E*, relative error -2
    tip = TipDistance(ac)
    assert float(tip.running(ac.hanging(), torch.zeros(1, dtype=F64))) == 16.0


def test_upright_lqr_value_solves_the_riccati_equation():
    cp = CartPole(dtype=F64)
    A, B = linearize(cp, cp.upright())
    Ad, Bd = discretize(A, B, 0.01)
    Q, R = torch.eye(4, dtype=F64) * 0.01, torch.eye(1, dtype=F64) * 0.01
    P = dare(Ad, Bd, Q, R)
    residual = Ad.T @ P @ Ad - Ad.T @ P @ Bd @ torch.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad) + Q - P
    assert float(residual.abs().max()) < 1e-8 * float(P.abs().max())
    torch.testing.assert_close(upright_lqr_value(cp, torch.eye(4, dtype=F64), torch.eye(1, dtype=F64)), P)


def test_swingup_cost_is_zero_only_at_the_upright():
    for system in (Acrobot(dtype=F64), CartPole(dtype=F64)):
        cost = swingup_cost(system)
        u = torch.zeros(system.nu, dtype=F64)
        assert float(cost.running(system.upright(), u)) < 1e-12
        assert float(cost.terminal(system.upright())) < 1e-12
        assert float(cost.running(system.hanging(), u)) > 1.0


COSTS = {
    "QuadraticState": lambda s: QuadraticState(s, [1.0, 0.1, 1.0, 0.1]),
    "ControlQuadratic": lambda s: ControlQuadratic(s.nu, 0.5, dtype=s.dtype),
    "EnergyError": lambda s: EnergyError(s),
    "TipDistance": lambda s: TipDistance(s),
    "CappedQuadratic": lambda s: CappedQuadratic(s, torch.eye(4, dtype=s.dtype) * 10.0, cap=5.0),
    "swingup_cost": lambda s: swingup_cost(s),
}


def command_without_fallback(model, cost, monkeypatch, **settings):
    monkeypatch.setattr(compiled, "_warned", set())  # a fallback warns here even after another test's
    ctrl = MPPI(model, cost, GaussianNoise(model.nu, std=1.0, dtype=model.dtype), num_samples=32, horizon=3,
                dt=0.02, integrator="euler", compile=True, **settings)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        u, _ = ctrl.command(model.hanging() + 0.1)
    assert not [str(w.message) for w in caught if "torch_mppi" in str(w.message)]
    assert ctrl.compiled and ctrl.compile_seconds > 0
    assert u.shape == (model.nu,) and bool(torch.isfinite(u).all())
    return ctrl


@pytest.mark.parametrize("system", [CartPole, Acrobot])
@pytest.mark.parametrize("name", list(COSTS))
def test_every_cost_alone_traces_for_compiling(system, name, monkeypatch):
    """A fresh model (nothing called it before) with one cost: every stage of the command traces."""
    monkeypatch.setattr(compiled, "compile_graph", traced_only)
    model = system(dtype=F64)
    command_without_fallback(model, COSTS[name](model), monkeypatch)


@pytest.mark.parametrize("system", [CartPole, Acrobot])
@pytest.mark.parametrize("name", ["QuadraticState", "swingup_cost"])
def test_costs_compile_without_falling_back(system, name, monkeypatch):
    """Compiled by TorchInductor: the swing-up cost holds every state term but the plain quadratic."""
    model = system(dtype=F64)
    command_without_fallback(model, COSTS[name](model), monkeypatch)


def quadratic_function(system):
    goal, weights = system.upright(), torch.tensor([1.0, 0.1, 1.0, 0.1], dtype=system.dtype)

    def q(x, u):  # the plain-function form of QuadraticState(wrap=False) + ControlQuadratic(nu, 0.5)
        return ((x - goal) ** 2 * weights).sum(-1) + 0.25 * (u * u).sum(-1)

    return q


def test_a_plain_function_is_a_cost_equal_to_the_built_in_one():
    ac = Acrobot(dtype=F64)
    built_in = QuadraticState(ac, [1.0, 0.1, 1.0, 0.1], wrap=False) + ControlQuadratic(1, 0.5, dtype=F64)
    x, u = torch.randn(6, 4, dtype=F64), torch.randn(6, 1, dtype=F64)
    as_function = FunctionCost(quadratic_function(ac), terminal=lambda x: 10.0 * x[..., 0] ** 2)
    torch.testing.assert_close(as_function.running(x, u), built_in.running(x, u))
    torch.testing.assert_close(as_function.terminal(x), 10.0 * x[:, 0] ** 2)
    assert float(FunctionCost(quadratic_function(ac)).terminal(x).abs().max()) == 0.0
    noise = GaussianNoise(1, std=2.0, dtype=F64)
    settings = dict(num_samples=64, horizon=5, dt=0.02, integrator="euler", seed=3)
    bare = MPPI(ac, quadratic_function(ac), noise, **settings)  # a bare function: the running cost
    same = MPPI(ac, built_in, noise, **settings)
    x0 = ac.hanging() + 0.1
    for _ in range(2):
        torch.testing.assert_close(bare.command(x0)[0], same.command(x0)[0], rtol=1e-12, atol=1e-12)


def test_a_function_returning_the_wrong_shape_is_refused_naming_it():
    def per_component(x, u):
        return x**2  # (..., nx), not (...)

    cost = FunctionCost(per_component)
    with pytest.raises(ValueError, match=r"running cost .*per_component\(x \(6, 4\), u \(6, 1\)\) returned shape "
                                         r"\(6, 4\): shape \(6,\) is required"):
        cost.running(torch.zeros(6, 4), torch.zeros(6, 1))
    with pytest.raises(ValueError, match="cost=3 is not accepted"):
        as_cost(3)


@pytest.mark.parametrize("system", [CartPole, Acrobot])
def test_a_plain_function_cost_traces_for_compiling(system, monkeypatch):
    monkeypatch.setattr(compiled, "compile_graph", traced_only)
    model = system(dtype=F64)
    command_without_fallback(model, quadratic_function(model), monkeypatch)


@pytest.mark.parametrize("system", [CartPole, Acrobot])
def test_a_plain_function_cost_compiles_to_the_eager_numbers(system, monkeypatch):
    model = system(dtype=F64)
    ctrl = command_without_fallback(model, quadratic_function(model), monkeypatch, seed=5)
    eager = MPPI(model, quadratic_function(model), GaussianNoise(model.nu, std=1.0, dtype=F64), num_samples=32,
                 horizon=3, dt=0.02, integrator="euler", seed=5)
    eager.command(model.hanging() + 0.1)
    torch.testing.assert_close(ctrl.plan, eager.plan, rtol=1e-9, atol=1e-9)


# -- cost=function: one's own functions by import path, in the app ----------------------------------------------
def test_the_app_builds_a_cost_of_ones_own_functions():
    import own_functions
    from hydra_util import compose_cfg

    from torch_mppi.build import build

    built = build(compose_cfg("system=pendulum", "cost=function", "cost.running=own_functions.pendulum_upright",
                              "cost.terminal=own_functions.pendulum_terminal", "dtype=float64"))
    cost = built.cost
    assert isinstance(cost, FunctionCost) and cost.running_fn is own_functions.pendulum_upright
    x = torch.randn(5, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(2))
    u = torch.randn(5, 1, dtype=torch.float64, generator=torch.Generator().manual_seed(3))
    torch.testing.assert_close(cost.running(x, u), own_functions.pendulum_upright(x, u))
    torch.testing.assert_close(cost.terminal(x), own_functions.pendulum_terminal(x))
    only_terminal = build(compose_cfg("system=pendulum", "cost=function",
                                      "cost.terminal=own_functions.pendulum_terminal")).cost
    assert not only_terminal.has("running") and only_terminal.has("terminal")


@pytest.mark.parametrize("overrides, says", [
    ([], "cost.running=None is not accepted with cost=function: the import path of q(x, u) -> (...)"),
    (["cost.running=no_such_module.q"], "cost.running=no_such_module.q is not accepted: "),
    (["cost.running=own_functions.NOT_CALLABLE"], "cost.running=own_functions.NOT_CALLABLE is not accepted: "),
    (["cost.running=own_functions.wrong_shape"],
     "cost.running=own_functions.wrong_shape is not accepted: at the start state ValueError: "),
    (["cost.running=own_functions.raises"], "cost.running=own_functions.raises is not accepted: at the start state "
                                            "RuntimeError: a cost that cannot be evaluated"),
])
def test_cost_function_refuses_in_one_line_before_any_rollout(overrides, says):
    from hydra_util import compose_cfg

    from torch_mppi.build import ConfigError, build

    with pytest.raises(ConfigError) as err:
        build(compose_cfg("system=pendulum", "cost=function", *overrides))
    assert str(err.value).startswith("config error: " + says) and "\n" not in str(err.value), str(err.value)


@pytest.mark.slow
def test_the_app_swings_the_pendulum_up_with_ones_own_cost_compiled(tmp_path):
    from hydra_util import compose_cfg

    from torch_mppi.run import run

    m = run(compose_cfg("system=pendulum", "cost=function", "cost.running=own_functions.pendulum_upright",
                        "cost.terminal=own_functions.pendulum_terminal", "controller.compile=true", "progress=false",
                        "recording.enabled=false", "threads=1"), tmp_path)
    assert m["status"] == "ok" and m["compiled"] and m["success"] and m["swingup_time"] < 4.0
