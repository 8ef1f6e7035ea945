"""Model Predictive Path Integral control (seed Algorithm 1; Williams et al. 2017's information-theoretic form).

One command: perturb the plan's knots with ``eps_k ~ N(0, Sigma)``, roll out the ``K`` samples, give each the
cost ``S_k = S(tau_k) + lambda sum_i u_i^T Sigma^-1 eps_{k,i}``, weight them by
``w_k = softmax(-S_k / lambda)`` (eq. 2.13, computed in log space) and move the plan by ``sum_k w_k eps_k``
(eq. 2.16 with ``H^-1 calG = I`` when the noise enters through the control channel).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi import _checks
from torch_mppi.controllers.base import Samples, SamplingController


def mppi_weights(cost: Tensor, temperature: Tensor | float) -> Tensor:
    """``w_k = exp(-S_k / lambda) / sum_j exp(-S_j / lambda)`` over the last dimension, in log space.

    ``cost (..., K)``; ``temperature`` a scalar or ``(...)``. Samples with ``S = inf`` or NaN get weight 0;
    where every sample is non-finite the weights are all 0.
    """
    lam = torch.as_tensor(temperature, dtype=cost.dtype, device=cost.device)
    if lam.ndim:
        lam = lam.unsqueeze(-1)
    finite = torch.isfinite(cost)
    logits = torch.where(finite, -cost / lam, torch.full_like(cost, -math.inf))
    any_finite = finite.any(dim=-1, keepdim=True)
    logits = torch.where(any_finite, logits, torch.zeros_like(logits))
    return torch.where(any_finite, torch.softmax(logits, dim=-1), torch.zeros_like(logits))


def free_energy(cost: Tensor, temperature: Tensor | float) -> Tensor:
    """``-lambda log mean_k exp(-S_k / lambda)`` over the finite samples (eq. 2.12), ``(..., K)`` -> ``(...)``."""
    lam = torch.as_tensor(temperature, dtype=cost.dtype, device=cost.device)
    finite = torch.isfinite(cost)
    logits = torch.where(finite, -cost / (lam.unsqueeze(-1) if lam.ndim else lam), torch.full_like(cost, -math.inf))
    count = finite.sum(-1).clamp(min=1).to(cost.dtype)
    return -lam * (torch.logsumexp(logits, dim=-1) - torch.log(count))


class MPPI(SamplingController):
    """MPPI over the shared sampling machinery (see :class:`SamplingController` for the plan's arguments).

    Args:
        lambda_: the temperature. With ``temperature="absolute"`` it is lambda itself; with ``"relative"``
            lambda is ``lambda_ * (median_k S_k - min_k S_k)`` of each command's state costs (a scale-free
            choice that measured better on the acrobot).
        information_cost: add the control-cost term ``lambda u^T Sigma^-1 eps`` of the information-theoretic
            derivation (it keeps the update unbiased when the plan is not zero).
        **kwargs: the arguments of :class:`SamplingController`.
    """

    kept_by_update = ("last_weights", "last_updated_plan")

    def __init__(
        self,
        *args,
        lambda_: float = 0.1,
        temperature: str = "relative",
        information_cost: bool = True,
        **kwargs,
    ) -> None:
        self.lambda_ = _checks.positive("lambda_", lambda_)
        self.temperature = _checks.one_of("temperature", temperature, ("absolute", "relative"))
        self.information_cost = information_cost
        self.last_weights: Tensor | None = None  # (..., K) of the last command, for recording
        self.last_updated_plan: Tensor | None = None  # (..., N, nu) the last update, before clamping and shift
        super().__init__(*args, **kwargs)

    def noise_shape(self, plan: Tensor) -> tuple[int, ...]:
        return (self.horizon, *plan.shape[:-2], self.num_samples)  # sampled (N, ..., K): K inside in memory

    def perturb(self, plan: Tensor, drawn: Tensor | None = None) -> Tensor:
        shape = self.noise_shape(plan)
        z = self.noise.transform(shape, self.noise.draw(shape, self.generator) if drawn is None else drawn)
        return z.movedim(0, -2)  # (..., K, N, nu)

    def compile_key(self) -> tuple:
        return (*super().compile_key(), self.lambda_, self.temperature, self.information_cost)

    def temperature_of(self, cost: Tensor) -> Tensor:
        """The lambda of this command, ``(...)``."""
        if self.temperature == "absolute":
            return torch.full(cost.shape[:-1], self.lambda_, dtype=cost.dtype, device=cost.device)
        finite = torch.isfinite(cost)
        lowest = torch.where(finite, cost, torch.full_like(cost, torch.finfo(cost.dtype).max)).amin(-1)
        # the (lower) median of the finite costs: non-finite ones are left out as NaN
        median = torch.where(finite, cost, torch.full_like(cost, float("nan"))).nanmedian(-1).values
        spread = torch.where(finite.any(-1), median - lowest, torch.ones_like(lowest))
        return self.lambda_ * spread.clamp(min=1e-6)

    def update(self, plan: Tensor, samples: Samples) -> tuple[Tensor, dict[str, Tensor]]:
        lam = self.temperature_of(samples.cost)
        cost = samples.cost
        if self.information_cost:
            # lambda * sum_i u_i^T Sigma^-1 eps_i, per sample
            info = torch.einsum("...nu,uv,...knv->...k", plan, self.noise.precision, samples.eps)
            cost = cost + lam.unsqueeze(-1) * info
        weights = mppi_weights(cost, lam)
        finite = torch.isfinite(cost)
        any_finite = finite.any(-1)
        step = torch.einsum("...k,...knu->...nu", weights, samples.eps)
        new_plan = plan + step  # all weights 0 where nothing is finite: the plan is kept
        self.last_weights, self.last_updated_plan = weights, new_plan
        state_finite = torch.isfinite(samples.cost)
        masked = torch.where(state_finite, samples.cost, torch.zeros_like(samples.cost))
        info = {
            "ess": torch.where(any_finite, 1.0 / (weights**2).sum(-1).clamp(min=1e-30), torch.zeros_like(lam)),
            "free_energy": free_energy(cost, lam),
            "min_cost": samples.cost.amin(-1),
            "mean_cost": masked.sum(-1) / state_finite.sum(-1).clamp(min=1),
            "temperature": lam,
            "nonfinite": (~finite).sum(-1),
            "kept_plan": (~any_finite).to(torch.int64),
        }
        return new_plan, info
