"""The cross-entropy method as MPC (Rubinstein 1999; Botev et al. 2013; as in MJPC and hydrax).

Sample knots around the mean with a per-knot standard deviation, take the ``num_elites`` lowest-cost samples
(the elites), and move the mean and the standard deviation towards the elites' with smoothing ``alpha``::

    mean <- (1 - alpha) mean + alpha mean(elites),   std <- max((1 - alpha) std + alpha std(elites), min_std)

The standard deviation is part of the state: it is carried from one command to the next (shifted with the
plan, the noise's std entering at the end) and, compiled, is an input and output of the command's graphs.
The sampling distribution is a diagonal Gaussian per knot: of a noise with correlations (a full ``sigma``, a
square ``factor``) CEM takes the marginal std ``sqrt(diag Sigma)`` to start from, and the time correlation of
coloured noise; a low-rank ``factor`` (fewer normals than controls) is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from torch_mppi import _checks
from torch_mppi.controllers.base import Samples, SamplingController


@dataclass
class CEMState:
    """``plan (..., N, nu)``: the mean; ``std (..., N, nu)``: the sampling standard deviation of each knot."""

    plan: Tensor
    std: Tensor


class CEM(SamplingController):
    """CEM over the shared sampling machinery (see :class:`SamplingController` for the plan's arguments).

    Args:
        num_elites: the elites per command (default: ``elite_fraction * K``, at least 1).
        elite_fraction: the elites' share of K when ``num_elites`` is not given, in (0, 1].
        alpha: smoothing of the mean and std updates, in (0, 1] (1: the elites' values themselves).
        min_std: the floor of the standard deviation (>= 0); the initial one is the noise's std
            (``sqrt(diag Sigma)``: the noise's correlations between controls are not CEM's).
        **kwargs: the arguments of :class:`SamplingController`.
    """

    name = "cem"
    State = CEMState

    def __init__(self, *args, num_elites: int | None = None, elite_fraction: float = 0.1, alpha: float = 0.8,
                 min_std: float = 0.05, **kwargs) -> None:
        self.elite_fraction = _checks.unit_fraction("elite_fraction", elite_fraction)
        self.alpha = _checks.unit_fraction("alpha", alpha)
        self.min_std = _checks.nonnegative("min_std", min_std)
        super().__init__(*args, **kwargs)
        if self.noise.rank != self.model.nu:
            raise ValueError(f"noise factor of shape ({self.model.nu}, {self.noise.rank}) is not accepted with CEM: it "
                             "samples each control with its own std (a diagonal Gaussian per knot), so the noise needs "
                             f"{self.model.nu} normals per knot; give std (with scale), sigma, or a square factor")
        k = self.num_samples
        if num_elites is None:
            num_elites = max(1, int(round(self.elite_fraction * k)))
        elif _checks.at_least("num_elites", num_elites, 1) > k:
            raise ValueError(f"num_elites={num_elites} is not accepted: it must be <= num_samples={k}")
        self.num_elites = num_elites
        self.initial_std = self.noise.std  # (nu,)

    def init_state(self, batch_shape: tuple[int, ...] = ()) -> CEMState:
        plan = super().init_state(batch_shape).plan
        return CEMState(plan, self.initial_std.expand(plan.shape).clone())

    def perturb(self, state: CEMState, drawn: Tensor, scale: Tensor) -> Tensor:
        z = self.noise.standard(self.noise_shape(state.plan.shape[:-2]), drawn).movedim(0, -2)  # (..., K, N, nu)
        return state.plan.unsqueeze(-3) + (state.std * scale).unsqueeze(-3) * z

    def update(self, state: CEMState, samples: Samples) -> tuple[CEMState, dict[str, Tensor]]:
        worst_first = samples.cost.topk(self.num_elites, dim=-1, largest=False)
        elites = torch.zeros_like(samples.cost).scatter(-1, worst_first.indices, 1.0 / self.num_elites)
        mean = torch.einsum("...k,...knu->...nu", elites, samples.knots)
        deviation = samples.knots - mean.unsqueeze(-3)
        var = torch.einsum("...k,...knu->...nu", elites, deviation * deviation)
        a = self.alpha
        plan = (1 - a) * state.plan + a * mean
        std = ((1 - a) * state.std + a * var.sqrt()).clamp(min=self.min_std)
        extras = {"weights": elites, "elite_threshold": worst_first.values[..., -1],
                  "std": std.mean(dim=(-2, -1))}
        return CEMState(plan, std), extras

    def shift(self, state: CEMState, seconds: float | None = None) -> CEMState:
        return CEMState(self.shifted(state.plan, self.u_init, seconds),
                        self.shifted(state.std, self.initial_std, seconds))
