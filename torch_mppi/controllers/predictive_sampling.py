"""Predictive sampling (Howell et al. 2022, "Predictive Sampling: Real-time Behaviour Synthesis with MuJoCo",
MJPC's baseline): perturb the plan, roll out, keep the best sample.

The nominal plan is sample 0 (``keep_nominal``), so the plan kept is never worse, by the sampled cost, than
the one the command started from.
"""

from __future__ import annotations

import torch
from torch import Tensor

from torch_mppi.controllers.base import PlanState, Samples, SamplingController


class PredictiveSampling(SamplingController):
    """``plan <- knots_{k*}`` with ``k* = argmin_k S_k`` (see :class:`SamplingController` for the arguments)."""

    name = "predictive_sampling"

    def perturb(self, state: PlanState, drawn: Tensor, scale: Tensor) -> Tensor:
        return state.plan.unsqueeze(-3) + self.perturbations(drawn, state.plan.shape[:-2], scale)

    def update(self, state: PlanState, samples: Samples) -> tuple[PlanState, dict[str, Tensor]]:
        best = samples.cost.argmin(-1)  # (...); inf (non-finite) samples lose to any finite one
        index = torch.arange(samples.cost.shape[-1], device=best.device)
        weights = (index == best.unsqueeze(-1)).to(samples.cost.dtype)  # one-hot
        plan = torch.einsum("...k,...knu->...nu", weights, samples.knots)
        return PlanState(plan), {"weights": weights}
