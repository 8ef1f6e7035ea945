"""How MPPI's perturbations are sampled: zero-mean Gaussian ``eps ~ N(0, Sigma)`` per step and control."""

from __future__ import annotations

import torch
from torch import Tensor

from torch_mppi._checks import positive_definite


class GaussianNoise:
    """Gaussian perturbations with covariance ``Sigma (nu, nu)``.

    Give exactly one of: ``std`` (a scalar or ``(nu,)``: diagonal ``Sigma = diag(std^2)``), a full positive
    definite ``sigma``, or a ``factor`` ``L (nu, m)`` for ``Sigma = L L^T`` that may be singular (``m < nu``:
    e.g. the same scalar sample on two joints, ``L = [[s], [s]]``; then :attr:`precision` is the
    pseudo-inverse). Samples are ``L z`` with ``z ~ N(0, I_m)``; ``L`` is the Cholesky factor for ``std``/``sigma``.
    """

    def __init__(
        self,
        nu: int,
        std: float | Tensor | None = None,
        sigma: Tensor | None = None,
        factor: Tensor | None = None,
        dtype: torch.dtype | None = None,
        device: torch.device | str | None = None,
    ) -> None:
        dtype = dtype or torch.get_default_dtype()
        if sum(v is not None for v in (std, sigma, factor)) != 1:
            raise ValueError("GaussianNoise takes exactly one of std (diagonal), sigma (full) or factor (low rank)")
        self.nu = nu
        self.low_rank = factor is not None
        if factor is not None:
            factor = torch.as_tensor(factor, dtype=dtype, device=device)
            if factor.ndim != 2 or factor.shape[0] != nu or not bool(torch.isfinite(factor).all()):
                raise ValueError(f"noise factor has shape {tuple(factor.shape)}: a finite ({nu}, m) matrix is accepted")
            self.chol = factor
            self.sigma = factor @ factor.T
            self.precision = torch.linalg.pinv(self.sigma, hermitian=True)
            return
        if sigma is None:
            std_t = torch.as_tensor(std, dtype=dtype, device=device).expand(nu)
            if not bool(torch.isfinite(std_t).all()) or bool((std_t <= 0).any()):
                raise ValueError(f"noise std={std_t.tolist()} is not accepted: every std must be finite and > 0")
            sigma = torch.diag(std_t**2)
        sigma = torch.as_tensor(sigma, dtype=dtype, device=device)
        if sigma.shape != (nu, nu):
            raise ValueError(f"noise sigma has shape {tuple(sigma.shape)}: shape ({nu}, {nu}) is accepted")
        self.sigma = sigma
        self.chol = positive_definite("noise sigma", sigma)
        self.precision = torch.cholesky_inverse(self.chol)  # Sigma^-1

    def sample(self, shape: tuple[int, ...], generator: torch.Generator | None = None) -> Tensor:
        """One tensor of perturbations of shape ``(*shape, nu)``, e.g. ``(K, T, nu)``."""
        m = self.chol.shape[-1]
        z = torch.randn(*shape, m, generator=generator, dtype=self.sigma.dtype, device=self.sigma.device)
        return z @ self.chol.T

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None) -> GaussianNoise:
        if self.low_rank:
            return GaussianNoise(self.nu, factor=self.chol.to(device=device, dtype=dtype), dtype=dtype, device=device)
        return GaussianNoise(self.nu, sigma=self.sigma.to(device=device, dtype=dtype), dtype=dtype, device=device)


class WienerProcess:
    """A Wiener process with ``<dxi dxi^T> = nu dt`` (seed eq. 1.5-1.7), ``nu (n, n)`` positive definite.

    Its increments over ``dt`` are ``N(0, nu dt)`` and independent, so a path started at ``x0`` has, at time
    ``t``, the Gaussian density ``rho(x, t | x0, 0) = N(x0, nu t)`` of eq. 1.7.
    """

    def __init__(self, nu: Tensor | float, n: int = 1, dtype: torch.dtype | None = None, device=None) -> None:
        dtype = dtype or torch.get_default_dtype()
        nu_t = torch.as_tensor(nu, dtype=dtype, device=device)
        if nu_t.ndim == 0:
            nu_t = nu_t * torch.eye(n, dtype=dtype, device=device)
        self.n = nu_t.shape[-1]
        self.nu = nu_t
        self.chol = positive_definite("nu", nu_t)

    def increments(self, shape: tuple[int, ...], dt: float, generator: torch.Generator | None = None) -> Tensor:
        """Independent increments ``dxi ~ N(0, nu dt)`` of shape ``(*shape, n)``."""
        z = torch.randn(*shape, self.n, generator=generator, dtype=self.nu.dtype, device=self.nu.device)
        return (dt**0.5) * z @ self.chol.T

    def paths(self, num_paths: int, steps: int, dt: float, generator: torch.Generator | None = None) -> Tensor:
        """Paths from 0: ``(num_paths, steps + 1, n)``, the value at ``t = i dt`` in column ``i``."""
        dxi = self.increments((num_paths, steps), dt, generator)
        return torch.cat((dxi.new_zeros(num_paths, 1, self.n), dxi.cumsum(dim=1)), dim=1)

    def density(self, x: Tensor, t: float) -> Tensor:
        """Eq. 1.7 for a scalar process: ``exp(-x^2 / (2 nu t)) / sqrt(2 pi nu t)``."""
        var = float(self.nu[0, 0]) * t
        return torch.exp(-(x**2) / (2 * var)) / (2 * torch.pi * var) ** 0.5
