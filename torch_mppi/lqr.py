"""Linear-quadratic tools: linearisation, discretisation and Riccati solutions (float64 recommended).

Used to shape terminal costs (the LQR value ``e^T P e`` at the upright) and to check MPPI against theory.
"""

from __future__ import annotations

import torch
from torch import Tensor

from torch_mppi.systems.base import ControlAffineSystem


def linearize(system: ControlAffineSystem, x0: Tensor, u0: Tensor | None = None) -> tuple[Tensor, Tensor]:
    """Jacobians ``A = d dynamics / dx`` ``(nx, nx)`` and ``B = d dynamics / du`` ``(nx, nu)`` at ``(x0, u0)``."""
    u0 = torch.zeros(system.nu, dtype=x0.dtype, device=x0.device) if u0 is None else u0
    A, B = torch.autograd.functional.jacobian(system.dynamics, (x0, u0))
    return A, B


def discretize(A: Tensor, B: Tensor, dt: float) -> tuple[Tensor, Tensor]:
    """Zero-order-hold discretisation: ``Ad = exp(A dt)``, ``Bd = int_0^dt exp(A s) ds B`` (one matrix exponential)."""
    nx, nu = B.shape
    block = torch.zeros(nx + nu, nx + nu, dtype=A.dtype, device=A.device)
    block[:nx, :nx], block[:nx, nx:] = A * dt, B * dt
    e = torch.linalg.matrix_exp(block)
    return e[:nx, :nx], e[:nx, nx:]


def dare(A: Tensor, B: Tensor, Q: Tensor, R: Tensor, iterations: int = 60) -> Tensor:
    """Solution ``P`` of the discrete algebraic Riccati equation
    ``P = A^T P A - A^T P B (R + B^T P B)^-1 B^T P A + Q`` by the structure-preserving doubling algorithm
    (quadratic convergence; ``(A, B)`` stabilisable)."""
    eye = torch.eye(A.shape[0], dtype=A.dtype, device=A.device)
    Ak, Gk, Hk = A, B @ torch.linalg.solve(R, B.T), Q
    for _ in range(iterations):
        W = eye + Gk @ Hk
        Winv_A = torch.linalg.solve(W, Ak)
        Winv_G = torch.linalg.solve(W, Gk)
        H_next = Hk + Ak.T @ Hk @ Winv_A
        Gk, Ak = Gk + Ak @ Winv_G @ Ak.T, Ak @ Winv_A
        converged = torch.allclose(H_next, Hk, rtol=1e-13, atol=1e-13)
        Hk = H_next
        if converged:
            break
    return 0.5 * (Hk + Hk.T)


def lqr_gain(A: Tensor, B: Tensor, R: Tensor, P: Tensor) -> Tensor:
    """Discrete LQR gain ``K = (R + B^T P B)^-1 B^T P A``, so that ``u = -K x``."""
    return torch.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def finite_horizon_lqr(
    A: Tensor, B: Tensor, Q: Tensor, R: Tensor, Qf: Tensor, horizon: int
) -> tuple[list[Tensor], list[Tensor]]:
    """Backward Riccati recursion for ``min sum_{t<N} (x_t^T Q x_t + u_t^T R u_t) + x_N^T Qf x_N``.

    Returns the gains ``K_0 .. K_{N-1}`` (``u_t = -K_t x_t``) and the value matrices ``P_0 .. P_N``.
    """
    P = Qf
    gains: list[Tensor] = []
    values: list[Tensor] = [P]
    for _ in range(horizon):
        K = lqr_gain(A, B, R, P)
        P = Q + A.T @ P @ (A - B @ K)
        gains.append(K)
        values.append(0.5 * (P + P.T))
    return gains[::-1], values[::-1]


def upright_lqr_value(
    system: ControlAffineSystem, Q: Tensor, R: Tensor, dt: float = 0.01
) -> Tensor:
    """Value matrix ``P`` of the infinite-horizon LQR about ``system.upright()``.

    The system is linearised in float64 and discretised at ``dt`` with stage cost ``(e^T Q e + u^T R u) dt``,
    so ``P`` approximates the continuous-time value ``e^T P e`` (independent of ``dt`` as ``dt -> 0``).
    """
    model = system.to(dtype=torch.float64)
    A, B = linearize(model, model.upright())
    Ad, Bd = discretize(A, B, dt)
    Q64, R64 = Q.to(torch.float64), R.to(torch.float64)
    return dare(Ad, Bd, Q64 * dt, R64 * dt).to(system.dtype)
