"""The control-affine system interface: ``dx = (f(x) + G(x) u) dt + B(x) dw`` (seed eq. 2.5).

Every state is ``(..., nx)`` and every control ``(..., nu)``: leading dimensions are batch dimensions.
Physical parameters are tensors that may carry batch dimensions of their own; they broadcast against the
batch shape ``x.shape[:-1]`` (a parameter of shape ``(E, 1)`` gives one parameter set per episode of a
``(E, K, nx)`` batch of rollouts; shape ``(E,)`` one per episode of a ``(E, nx)`` batch of plants).
"""

from __future__ import annotations

import contextlib
import copy
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any, ClassVar

import torch
from torch import Tensor

from torch_mppi.fastmath import log, sin_cos


class Components(tuple):
    """The components ``(x_0, ..., x_{n-1})`` of a batch of states, each a tensor of the batch shape.

    The physics is written on components: the fast rollout keeps every component as its own tensor whose inner
    (contiguous) dimension is the sample, and :meth:`cached` lets the costs and the dynamics evaluated at the
    same state share intermediate terms (sines, the mass matrix) instead of computing them twice.
    """

    def __new__(cls, parts: Iterable[Tensor]) -> Components:
        self = super().__new__(cls, parts)
        self.memo: dict[Any, Any] = {}
        return self

    @classmethod
    def of(cls, x: Tensor) -> Components:
        """The components of ``x (..., n)``."""
        return cls(x.unbind(-1))

    def stack(self) -> Tensor:
        """Back to one tensor ``(..., n)``."""
        return torch.stack(tuple(self), dim=-1)

    def cached(self, key: Any, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per state: the value is kept under ``key`` for every later caller."""
        memo = self.memo
        if key not in memo:
            memo[key] = compute()
        return memo[key]

    def sin(self, i: int) -> Tensor:  # the fused pair where compiled in float32 (see sin_and_cos), else torch.sin
        if _fast_math(self[i]):
            return self.cached(("sin_cos", i), lambda: sin_and_cos(self[i]))[0]
        return self.cached(("sin", i), lambda: torch.sin(self[i]))

    def cos(self, i: int) -> Tensor:
        if _fast_math(self[i]):
            return self.cached(("sin_cos", i), lambda: sin_and_cos(self[i]))[1]
        return self.cached(("cos", i), lambda: torch.cos(self[i]))

    def sin_cos_sum(self, i: int, j: int) -> tuple[Tensor, Tensor]:
        """``sin(x_i + x_j)`` and ``cos(x_i + x_j)``: in compiled code from the sines and cosines of ``x_i`` and
        ``x_j`` (two sines fewer per state), eagerly from the sum (fewer operations)."""

        def compute():
            if _as_numbers:
                si, ci, sj, cj = self.sin(i), self.cos(i), self.sin(j), self.cos(j)
                return si * cj + ci * sj, ci * cj - si * sj
            total = self[i] + self[j]
            return torch.sin(total), torch.cos(total)

        return self.cached(("sin_cos_sum", i, j), compute)


def broadcast_shapes(a: Sequence[int], b: Sequence[int]) -> torch.Size:
    """``torch.broadcast_shapes(a, b)``, without its cost when the shapes are equal (the common case)."""
    return torch.Size(a) if tuple(a) == tuple(b) else torch.broadcast_shapes(a, b)


def as_components(x: Tensor | Sequence[Tensor]) -> Components:
    """``x`` as :class:`Components` (a tensor ``(..., n)`` is split along its last dimension)."""
    if isinstance(x, Components):
        return x
    return Components.of(x) if isinstance(x, Tensor) else Components(x)


def pair_forms(cls: type, base: type, pairs: Sequence[tuple[str, str]]) -> None:
    """Make the most derived of two forms of a method win (``__init_subclass__`` helper).

    For each ``(tensor_form, component_form)`` pair: a class that defines one form and not the other gets the
    other derived from the one it defines (``base`` holds the derivations as ``_<name>_derived(self, source,
    *args)``, ``source`` the bound method to derive from).
    """
    own = cls.__dict__

    def derive(name: str, source: Callable) -> Callable:
        derived = getattr(base, f"_{name}_derived")

        def method(self, *args):
            return derived(self, source.__get__(self), *args)

        method.__name__, method.__doc__ = name, getattr(base, name).__doc__
        return method

    for a, b in pairs:
        if a in own and b not in own:
            setattr(cls, b, derive(b, own[a]))
        elif b in own and a not in own:
            setattr(cls, a, derive(a, own[b]))


_constants: dict[tuple, Tensor] = {}
_as_numbers = False


def _fast_math(x: Tensor) -> bool:
    """Whether the sine, cosine and logarithm of ``x`` are the fused operators of :mod:`torch_mppi.fastmath`: in
    float32 CPU code traced for compiling (there a sine and cosine together cost about half of the compiler's two
    calls, a logarithm about two thirds of its call)."""
    return _as_numbers and x.dtype == torch.float32 and x.device.type == "cpu"


def fast_log(x: Tensor) -> Tensor:
    """``log x`` (positive ``x``): the fused polynomial of :mod:`torch_mppi.fastmath` where
    :func:`_fast_math` says so, else ``torch.log``."""
    return log(x, fused=True) if _fast_math(x) else torch.log(x)


def sin_and_cos(x: Tensor) -> tuple[Tensor, Tensor]:
    """``(sin x, cos x)``: the fused polynomial of :mod:`torch_mppi.fastmath` where :func:`_fast_math` says so,
    else ``torch.sin`` and ``torch.cos``."""
    if _fast_math(x):
        return sin_cos(x, fused=True)
    return torch.sin(x), torch.cos(x)


def constant(value: float, like: Tensor) -> Tensor | float:
    """``value`` as a 0-d tensor of ``like``'s dtype and device (kept): in eager code a product with a Python
    number costs a conversion, about twice the product with a tensor of the right dtype. Under
    :func:`as_numbers` (while a graph is traced for compiling) ``value`` itself, a literal for the compiler."""
    if _as_numbers:
        return value
    key = (value, like.dtype, like.device)
    found = _constants.get(key)
    if found is None:
        found = _constants[key] = torch.tensor(value, dtype=like.dtype, device=like.device)
    return found


@contextlib.contextmanager
def as_numbers():
    """Within: :func:`constant` and :meth:`ControlAffineSystem.coefficients` give Python numbers for scalars."""
    global _as_numbers
    before, _as_numbers = _as_numbers, True
    try:
        yield
    finally:
        _as_numbers = before


def wrap_angle(e: Tensor) -> Tensor:
    """``e`` wrapped to ``[-pi, pi)``."""
    pi = constant(math.pi, e)
    return torch.remainder(e + pi, constant(2 * math.pi, e)) - pi


class ControlAffineSystem:
    """Base class of the systems: ``xdot = f(x) + G(x) u``, noise entering through ``B(x)``.

    Subclasses set the class attributes, list their physical parameters in ``defaults`` and implement the
    dynamics once, either on components (:meth:`derivative`, what the fast rollout calls) or on tensors
    (:meth:`dynamics`); each is derived from the other, and ``f`` and ``G`` from them (the dynamics are affine
    in ``u``). Derived constants of the parameters are computed once in :meth:`coefficients`.
    """

    nx: ClassVar[int]
    nu: int
    state_names: ClassVar[tuple[str, ...]]
    angle_mask: ClassVar[tuple[bool, ...]]  # which state components are angles (wrapped in errors)
    position_index: ClassVar[tuple[int, ...]]  # generalized positions q in x
    velocity_index: ClassVar[tuple[int, ...]]  # their velocities qdot in x, same order
    defaults: ClassVar[dict[str, float]]
    default_u_max: ClassVar[float]
    mass_groups: ClassVar[dict[str, tuple[str, ...]]] = {}  # a mass and the parameters that scale with it
    may_be_zero: ClassVar[tuple[str, ...]] = ()  # parameters allowed to be 0 (friction)

    def __init__(
        self,
        u_max: float | Tensor | None = None,
        u_min: float | Tensor | None = None,
        dtype: torch.dtype | None = None,
        device: torch.device | str | None = None,
        **params: float | Tensor,
    ) -> None:
        unknown = set(params) - set(self.defaults)
        if unknown:
            raise ValueError(
                f"unknown parameter(s) {sorted(unknown)} for {type(self).__name__}: "
                f"accepted are {sorted(self.defaults)}"
            )
        dtype = dtype or torch.get_default_dtype()
        self.params: dict[str, Tensor] = {}
        for name, default in self.defaults.items():
            value = torch.as_tensor(params.get(name, default), dtype=dtype, device=device)
            zero_ok = name in self.may_be_zero
            if not bool(torch.isfinite(value).all()) or bool((value < 0).any() if zero_ok else (value <= 0).any()):
                accepted = ">= 0" if zero_ok else "> 0"
                raise ValueError(
                    f"{type(self).__name__} parameter {name}={value.tolist()}: a finite value {accepted} is accepted"
                )
            self.params[name] = value
        u_max = self.default_u_max if u_max is None else u_max
        u_max_t = torch.as_tensor(u_max, dtype=dtype, device=device).expand(self.nu).clone()
        u_min_t = -u_max_t if u_min is None else torch.as_tensor(u_min, dtype=dtype, device=device).expand(self.nu)
        u_min_t = u_min_t.clone()
        if not bool(torch.all(u_min_t < u_max_t)) or not bool(torch.isfinite(torch.cat((u_min_t, u_max_t))).all()):
            raise ValueError(
                f"u_min={u_min_t.tolist()} and u_max={u_max_t.tolist()} are not accepted: finite bounds with "
                "u_min < u_max are required"
            )
        self.u_min, self.u_max = u_min_t, u_max_t

    # -- parameters -------------------------------------------------------------------------------
    def __getattr__(self, name: str) -> Tensor:
        params = self.__dict__.get("params")
        if params is not None and name in params:
            return params[name]
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")

    def coefficients(self) -> dict[str, Tensor]:
        """Constants derived from the parameters, computed once: tensors of the system's dtype (0-d where the
        parameters are scalars), so that the physics multiplies tensors only (a Python number in an eager
        product costs a conversion, about twice the product itself); Python numbers under :func:`as_numbers`.

        Parameters must not be changed in place; :meth:`replace` gives a copy with new ones.
        """
        cache = self.__dict__.get("_coefficients")
        if cache is None or cache[0] is not self.params:
            cache = [self.params, self.derive(**self.params), None]
            self.__dict__["_coefficients"] = cache
        if not _as_numbers:
            return cache[1]
        if cache[2] is None:
            cache[2] = {k: float(v) if v.ndim == 0 else v for k, v in cache[1].items()}
        return cache[2]

    def derive(self, **params: Tensor) -> dict[str, Tensor]:
        """The derived constants of :meth:`coefficients` from the parameters."""
        return dict(params)

    @property
    def dtype(self) -> torch.dtype:
        return self.u_max.dtype

    @property
    def device(self) -> torch.device:
        return self.u_max.device

    def replace(self, **params: float | Tensor) -> ControlAffineSystem:
        """A copy with some physical parameters replaced (tensors may carry batch dimensions; numbers are checked
        as the constructor checks them, tensors are not: they may be traced)."""
        unknown = set(params) - set(self.defaults)
        if unknown:
            raise ValueError(f"unknown parameter(s) {sorted(unknown)}: accepted are {sorted(self.defaults)}")
        new = copy.copy(self)
        new.params = dict(self.params)
        for name, value in params.items():
            if isinstance(value, int | float):  # a number is checked; a tensor (maybe traced) is taken as it is
                self._check_number(name, value)
            new.params[name] = torch.as_tensor(value, dtype=self.dtype, device=self.device)
        return new

    def _check_number(self, name: str, value: float) -> None:
        zero_ok = name in self.may_be_zero
        if not math.isfinite(value) or (value < 0 if zero_ok else value <= 0):
            accepted = ">= 0" if zero_ok else "> 0"
            raise ValueError(f"{type(self).__name__} parameter {name}={value!r}: a finite value {accepted} is accepted")

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None) -> ControlAffineSystem:
        """A copy with every tensor moved to ``device`` / cast to ``dtype``."""
        new = copy.copy(self)
        new.params = {k: v.to(device=device, dtype=dtype) for k, v in self.params.items()}
        new.u_min = self.u_min.to(device=device, dtype=dtype)
        new.u_max = self.u_max.to(device=device, dtype=dtype)
        return new

    # -- dynamics ---------------------------------------------------------------------------------
    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        pair_forms(cls, ControlAffineSystem, [("dynamics", "derivative")])

    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        """State derivative ``f(x) + G(x) u``: ``x (..., nx)``, ``u (..., nu)`` -> ``(..., nx)``."""
        raise NotImplementedError(f"{type(self).__name__} implements neither dynamics nor derivative")

    def derivative(self, x: Components, u: Sequence[Tensor]) -> tuple[Tensor, ...]:
        """:meth:`dynamics` on components: ``x`` and ``u`` tuples of tensors of the batch shape."""
        raise NotImplementedError(f"{type(self).__name__} implements neither dynamics nor derivative")

    def _dynamics_derived(self, derivative: Callable, x: Tensor, u: Tensor) -> Tensor:
        xdot = derivative(Components.of(x), u.unbind(-1))
        shape = broadcast_shapes(x.shape[:-1], u.shape[:-1])
        return torch.stack([d.expand(shape) for d in xdot], dim=-1)

    def _derivative_derived(self, dynamics: Callable, x: Components, u: Sequence[Tensor]) -> tuple[Tensor, ...]:
        return tuple(dynamics(as_components(x).stack(), torch.stack(tuple(u), dim=-1)).unbind(-1))

    def f(self, x: Tensor) -> Tensor:
        """Drift ``f(x)``: ``(..., nx)`` -> ``(..., nx)``."""
        return self.dynamics(x, x.new_zeros(x.shape[:-1] + (self.nu,)))

    def G(self, x: Tensor) -> Tensor:
        """Control matrix ``G(x)``: ``(..., nx)`` -> ``(..., nx, nu)`` (column j = response to unit u_j)."""
        drift = self.f(x)
        eye = torch.eye(self.nu, dtype=x.dtype, device=x.device)
        cols = [self.dynamics(x, eye[j].expand(x.shape[:-1] + (self.nu,))) - drift for j in range(self.nu)]
        return torch.stack(cols, dim=-1)

    def B(self, x: Tensor) -> Tensor:
        """Noise matrix ``B(x)`` of ``B(x) dw``: by default noise enters through the control channel, ``B = G``."""
        return self.G(x)

    # -- geometry and energy ----------------------------------------------------------------------
    def tip(self, x: Tensor) -> Tensor:
        """Position of the tip in the plane, ``(..., nx)`` -> ``(..., 2)`` as ``(x, y)`` with y up."""
        return torch.stack(self.tip_of(Components.of(x)), dim=-1)

    def tip_of(self, x: Components) -> tuple[Tensor, Tensor]:
        """:meth:`tip` on components: ``(x, y)`` of the tip."""
        raise NotImplementedError

    def tip_height(self, x: Tensor) -> Tensor:
        """The y coordinate of the tip, ``(..., nx)`` -> ``(...)`` (from :meth:`tip`, which a system may give
        in either form)."""
        return self.tip(x)[..., 1]

    @property
    def max_tip_height(self) -> float:
        """The largest tip height (reached upright)."""
        return float(self.tip_height(self.upright()).max())

    def energy(self, x: Tensor) -> Tensor:
        """Total mechanical energy (kinetic + potential), ``(..., nx)`` -> ``(...)``."""
        return self.energy_of(Components.of(x))

    def energy_of(self, x: Components) -> Tensor:
        """:meth:`energy` on components."""
        raise NotImplementedError

    def actuated_velocity(self, x: Tensor) -> Tensor:
        """The velocities conjugate to the controls, so that ``u . actuated_velocity(x)`` is the input power."""
        raise NotImplementedError

    def upright(self) -> Tensor:
        """The balanced goal state, ``(nx,)``."""
        raise NotImplementedError

    def hanging(self) -> Tensor:
        """The rest state hanging down, ``(nx,)``: the default initial state."""
        return torch.zeros(self.nx, dtype=self.dtype, device=self.device)

    def state_error(self, x: Tensor, goal: Tensor) -> Tensor:
        """``x - goal`` with angle components wrapped to ``[-pi, pi)``: ``(..., nx)``."""
        goal_t = torch.as_tensor(goal, dtype=x.dtype, device=x.device)
        shape = broadcast_shapes(x.shape, goal_t.shape)
        return torch.stack([e.expand(shape[:-1]) for e in self.state_error_of(Components.of(x), goal_t.unbind(-1))], -1)

    def state_error_of(self, x: Components, goal: Sequence[Tensor | float | None]) -> tuple[Tensor, ...]:
        """:meth:`state_error` on components; ``goal`` per component (``None`` or ``0.0`` for zero)."""
        out = []
        for xi, g, angle in zip(x, goal, self.angle_mask):
            if g is None or (isinstance(g, float) and g == 0.0):
                e = xi
            else:
                e = xi - (constant(g, xi) if isinstance(g, float) else g)
            out.append(wrap_angle(e) if angle else e)
        return tuple(out)

    def __repr__(self) -> str:
        ps = ", ".join(f"{k}={v.tolist() if v.numel() < 5 else tuple(v.shape)}" for k, v in self.params.items())
        return f"{type(self).__name__}({ps}, u_max={self.u_max.tolist()})"


class TwoDofMechanism(ControlAffineSystem):
    """A two-degree-of-freedom mechanism ``A(q) qddot = b(q, qdot) + E u``, state ``[q1, q1dot, q2, q2dot]``.

    Subclasses give the 2x2 matrix ``A(q)`` and the right-hand side ``b(q, qdot)`` entry by entry, so that
    they read like the seed's equations; the 2x2 system is solved in closed form (Cramer's rule).
    """

    nx = 4
    position_index = (0, 2)
    velocity_index = (1, 3)

    def lhs(self, x: Components) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Entries ``(a11, a12, a21, a22)`` of ``A(q)`` (tensors of the batch shape, or constants)."""
        raise NotImplementedError

    def rhs(self, x: Components, u: Sequence[Tensor]) -> tuple[Tensor, Tensor]:
        """Entries ``(b1, b2)`` of ``b(q, qdot) + E u``."""
        raise NotImplementedError

    def derivative(self, x: Components, u: Sequence[Tensor]) -> tuple[Tensor, ...]:
        a11, a12, a21, a22 = self.lhs(x)
        r1, r2 = self.rhs(x, u)
        inv_det = 1.0 / (a11 * a22 - a12 * a21)  # one division per state, not two
        qdd1 = (a22 * r1 - a12 * r2) * inv_det
        qdd2 = (a11 * r2 - a21 * r1) * inv_det
        return x[1], qdd1, x[3], qdd2
