"""Discrete steps ``x_{t+1} = step(system, x_t, u_t, dt)`` of a continuous system ``xdot = dynamics(x, u)``.

Each integrator is written once, on components (``euler_of`` etc.: ``x`` a
:class:`~torch_mppi.systems.base.Components`, ``u`` a tuple of tensors, as the fast rollout calls them); the
tensor forms ``euler``, ``semi_implicit_euler``, ``rk4`` take ``x (..., nx)``, ``u (..., nu)`` (broadcastable
batch shapes) and return ``(..., nx)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from torch import Tensor

from torch_mppi._checks import one_of
from torch_mppi.systems.base import Components, ControlAffineSystem, broadcast_shapes

Integrator = Callable[[ControlAffineSystem, Tensor, Tensor, float], Tensor]
Step = Callable[[ControlAffineSystem, Components, Sequence[Tensor], float], Components]


def _axpy(x: Sequence[Tensor], k: Sequence[Tensor], a: float) -> list[Tensor]:
    """``x + a k`` component by component."""
    return [torch.add(xi, ki, alpha=a) for xi, ki in zip(x, k)]


def euler_of(system: ControlAffineSystem, x: Components, u: Sequence[Tensor], dt: float) -> Components:
    """Explicit Euler, the step of Algorithm 1: ``x + (f(x) + G(x) u) dt``."""
    return Components(_axpy(x, system.derivative(x, u), dt))


def semi_implicit_euler_of(system: ControlAffineSystem, x: Components, u: Sequence[Tensor], dt: float) -> Components:
    """Symplectic (semi-implicit) Euler: velocities first, then positions with the new velocities.

    Needs ``system.position_index`` / ``velocity_index``; a system without them falls back to explicit Euler.
    """
    qi, vi = system.position_index, system.velocity_index
    new = _axpy(x, system.derivative(x, u), dt)  # velocities are now v + dt a
    for q, v in zip(qi, vi):
        new[q] = torch.add(x[q], new[v], alpha=dt)
    return Components(new)


def rk4_of(system: ControlAffineSystem, x: Components, u: Sequence[Tensor], dt: float) -> Components:
    """Classical fourth-order Runge-Kutta with ``u`` held over the step."""
    k1 = system.derivative(x, u)
    k2 = system.derivative(Components(_axpy(x, k1, 0.5 * dt)), u)
    k3 = system.derivative(Components(_axpy(x, k2, 0.5 * dt)), u)
    k4 = system.derivative(Components(_axpy(x, k3, dt)), u)
    slope = _axpy(_axpy(_axpy(k1, k2, 2.0), k3, 2.0), k4, 1.0)  # k1 + 2 k2 + 2 k3 + k4
    return Components(_axpy(x, slope, dt / 6.0))


def _on_tensors(step: Step) -> Integrator:
    def integrate(system: ControlAffineSystem, x: Tensor, u: Tensor, dt: float) -> Tensor:
        shape = broadcast_shapes(x.shape[:-1], u.shape[:-1])
        out = step(system, Components.of(x), u.unbind(-1), dt)
        return torch.stack([c.expand(shape) for c in out], dim=-1)

    integrate.__name__, integrate.__doc__ = step.__name__.removesuffix("_of"), step.__doc__
    return integrate


euler = _on_tensors(euler_of)
semi_implicit_euler = _on_tensors(semi_implicit_euler_of)
rk4 = _on_tensors(rk4_of)

STEPS: dict[str, Step] = {"euler": euler_of, "semi_implicit_euler": semi_implicit_euler_of, "rk4": rk4_of}
INTEGRATORS: dict[str, Integrator] = {"euler": euler, "semi_implicit_euler": semi_implicit_euler, "rk4": rk4}
EVALUATIONS: dict[str, int] = {"euler": 1, "semi_implicit_euler": 1, "rk4": 4}  # dynamics calls per step


def get_integrator(name: str) -> Integrator:
    """The integrator called ``name``: one of ``euler``, ``semi_implicit_euler``, ``rk4``."""
    return INTEGRATORS[one_of("integrator", name, tuple(INTEGRATORS))]


def get_step(name: str) -> Step:
    """The component form of the integrator called ``name``."""
    return STEPS[one_of("integrator", name, tuple(STEPS))]
