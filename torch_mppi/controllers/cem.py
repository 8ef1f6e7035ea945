"""The cross-entropy method as MPC (Rubinstein 1999; Botev et al. 2013; as in MJPC and hydrax).

Sample knots around the mean with a per-knot standard deviation, take the ``num_elites`` lowest-cost samples
(the elites), and move the mean and the standard deviation towards the elites' with smoothing ``alpha``::

    mean <- (1 - alpha) mean + alpha mean(elites),   std <- max((1 - alpha) std + alpha std(elites), min_std)

The standard deviation is part of the state: it is carried from one command to the next (shifted with the
plan, the noise's std entering at the end) and, compiled, is an input and output of the command's graphs.
The sampling distribution is a diagonal Gaussian per knot in the noise's basis. With a diagonal noise (``std``)
that is each control with its own std, starting from the noise's. With correlations between the controls (a full
``sigma``, a square ``factor`` ``L``: e.g. a part common to a quadrotor's four rotors) CEM samples
``plan + L (s * z)`` and adapts ``s``, the std along each column of ``L`` (starting from 1, so the first samples
have the noise's covariance), from the elites' deviations mapped back through ``L^-1``; ``min_std`` floors the
std along each column in the controls' units (``s_j |L_j| >= min_std``). Coloured noise keeps its time
correlation either way; a low-rank ``factor`` (fewer normals than controls) is refused.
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
        min_std: the floor of the standard deviation (>= 0), in the controls' units; the initial one is the
            noise's (with correlated noise, along each column of its factor: see the module).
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
        chol = self.noise.chol
        #: the noise's factor where it correlates the controls (its basis: see the module), else None
        self.basis = None if bool(torch.equal(chol, torch.diag(torch.diagonal(chol)))) else chol
        if self.basis is None:
            self.initial_std, self.std_floor = self.noise.std, None  # (nu,): std in the controls' units
        else:
            self.initial_std = torch.ones_like(self.noise.std)  # (nu,): std along each column of the basis
            self.basis_inverse = torch.linalg.inv(chol)
            self.basis_norm = torch.linalg.vector_norm(chol, dim=0)  # |L_j|: a unit of s_j in the controls' units
            self.std_floor = self.min_std / self.basis_norm

    def init_state(self, batch_shape: tuple[int, ...] = ()) -> CEMState:
        plan = super().init_state(batch_shape).plan
        return CEMState(plan, self.initial_std.expand(plan.shape).clone())

    def perturb(self, state: CEMState, drawn: Tensor, scale: Tensor) -> Tensor:
        z = self.noise.standard(self.noise_shape(state.plan.shape[:-2]), drawn).movedim(0, -2)  # (..., K, N, nu)
        deviation = (state.std * scale).unsqueeze(-3) * z
        if self.basis is not None:
            deviation = deviation @ self.basis.T
        return state.plan.unsqueeze(-3) + deviation

    def update(self, state: CEMState, samples: Samples) -> tuple[CEMState, dict[str, Tensor]]:
        worst_first = samples.cost.topk(self.num_elites, dim=-1, largest=False)
        elites = torch.zeros_like(samples.cost).scatter(-1, worst_first.indices, 1.0 / self.num_elites)
        mean = torch.einsum("...k,...knu->...nu", elites, samples.knots)
        deviation = samples.knots - mean.unsqueeze(-3)
        if self.basis is not None:
            deviation = deviation @ self.basis_inverse.T  # (the deviations' normals along the basis)
        var = torch.einsum("...k,...knu->...nu", elites, deviation * deviation)
        a = self.alpha
        plan = (1 - a) * state.plan + a * mean
        std = (1 - a) * state.std + a * var.sqrt()
        std = std.clamp(min=self.min_std) if self.std_floor is None else torch.maximum(std, self.std_floor)
        in_units = std if self.basis is None else std * self.basis_norm
        extras = {"weights": elites, "elite_threshold": worst_first.values[..., -1],
                  "std": in_units.mean(dim=(-2, -1))}
        return CEMState(plan, std), extras

    def shift(self, state: CEMState, seconds: float | None = None) -> CEMState:
        return CEMState(self.shifted(state.plan, self.u_init, seconds),
                        self.shifted(state.std, self.initial_std, seconds))
