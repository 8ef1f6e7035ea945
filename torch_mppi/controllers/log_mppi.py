"""log-MPPI (Mohamed et al. 2022, "Autonomous Navigation of AGVs in Unknown Cluttered Environments: log-MPPI
Control Strategy", IEEE RA-L, section III): MPPI whose perturbations are drawn from a normal-log-normal mixture.

Each perturbation is ``eps = L (n * l)``, ``L`` the noise's factor (``Sigma = L L^T``), of the elementwise product
of a standard normal ``n`` and a log-normal ``l = exp(s z - s^2)`` with ``z ~ N(0, 1)`` independent of ``n``:
heavier tails than the normal, so more samples explore far from the plan (for a diagonal Sigma each element of
``eps`` is a normal times its own log-normal). The log-normal's location ``-s^2`` makes ``E[l^2] = 1``, so the
perturbations keep the noise's covariance Sigma (the choice of this implementation; the paper leaves both
parameters free). ``n`` and ``z`` are the noise's two independent sets of
:meth:`~torch_mppi.noise.GaussianNoise.standard_pair`; the product is taken by
:meth:`~torch_mppi.noise.GaussianNoise.combined_pair` (with the counter-based generator, in the loop that makes
the normals: a compiled command never stores them). The update is MPPI's.
"""

from __future__ import annotations

import torch
from torch import Tensor

from torch_mppi import _checks
from torch_mppi.controllers.mppi import MPPI


class LogMPPI(MPPI):
    """MPPI with normal-log-normal perturbations (see :class:`MPPI` for the other arguments).

    Args:
        lognormal_sigma: ``s``, the standard deviation of the log-normal factor's logarithm (> 0).
    """

    name = "log_mppi"

    def __init__(self, *args, lognormal_sigma: float = 0.6, **kwargs) -> None:
        self.lognormal_sigma = _checks.positive("lognormal_sigma", lognormal_sigma)
        super().__init__(*args, **kwargs)

    def draw(self, batch_shape: tuple[int, ...]) -> Tensor:
        return self.noise.draw_pair(self.noise_shape(batch_shape), self.generator)

    def unscaled_perturbations(self, drawn: Tensor, batch_shape: tuple[int, ...]) -> Tensor:
        s = self.lognormal_sigma
        return self.noise.scale(self.noise.combined_pair(  # (N, ..., K, m)
            self.noise_shape(batch_shape), drawn, lambda normal, z: normal * torch.exp(s * z - s * s)))
