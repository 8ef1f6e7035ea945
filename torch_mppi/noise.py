"""How MPPI's perturbations are sampled: zero-mean Gaussian ``eps ~ N(0, Sigma)`` per step and control."""

from __future__ import annotations

import torch
from torch import Tensor

from torch_mppi._checks import positive_definite


class GaussianNoise:
    """Gaussian perturbations with covariance ``Sigma (nu, nu)``.

    Give either ``std`` (a scalar or ``(nu,)``: diagonal ``Sigma = diag(std^2)``) or a full ``sigma``.
    Samples are ``L z`` with ``L`` the Cholesky factor of ``Sigma`` and ``z ~ N(0, I)``.
    """

    def __init__(
        self,
        nu: int,
        std: float | Tensor | None = None,
        sigma: Tensor | None = None,
        dtype: torch.dtype | None = None,
        device: torch.device | str | None = None,
    ) -> None:
        dtype = dtype or torch.get_default_dtype()
        if (std is None) == (sigma is None):
            raise ValueError("GaussianNoise takes exactly one of std (diagonal) or sigma (full covariance)")
        if sigma is None:
            std_t = torch.as_tensor(std, dtype=dtype, device=device).expand(nu)
            if not bool(torch.isfinite(std_t).all()) or bool((std_t <= 0).any()):
                raise ValueError(f"noise std={std_t.tolist()} is not accepted: every std must be finite and > 0")
            sigma = torch.diag(std_t**2)
        sigma = torch.as_tensor(sigma, dtype=dtype, device=device)
        if sigma.shape != (nu, nu):
            raise ValueError(f"noise sigma has shape {tuple(sigma.shape)}: shape ({nu}, {nu}) is accepted")
        self.nu = nu
        self.sigma = sigma
        self.chol = positive_definite("noise sigma", sigma)
        self.precision = torch.cholesky_inverse(self.chol)  # Sigma^-1

    def sample(self, shape: tuple[int, ...], generator: torch.Generator | None = None) -> Tensor:
        """One tensor of perturbations of shape ``(*shape, nu)``, e.g. ``(K, T, nu)``."""
        z = torch.randn(*shape, self.nu, generator=generator, dtype=self.sigma.dtype, device=self.sigma.device)
        return z @ self.chol.T

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None) -> "GaussianNoise":
        return GaussianNoise(self.nu, sigma=self.sigma.to(device=device, dtype=dtype), dtype=dtype, device=device)
