"""The control-affine system interface: ``dx = (f(x) + G(x) u) dt + B(x) dw`` (seed eq. 2.5).

Every state is ``(..., nx)`` and every control ``(..., nu)``: leading dimensions are batch dimensions.
Physical parameters are tensors that may carry batch dimensions of their own; they broadcast against the
batch shape ``x.shape[:-1]`` (a parameter of shape ``(E, 1)`` gives one parameter set per episode of a
``(E, K, nx)`` batch of rollouts; shape ``(E,)`` one per episode of a ``(E, nx)`` batch of plants).
"""

from __future__ import annotations

import copy
import math
from typing import ClassVar

import torch
from torch import Tensor


class ControlAffineSystem:
    """Base class of the systems: ``xdot = f(x) + G(x) u``, noise entering through ``B(x)``.

    Subclasses set the class attributes, list their physical parameters in ``defaults`` and implement
    :meth:`dynamics`; ``f`` and ``G`` are derived from it (the dynamics are affine in ``u``).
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
        if not bool(torch.all(u_min_t < u_max_t)):
            raise ValueError(f"u_min={u_min_t.tolist()} and u_max={u_max_t.tolist()}: u_min < u_max is required")
        self.u_min, self.u_max = u_min_t, u_max_t

    # -- parameters -------------------------------------------------------------------------------
    def __getattr__(self, name: str) -> Tensor:
        params = self.__dict__.get("params")
        if params is not None and name in params:
            return params[name]
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")

    @property
    def dtype(self) -> torch.dtype:
        return self.u_max.dtype

    @property
    def device(self) -> torch.device:
        return self.u_max.device

    def replace(self, **params: float | Tensor) -> ControlAffineSystem:
        """A copy with some physical parameters replaced (tensors may carry batch dimensions)."""
        unknown = set(params) - set(self.defaults)
        if unknown:
            raise ValueError(f"unknown parameter(s) {sorted(unknown)}: accepted are {sorted(self.defaults)}")
        new = copy.copy(self)
        new.params = dict(self.params)
        for name, value in params.items():
            new.params[name] = torch.as_tensor(value, dtype=self.dtype, device=self.device)
        return new

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None) -> ControlAffineSystem:
        """A copy with every tensor moved to ``device`` / cast to ``dtype``."""
        new = copy.copy(self)
        new.params = {k: v.to(device=device, dtype=dtype) for k, v in self.params.items()}
        new.u_min = self.u_min.to(device=device, dtype=dtype)
        new.u_max = self.u_max.to(device=device, dtype=dtype)
        return new

    # -- dynamics ---------------------------------------------------------------------------------
    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        """State derivative ``f(x) + G(x) u``: ``x (..., nx)``, ``u (..., nu)`` -> ``(..., nx)``."""
        raise NotImplementedError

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
        raise NotImplementedError

    def tip_height(self, x: Tensor) -> Tensor:
        """The y coordinate of the tip, ``(..., nx)`` -> ``(...)``."""
        return self.tip(x)[..., 1]

    @property
    def max_tip_height(self) -> float:
        """The largest tip height (reached upright)."""
        return float(self.tip_height(self.upright()).max())

    def energy(self, x: Tensor) -> Tensor:
        """Total mechanical energy (kinetic + potential), ``(..., nx)`` -> ``(...)``."""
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
        e = x - goal
        mask = torch.tensor(self.angle_mask, device=x.device)
        wrapped = torch.remainder(e + math.pi, 2 * math.pi) - math.pi
        return torch.where(mask, wrapped, e)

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

    def lhs(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Entries ``(a11, a12, a21, a22)`` of ``A(q)``."""
        raise NotImplementedError

    def rhs(self, x: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        """Entries ``(b1, b2)`` of ``b(q, qdot) + E u``."""
        raise NotImplementedError

    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        a11, a12, a21, a22 = self.lhs(x)
        r1, r2 = self.rhs(x, u)
        det = a11 * a22 - a12 * a21
        qdd1 = (a22 * r1 - a12 * r2) / det
        qdd2 = (a11 * r2 - a21 * r1) / det
        return torch.stack((x[..., 1], qdd1, x[..., 3], qdd2), dim=-1)
