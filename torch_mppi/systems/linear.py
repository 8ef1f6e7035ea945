"""A linear time-invariant system ``xdot = A x + B u``: the reference case for checking MPPI against LQR."""

from __future__ import annotations

import torch
from torch import Tensor

from torch_mppi.systems.base import ControlAffineSystem


class LinearSystem(ControlAffineSystem):
    """``xdot = A x + B u`` with ``A (nx, nx)`` and ``B (nx, nu)``; no angles, unbounded by default."""

    defaults: dict[str, float] = {}
    angle_mask = ()
    position_index = ()
    velocity_index = ()
    default_u_max = float("inf")

    def __init__(self, A: Tensor, B: Tensor, u_max: float | Tensor | None = None) -> None:
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"A has shape {tuple(A.shape)}: a square (nx, nx) matrix is accepted")
        if B.ndim != 2 or B.shape[0] != A.shape[0]:
            raise ValueError(f"B has shape {tuple(B.shape)}: shape ({A.shape[0]}, nu) is accepted")
        self.nx, self.nu = A.shape[0], B.shape[1]
        self.angle_mask = (False,) * self.nx
        self.state_names = tuple(f"x{i}" for i in range(self.nx))
        self.control_names = tuple(f"u{i}" for i in range(self.nu))
        super().__init__(u_max=u_max, dtype=A.dtype, device=A.device)
        self._set_matrices(A, B)

    def _set_matrices(self, A: Tensor, B: Tensor) -> None:
        self.A, self.Bu = A, B
        self._At, self._Bt = A.T.contiguous(), B.T.contiguous()  # the products below, as constants

    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        return x @ self._At + u @ self._Bt

    def G(self, x: Tensor) -> Tensor:
        return self.Bu.expand(x.shape[:-1] + self.Bu.shape)

    def to(self, *args, **kwargs) -> LinearSystem:
        new = super().to(*args, **kwargs)
        new._set_matrices(self.A.to(new.u_max), self.Bu.to(new.u_max))
        return new

    def upright(self) -> Tensor:
        return torch.zeros(self.nx, dtype=self.dtype, device=self.device)
