"""How MPPI's perturbations are sampled: zero-mean Gaussian ``eps ~ N(0, Sigma)`` per step and control.

Sampling is split in two, so that the random numbers of a compiled command are the eager command's:
:meth:`GaussianNoise.draw` takes what is needed from a ``torch.Generator`` (eagerly) and
:meth:`GaussianNoise.transform` turns it into perturbations with plain tensor operations (compilable).
With ``rng="counter"`` (the default) the draw is one 32-bit key and the normals are computed from it by a
counter-based generator (a 32-bit integer hash of each element's index, then Box-Muller): cheap, parallel,
and identical in eager and compiled code. ``rng="torch"`` draws the normals with ``torch.randn`` instead.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi._checks import one_of, positive_definite

_M1, _M2 = 0x7FEB352D, 0x846CA68B - (1 << 32)  # the multipliers of the "lowbias32" hash, as int32


def _hash32(h: Tensor) -> Tensor:
    """Chris Wellons' lowbias32 integer hash on int32 tensors (wrapping products, logical shifts)."""
    h = h ^ ((h >> 16) & 0xFFFF)
    h = h * _M1
    h = h ^ ((h >> 15) & 0x1FFFF)
    h = h * _M2
    return h ^ ((h >> 16) & 0xFFFF)


def counter_normal(count: int, key: Tensor, dtype: torch.dtype) -> Tensor:
    """``count`` standard normals from the int32 ``key`` (0-d): Box-Muller on hashed element indices.

    Element ``i < n = ceil(count / 2)`` is ``r_i cos(a_i)`` and element ``n + i`` is ``r_i sin(a_i)``, with
    ``r = sqrt(-2 log u1)``, ``a = 2 pi u2`` and ``u1, u2`` the 24-bit uniforms in ``(0, 1)`` of the hashes of
    ``i ^ key`` and ``(n + i) ^ key``. Computed in ``dtype`` (in float32 the eager and the compiled logarithm
    and cosine differ in the last bit, which would separate a float64 eager and compiled command by 1e-7).
    """
    n = (count + 1) // 2
    index = torch.arange(2 * n, dtype=torch.int32, device=key.device)
    bits = (_hash32(index ^ key) >> 8) & 0xFFFFFF
    uniform = bits.to(dtype) * 2.0**-24 + 2.0**-25
    radius = torch.sqrt(-2.0 * torch.log(uniform[:n]))
    angle = (2 * math.pi) * uniform[n:]
    return torch.cat((radius * torch.cos(angle), radius * torch.sin(angle)))[:count]


class GaussianNoise:
    """Gaussian perturbations with covariance ``Sigma (nu, nu)``.

    Give either ``std`` (a scalar or ``(nu,)``: diagonal ``Sigma = diag(std^2)``) or a full ``sigma``.
    Samples are ``L z`` with ``L`` the Cholesky factor of ``Sigma`` and ``z ~ N(0, I)``; ``rng`` says how
    ``z`` is drawn (``"counter"`` or ``"torch"``, see the module's docstring).
    """

    def __init__(
        self,
        nu: int,
        std: float | Tensor | None = None,
        sigma: Tensor | None = None,
        dtype: torch.dtype | None = None,
        device: torch.device | str | None = None,
        rng: str = "counter",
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
        self.rng = one_of("rng", rng, ("counter", "torch"))
        self.sigma = sigma
        self.chol = positive_definite("noise sigma", sigma)
        self.precision = torch.cholesky_inverse(self.chol)  # Sigma^-1
        diagonal = bool(torch.equal(self.chol, torch.diag(torch.diagonal(self.chol))))
        std_d = torch.diagonal(self.chol).clone()
        self._std: float | Tensor | None = (float(std_d[0]) if nu == 1 else std_d) if diagonal else None

    def draw(self, shape: tuple[int, ...], generator: torch.Generator | None = None) -> Tensor:
        """What :meth:`transform` needs from ``generator`` for perturbations of shape ``(*shape, nu)``."""
        if self.rng == "counter":
            device = self.sigma.device
            return torch.randint(-(2**31), 2**31 - 1, (), generator=generator, dtype=torch.int32, device=device)
        return torch.randn(*shape, self.nu, generator=generator, dtype=self.sigma.dtype, device=self.sigma.device)

    def transform(self, shape: tuple[int, ...], drawn: Tensor) -> Tensor:
        """Perturbations ``(*shape, nu)`` from what :meth:`draw` returned."""
        if self.rng == "counter":
            count = math.prod(shape) * self.nu
            z = counter_normal(count, drawn, self.sigma.dtype).reshape(*shape, self.nu)
        else:
            z = drawn
        return z * self._std if self._std is not None else z @ self.chol.T

    def sample(self, shape: tuple[int, ...], generator: torch.Generator | None = None) -> Tensor:
        """One tensor of perturbations of shape ``(*shape, nu)``, e.g. ``(K, T, nu)``."""
        return self.transform(shape, self.draw(shape, generator))

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None) -> GaussianNoise:
        return GaussianNoise(self.nu, sigma=self.sigma.to(device=device, dtype=dtype), dtype=dtype, device=device,
                             rng=self.rng)
