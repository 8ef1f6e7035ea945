"""Tsallis-MPPI (Wang et al. 2021, "Variational Inference MPC using Tsallis Divergence", eq. 13-15).

MPPI with the exponential weights replaced by the q-exponential of the Tsallis divergence::

    w_k ~ exp_q(-(S_k - S_min) / lambda),   exp_q(y) = [1 + (q - 1) y]_+^(1 / (q - 1))

For ``q > 1`` a sample counts only while ``S_k - S_min < lambda / (q - 1)``: the elite threshold, in the
diagnostics as ``elite_threshold``; ``q -> 1`` recovers MPPI's ``exp(-S_k / lambda)``; ``q < 1`` gives heavier
tails than MPPI.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi.controllers.base import PlanState, Samples
from torch_mppi.controllers.mppi import MPPI


def tsallis_log_weights(cost: Tensor, lam: Tensor, q: float) -> Tensor:
    """``log exp_q(-(S_k - S_min) / lambda)`` of finite costs ``(..., K)`` with ``lam (...)``; ``-inf`` past the
    elite threshold (``q > 1``)."""
    y = (cost - cost.amin(-1, keepdim=True)) / lam.unsqueeze(-1)  # >= 0
    if q == 1.0:
        return -y
    arg = -(q - 1.0) * y
    inside = arg > -1.0
    return torch.where(inside, torch.log1p(torch.where(inside, arg, torch.zeros_like(arg))) / (q - 1.0),
                       torch.full_like(arg, -math.inf))


class TsallisMPPI(MPPI):
    """MPPI with Tsallis weights (see :class:`MPPI` for the temperature and the other arguments).

    Args:
        q: the entropic index (``r`` in Wang et al.), > 0; 1 is MPPI.
    """

    name = "tsallis_mppi"
    shift_invariant = False  # the weights are of S - S_min

    def __init__(self, *args, q: float = 2.0, **kwargs) -> None:
        if not isinstance(q, (int, float)) or not math.isfinite(q) or q <= 0:
            raise ValueError(f"q={q!r} is not accepted: it must be a finite number > 0 (1 is MPPI)")
        self.q = float(q)
        super().__init__(*args, **kwargs)

    def log_weights(self, cost: Tensor, lam: Tensor) -> Tensor:
        return tsallis_log_weights(cost, lam, self.q)

    def update(self, state: PlanState, samples: Samples) -> tuple[PlanState, dict[str, Tensor]]:
        new, extras = super().update(state, samples)
        lowest = torch.where(torch.isfinite(samples.cost), samples.cost, torch.full_like(samples.cost, math.inf))
        width = extras["temperature"] / (self.q - 1.0) if self.q > 1.0 else torch.full_like(extras["temperature"],
                                                                                            math.inf)
        return new, {**extras, "elite_threshold": lowest.amin(-1) + width}
