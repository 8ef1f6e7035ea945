"""The control gain of the path-integral update when noise and control enter through different channels."""

from __future__ import annotations

import torch
from torch import Tensor


def path_integral_gain(G: Tensor, B: Tensor) -> Tensor:
    """``H^-1 calG`` of eq. 2.16-2.17, with ``H = G^T Sigma^-1 G``, ``calG = G^T Sigma^-1 B``, ``Sigma = B B^T``.

    ``G (..., nx, nu)``, ``B (..., nx, nw)`` -> ``(..., nu, nw)``. ``Sigma`` is singular for an underactuated
    system (noise in fewer directions than states), so its pseudo-inverse is used. When the noise enters
    through the control channel, ``B = G L``, the gain is ``L`` and eq. 2.16 is the standard update
    ``sum_k w_k eps_k`` with ``eps_k = L z_k``.
    """
    sigma_pinv = torch.linalg.pinv(B @ B.transpose(-1, -2), hermitian=True)
    H = G.transpose(-1, -2) @ sigma_pinv @ G
    calG = G.transpose(-1, -2) @ sigma_pinv @ B
    return torch.linalg.solve(H, calG)
