"""Costs ``S = phi(x_T) + sum_t q(x_t, u_t) dt`` (seed eq. 2.6-2.7), composable with ``+`` and ``*``.

A cost has a running part ``running(x, u)`` (``x (..., nx)``, ``u (..., nu)`` -> ``(...)``), integrated by the
rollout over the horizon, and a terminal part ``terminal(x)`` (``(..., nx)`` -> ``(...)``). Each state term
takes a ``stage``: ``"running"``, ``"terminal"`` or ``"both"``.

Every cost is written once, on components (``running_of(x, u)`` and ``terminal_of(x)`` with ``x`` a
:class:`~torch_mppi.systems.base.Components` and ``u`` a tuple of tensors of the batch shape, returning a
tensor, or the float ``0.0`` for a part that is zero); ``running`` and ``terminal`` wrap them. A subclass may
instead override ``running`` / ``terminal`` on tensors, and the component form falls back to them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from torch import Tensor

from torch_mppi._checks import nonnegative, one_of, positive
from torch_mppi.lqr import upright_lqr_value
from torch_mppi.systems.base import Components, ControlAffineSystem, broadcast_shapes, constant, pair_forms

STAGES = ("running", "terminal", "both")
Value = Tensor | float  # a cost value on components: a tensor, or 0.0 for "nothing"


def _batch(value: Value, shape: torch.Size, like: Tensor) -> Tensor:
    if isinstance(value, Tensor):
        return value.expand(broadcast_shapes(value.shape, shape))
    return torch.full(shape, float(value), dtype=like.dtype, device=like.device)


def _add(a: Value, b: Value) -> Value:
    if isinstance(a, float) and a == 0.0:
        return b
    if isinstance(b, float) and b == 0.0:
        return a
    return a + b


class Cost:
    """Base class: zero running and terminal cost. Add costs with ``+``, scale them with ``w * cost``."""

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        pair_forms(cls, Cost, [("running", "running_of"), ("terminal", "terminal_of")])

    def running(self, x: Tensor, u: Tensor) -> Tensor:
        """Running cost ``q(x, u)``: ``(..., nx), (..., nu)`` -> ``(...)``."""
        value = self.running_of(Components.of(x), u.unbind(-1))
        return _batch(value, broadcast_shapes(x.shape[:-1], u.shape[:-1]), x)

    def terminal(self, x: Tensor) -> Tensor:
        """Terminal cost ``phi(x)``: ``(..., nx)`` -> ``(...)``."""
        return _batch(self.terminal_of(Components.of(x)), x.shape[:-1], x)

    def running_of(self, x: Components, u: Sequence[Tensor]) -> Value:
        """:meth:`running` on components."""
        return 0.0

    def terminal_of(self, x: Components) -> Value:
        """:meth:`terminal` on components."""
        return 0.0

    def _running_derived(self, running_of: Callable, x: Tensor, u: Tensor) -> Tensor:
        value = running_of(Components.of(x), u.unbind(-1))
        return _batch(value, broadcast_shapes(x.shape[:-1], u.shape[:-1]), x)

    def _terminal_derived(self, terminal_of: Callable, x: Tensor) -> Tensor:
        return _batch(terminal_of(Components.of(x)), x.shape[:-1], x)

    def _running_of_derived(self, running: Callable, x: Components, u: Sequence[Tensor]) -> Value:
        return running(x.stack(), torch.stack(tuple(u), dim=-1))

    def _terminal_of_derived(self, terminal: Callable, x: Components) -> Value:
        return terminal(x.stack())

    def __add__(self, other: Cost) -> Cost:
        return CostSum([self, other])

    def __mul__(self, weight: float) -> Cost:
        return Scaled(self, float(weight))

    __rmul__ = __mul__


class CostSum(Cost):
    """The sum of several costs."""

    def __init__(self, terms: Sequence[Cost]) -> None:
        self.terms: list[Cost] = []
        for term in terms:
            self.terms.extend(term.terms if isinstance(term, CostSum) else [term])

    def running_of(self, x: Components, u: Sequence[Tensor]) -> Value:
        total: Value = 0.0
        for term in self.terms:
            total = _add(total, term.running_of(x, u))
        return total

    def terminal_of(self, x: Components) -> Value:
        total: Value = 0.0
        for term in self.terms:
            total = _add(total, term.terminal_of(x))
        return total

    def __repr__(self) -> str:
        return " + ".join(repr(t) for t in self.terms)


class Scaled(Cost):
    """``weight * cost``."""

    def __init__(self, cost: Cost, weight: float) -> None:
        self.cost, self.weight = cost, weight

    def _scale(self, value: Value) -> Value:
        if self.weight == 1.0 or (isinstance(value, float) and value == 0.0):
            return value
        return value * constant(self.weight, value) if isinstance(value, Tensor) else self.weight * value

    def running_of(self, x: Components, u: Sequence[Tensor]) -> Value:
        return self._scale(self.cost.running_of(x, u))

    def terminal_of(self, x: Components) -> Value:
        return self._scale(self.cost.terminal_of(x))

    def __repr__(self) -> str:
        return f"{self.weight:g} * {self.cost!r}"


class StateCost(Cost):
    """A cost ``c(x)`` of the state alone, counted in the running part, the terminal part or both.

    Subclasses implement ``value_of(x)`` on components (or ``value(x)`` on tensors).
    """

    def __init__(self, stage: str = "running") -> None:
        self.stage = one_of("stage", stage, STAGES)

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        pair_forms(cls, StateCost, [("value", "value_of")])

    def value(self, x: Tensor) -> Tensor:
        """``c(x)``: ``(..., nx)`` -> ``(...)``."""
        raise NotImplementedError(f"{type(self).__name__} implements neither value nor value_of")

    def value_of(self, x: Components) -> Value:
        """:meth:`value` on components."""
        raise NotImplementedError(f"{type(self).__name__} implements neither value nor value_of")

    def _value_derived(self, value_of: Callable, x: Tensor) -> Tensor:
        return _batch(value_of(Components.of(x)), x.shape[:-1], x)

    def _value_of_derived(self, value: Callable, x: Components) -> Value:
        return value(x.stack())

    def running_of(self, x: Components, u: Sequence[Tensor]) -> Value:
        return 0.0 if self.stage == "terminal" else self.value_of(x)

    def terminal_of(self, x: Components) -> Value:
        return 0.0 if self.stage == "running" else self.value_of(x)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(stage={self.stage!r})"


def _as_weight_matrix(weights: Tensor | Sequence[float], n: int, dtype: torch.dtype, device) -> Tensor:
    w = torch.as_tensor(weights, dtype=dtype, device=device)
    if w.ndim == 1:
        w = torch.diag(w)
    if w.shape != (n, n):
        raise ValueError(f"weights have shape {tuple(w.shape)}: ({n},) or ({n}, {n}) is accepted")
    return w


def quadratic_terms(W: Tensor) -> list[tuple[int, int, float]]:
    """The non-zero terms ``(i, j, w)`` (``i <= j``) of ``v^T W v`` for a constant matrix ``W (n, n)``."""
    w, terms = W.tolist(), []
    for i in range(len(w)):
        for j in range(i, len(w)):
            weight = w[i][i] if i == j else w[i][j] + w[j][i]
            if weight != 0.0:
                terms.append((i, j, weight))
    return terms


def quadratic_form(terms: Sequence[tuple[int, int, float]], v: Sequence[Tensor]) -> Value:
    """``v^T W v`` on components, from :func:`quadratic_terms` of ``W``."""
    total: Value = 0.0
    for i, j, w in terms:
        product = v[i] * v[j]
        total = _add(total, product * constant(w, product))
    return total


def _per_component(value: Tensor) -> list[float | Tensor | None]:
    """A constant vector ``(n,)`` as floats (``None`` for zeros), or a batched one unbound."""
    if value.ndim == 1:
        return [None if v == 0.0 else v for v in value.tolist()]
    return list(value.unbind(-1))


def _minus(x: Tensor, c: float | Tensor | None) -> Tensor:
    """``x - c`` for a constant ``c`` from :func:`_per_component`."""
    if c is None:
        return x
    return x - (constant(c, x) if isinstance(c, float) else c)


class QuadraticState(StateCost):
    """``e^T Q e`` with ``e = x - goal``, angle components wrapped to ``[-pi, pi)`` unless ``wrap=False``.

    ``Q`` is given as weights ``(nx,)`` (diagonal) or a matrix ``(nx, nx)``; ``goal`` defaults to the upright.
    ``wrap=False`` is the plain difference (as the seed's MATLAB code does).
    """

    def __init__(
        self,
        system: ControlAffineSystem,
        weights: Tensor | Sequence[float],
        goal: Tensor | None = None,
        stage: str = "running",
        wrap: bool = True,
    ) -> None:
        super().__init__(stage)
        self.system, self.wrap = system, wrap
        self.Q = _as_weight_matrix(weights, system.nx, system.dtype, system.device)
        self.goal = system.upright() if goal is None else torch.as_tensor(goal, dtype=system.dtype)
        self._goal, self._terms = _per_component(self.goal), quadratic_terms(self.Q)

    def value_of(self, x: Components) -> Value:
        if self.wrap:
            e = self.system.state_error_of(x, self._goal)
        else:
            e = tuple(_minus(xi, g) for xi, g in zip(x, self._goal))
        return quadratic_form(self._terms, e)


class CappedQuadratic(QuadraticState):
    """``min(e^T P e, cap)``: a quadratic (e.g. the LQR value at the goal) that saturates far from the goal.

    Without the cap an LQR-value terminal cost acts as a barrier that keeps a swing-up at the bottom.
    """

    def __init__(self, system, weights, cap: float, goal: Tensor | None = None, stage: str = "terminal") -> None:
        super().__init__(system, weights, goal, stage)
        self.cap = float(cap)

    def value_of(self, x: Components) -> Value:
        value = super().value_of(x)
        return torch.clamp(value, max=self.cap) if isinstance(value, Tensor) else min(value, self.cap)


class ControlQuadratic(Cost):
    """The seed's control cost ``1/2 u^T R u`` (eq. 2.7); ``R`` as weights ``(nu,)`` or a matrix."""

    def __init__(self, nu: int, weights: Tensor | Sequence[float] | float, dtype=None, device=None) -> None:
        dtype = dtype or torch.get_default_dtype()
        w = torch.as_tensor(weights, dtype=dtype, device=device)
        self.R = _as_weight_matrix(w.expand(nu) if w.ndim == 0 else w, nu, dtype, device)
        self._terms = quadratic_terms(0.5 * self.R)

    def running_of(self, x: Components, u: Sequence[Tensor]) -> Value:
        return quadratic_form(self._terms, u)


class EnergyError(StateCost):
    """``((E(x) - E*) / |E*|)^2``: squared relative error of the total energy to that of the upright, ``E*``."""

    def __init__(self, system: ControlAffineSystem, stage: str = "both") -> None:
        super().__init__(stage)
        self.system = system
        self.target = float(system.energy(system.upright()))
        self.scale = abs(self.target) if self.target != 0 else 1.0

    def value_of(self, x: Components) -> Value:
        error = _minus(self.system.energy_of(x), self.target)
        return (error * error) * constant(1.0 / self.scale**2, error)


class TipDistance(StateCost):
    """``|tip(x) - target|^2``, the squared distance of the tip to a target point (default: the top)."""

    def __init__(self, system: ControlAffineSystem, target: Tensor | None = None, stage: str = "running") -> None:
        super().__init__(stage)
        self.system = system
        self.target = system.tip(system.upright()) if target is None else torch.as_tensor(target, dtype=system.dtype)
        self._target = _per_component(self.target)

    def value_of(self, x: Components) -> Value:
        d = [_minus(p, t) for p, t in zip(self.system.tip_of(x), self._target)]
        return d[0] * d[0] + d[1] * d[1]


class ReachCost(StateCost):
    """``|p(q) - target|^2``: squared distance of the end effector to a target, by batched forward kinematics.

    ``target`` is a world point ``(x, y, z)`` (z up) or, for a planar arm, a plane point ``(x, y)``
    (the world point ``(x, 0, y)``). The states of every sample at a rollout step go through
    pytorch-kinematics as one batch.
    """

    def __init__(self, arm, target: Sequence[float] | Tensor, stage: str = "both") -> None:
        super().__init__(stage)
        self.arm = arm
        t = torch.as_tensor(target, dtype=arm.dtype, device=arm.device)
        if t.shape == (2,):
            t = torch.stack((t[0], t.new_zeros(()), t[1]))
        if t.shape != (3,):
            raise ValueError(f"target has shape {tuple(t.shape)}: (3,) world or (2,) plane coordinates are accepted")
        self.target = t

    def value(self, x: Tensor) -> Tensor:
        return ((self.arm.end_effector(x) - self.target) ** 2).sum(-1)

    def __repr__(self) -> str:
        return f"ReachCost(target={self.target.tolist()}, stage={self.stage!r})"


class JointLimitCost(StateCost):
    """``sum_i relu(q_i - q_max_i)^2 + relu(q_min_i - q_i)^2``: squared violation of the URDF's joint limits."""

    def __init__(self, arm, stage: str = "running") -> None:
        super().__init__(stage)
        self.arm = arm

    def value(self, x: Tensor) -> Tensor:
        over = torch.relu(x - self.arm.q_max) + torch.relu(self.arm.q_min - x)
        return (over**2).sum(-1)


def swingup_cost(
    system: ControlAffineSystem,
    energy: float = 1.0,
    tip: float = 0.2,
    control: float = 1e-3,
    lqr_q: Sequence[float] | None = None,
    lqr_r: float = 1.0,
    cap: float = 100.0,
    state: Sequence[float] | None = None,
) -> Cost:
    """The swing-up cost that makes the closed loop succeed (see ``shared/findings-acrobot-swingup.md``)::

        q(x, u) = energy * dE(x)^2 + tip * |tip(x) - top|^2 + control * |u|^2 [+ e^T diag(state) e]
        phi(x)  = energy * dE(x)^2 + min(e^T P e, cap)

    ``dE`` is the relative energy error to the upright, ``e`` the wrapped error to the upright and ``P`` the
    LQR value matrix at the upright with ``Q = diag(lqr_q)`` (default 10 on angles and positions, 1 on
    velocities) and ``R = lqr_r I``. The energy term pumps the swing, the capped LQR value steers the arrival
    into the basin of the balancing controller.
    """
    for name, value in (("energy", energy), ("tip", tip), ("control", control)):
        nonnegative(name, value)
    positive("lqr_r", lqr_r)
    positive("cap", cap)
    if lqr_q is None:
        lqr_q = [1.0 if i in system.velocity_index else 10.0 for i in range(system.nx)]
    Q = torch.diag(torch.tensor(lqr_q, dtype=torch.float64))
    R = lqr_r * torch.eye(system.nu, dtype=torch.float64)
    P = upright_lqr_value(system, Q, R)
    cost: Cost = (
        energy * EnergyError(system, stage="both")
        + tip * TipDistance(system)
        + ControlQuadratic(system.nu, 2.0 * control, dtype=system.dtype, device=system.device)
        + CappedQuadratic(system, P, cap=cap)
    )
    if state is not None:
        cost = cost + QuadraticState(system, state)
    return cost



def reach_cost(arm, target: Sequence[float] | Tensor, terminal: float = 10.0, control: float = 1e-2,
               limits: float = 100.0) -> Cost:
    """The reaching cost of a kinematic arm::

        q(x, u) = |p(x) - target|^2 + control * |u|^2 + limits * (joint-limit violation)^2
        phi(x)  = terminal * |p(x) - target|^2

    with ``p`` the end effector by batched forward kinematics (:class:`ReachCost`).
    """
    return (
        ReachCost(arm, target, stage="running")
        + terminal * ReachCost(arm, target, stage="terminal")
        + ControlQuadratic(arm.nu, 2.0 * control, dtype=arm.dtype, device=arm.device)
        + limits * JointLimitCost(arm)
    )
