"""log-MPPI (Mohamed et al. 2022, "Autonomous Navigation of AGVs in Unknown Cluttered Environments: log-MPPI
Control Strategy", IEEE RA-L, section III): MPPI whose perturbations are drawn from a normal-log-normal mixture.

Each perturbation is the product ``eps = n * l`` of a normal ``n ~ N(0, Sigma)`` and, per element, a
log-normal ``l = exp(s z - s^2)`` with ``z ~ N(0, 1)``: heavier tails than the normal, so more samples
explore far from the plan. The log-normal's location ``-s^2`` makes ``E[l^2] = 1``, so the perturbations keep
the noise's covariance Sigma (the choice of this implementation; the paper leaves both parameters free). The
update is MPPI's.
"""

from __future__ import annotations

import torch
from torch import Tensor

from torch_mppi import _checks
from torch_mppi.controllers.base import PlanState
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
        shape = self.noise_shape(batch_shape)
        return torch.stack([self.noise.draw(shape, self.generator), self.noise.draw(shape, self.generator)])

    def perturb(self, state: PlanState, drawn: Tensor, scale: Tensor) -> Tensor:
        batch = state.plan.shape[:-2]
        normal = self.noise.transform(self.noise_shape(batch), drawn[0])  # (N, ..., K, nu)
        s = self.lognormal_sigma
        lognormal = torch.exp(s * self.noise.standard(self.noise_shape(batch), drawn[1]) - s * s)
        return state.plan.unsqueeze(-3) + (normal * lognormal * scale).movedim(0, -2)
