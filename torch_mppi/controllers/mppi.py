"""Model Predictive Path Integral control (Williams et al. 2017, 2018; the report's Algorithm 1).

One command: perturb the plan's knots with ``eps_k ~ N(0, Sigma)``, roll out the ``K`` samples, give each the
cost ``S_k = S(tau_k) + lambda sum_i u_i^T Sigma^-1 eps_{k,i}``, weight them by
``w_k = softmax(-S_k / lambda)`` (the report's eq. 2.13, in log space) and move the plan by ``sum_k w_k eps_k``
(eq. 2.16 with ``H^-1 calG = I`` when the noise enters through the control channel).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi import _checks
from torch_mppi.controllers.base import PlanState, Samples, SamplingController

ESS_ROUNDS, ESS_GRID = 5, 16  # temperature="ess": rounds of a 16-point bracketing grid on log(lambda): a
# resolution of 24 / 15^5 = 3e-5 in log(lambda), as 20 halvings (Tsallis weights can need it: a cluster of
# samples at one cost enters the ESS together)
ESS_LOG_RANGE = (-12.0, 12.0)  # log(lambda / spread) searched, spread = median - min of the costs


def finite_softmax(logits: Tensor, finite: Tensor) -> Tensor:
    """``softmax`` over the last dimension of the ``logits`` of the ``finite`` samples (the others get 0); all
    0 where no sample is finite.

    A weight below ``sqrt(tiny) K`` of the largest (``tiny`` the dtype's smallest normal number: about 4e-16 in
    float32 for K = 4096, 1e-150 in float64) is 0: otherwise it, its square (the effective sample size) or its
    product with a perturbation can be a subnormal number, on which a CPU's arithmetic is many times slower (a
    plan whose samples' costs spread widely made a compiled update ten times as long). What is dropped is below
    the rounding of the weighted mean it enters.
    """
    logits = torch.where(finite, logits, torch.full_like(logits, -math.inf))
    any_finite = finite.any(dim=-1, keepdim=True)
    shifted = logits - torch.where(any_finite, logits.amax(dim=-1, keepdim=True), torch.zeros_like(logits))
    floor = 0.5 * math.log(torch.finfo(logits.dtype).tiny) + math.log(logits.shape[-1])
    e = torch.where(shifted > floor, torch.exp(shifted), torch.zeros_like(shifted))  # the largest is exp(0) = 1
    return torch.where(any_finite, e / e.sum(dim=-1, keepdim=True).clamp(min=1.0), torch.zeros_like(logits))


def mppi_weights(cost: Tensor, temperature: Tensor | float) -> Tensor:
    """``w_k = exp(-S_k / lambda) / sum_j exp(-S_j / lambda)`` over the last dimension, in log space.

    ``cost (..., K)``; ``temperature`` a scalar or ``(...)``. Samples with ``S = inf`` or NaN get weight 0;
    where every sample is non-finite the weights are all 0.
    """
    lam = torch.as_tensor(temperature, dtype=cost.dtype, device=cost.device)
    if lam.ndim:
        lam = lam.unsqueeze(-1)
    return finite_softmax(-cost / lam, torch.isfinite(cost))


def free_energy(cost: Tensor, temperature: Tensor | float) -> Tensor:
    """``-lambda log mean_k exp(-S_k / lambda)`` over the finite samples (eq. 2.12), ``(..., K)`` -> ``(...)``."""
    lam = torch.as_tensor(temperature, dtype=cost.dtype, device=cost.device)
    finite = torch.isfinite(cost)
    logits = torch.where(finite, -cost / (lam.unsqueeze(-1) if lam.ndim else lam), torch.full_like(cost, -math.inf))
    count = finite.sum(-1).clamp(min=1).to(cost.dtype)
    return -lam * (torch.logsumexp(logits, dim=-1) - torch.log(count))


def cost_spread(cost: Tensor) -> Tensor:
    """``median_k S_k - min_k S_k`` over the finite samples, ``(..., K)`` -> ``(...)`` (at least 1e-6; 1 where none
    is finite): the scale of a relative temperature."""
    finite = torch.isfinite(cost)
    lowest = torch.where(finite, cost, torch.full_like(cost, torch.finfo(cost.dtype).max)).amin(-1)
    median = torch.where(finite, cost, torch.full_like(cost, float("nan"))).nanmedian(-1).values  # lower median
    spread = torch.where(finite.any(-1), median - lowest, torch.ones_like(lowest))
    return spread.clamp(min=1e-6)


class MPPI(SamplingController):
    """MPPI over the shared sampling machinery (see :class:`SamplingController` for the plan's arguments).

    Args:
        lambda_: the temperature. With ``temperature="absolute"`` it is lambda itself; with ``"relative"``
            lambda is ``lambda_ * (median_k S_k - min_k S_k)`` of each command's state costs (a scale-free
            choice that measured better on the acrobot); with ``"ess"`` lambda is found in each command, by
            bisection on ``log(lambda)``, so that the effective sample size is ``ess_target * K``.
        temperature: ``"absolute"``, ``"relative"`` or ``"ess"``.
        ess_target: the share of K the effective sample size aims at with ``temperature="ess"``, in (0, 1).
        information_cost: add the control-cost term ``lambda u^T Sigma^-1 eps`` of the information-theoretic
            derivation (it keeps the update unbiased when the plan is not zero).
        **kwargs: the arguments of :class:`SamplingController`.
    """

    name = "mppi"
    #: whether :meth:`log_weights` is unchanged by adding a constant to every cost (a softmax of ``-S / lambda``)
    shift_invariant: bool = True

    def __init__(
        self,
        *args,
        lambda_: float = 0.1,
        temperature: str = "relative",
        ess_target: float = 0.1,
        information_cost: bool = False,
        **kwargs,
    ) -> None:
        self.lambda_ = _checks.positive("lambda_", lambda_)
        self.temperature = _checks.one_of("temperature", temperature, ("absolute", "relative", "ess"))
        self.ess_target = _checks.open_unit("ess_target", ess_target)
        self.information_cost = bool(information_cost)
        super().__init__(*args, **kwargs)

    def perturb(self, state: PlanState, drawn: Tensor, scale: Tensor) -> Tensor:
        return state.plan.unsqueeze(-3) + self.perturbations(drawn, state.plan.shape[:-2], scale)

    # -- the weights ------------------------------------------------------------------------------
    def log_weights(self, cost: Tensor, lam: Tensor) -> Tensor:
        """Unnormalised log-weights ``(..., K)`` of the finite ``cost`` at temperature ``lam (...)``:
        ``-S_k / lambda`` (a variant with another weighting overrides this)."""
        return -cost / lam.unsqueeze(-1)

    def weights_at(self, cost: Tensor, lam: Tensor, offset: Tensor | float = 0.0) -> Tensor:
        """Normalised weights ``(..., K)`` (0 for non-finite samples); ``offset (..., K)`` is added to the
        log-weights (the information term, which does not scale with lambda)."""
        finite = torch.isfinite(cost)
        if self.shift_invariant:  # a non-finite sample's cost is replaced, its weight set to 0 below
            safe = torch.where(finite, cost, torch.zeros_like(cost))
        else:  # replaced by the lowest finite cost, so that it changes no minimum the weighting takes
            lowest = torch.where(finite, cost, torch.full_like(cost, math.inf)).amin(-1, keepdim=True)
            safe = torch.where(finite, cost, torch.where(torch.isfinite(lowest), lowest, torch.zeros_like(lowest)))
        return finite_softmax(self.log_weights(safe, lam) + offset, finite)

    def temperature_of(self, cost: Tensor, offset: Tensor | float = 0.0) -> Tensor:
        """The lambda of this command, ``(...)``."""
        if self.temperature == "absolute":
            return torch.full(cost.shape[:-1], self.lambda_, dtype=cost.dtype, device=cost.device)
        spread = cost_spread(cost)
        if self.temperature == "relative":
            return self.lambda_ * spread
        return self.ess_temperature(cost, spread, offset)

    def ess_temperature(self, cost: Tensor, spread: Tensor, offset: Tensor | float = 0.0) -> Tensor:
        """lambda with ``ESS(lambda) / K = ess_target``, found inside the command (compiled too) by a fixed
        number of rounds of bisection on ``log(lambda / spread)`` generalised to a grid: each round evaluates
        the ESS at ``ESS_GRID`` points of the bracket at once (ESS grows with lambda) and keeps the one
        interval that holds the target. A few wide rounds instead of many sequential halvings keep the
        compiled graph small."""
        lo = torch.full_like(spread, ESS_LOG_RANGE[0])
        hi = torch.full_like(spread, ESS_LOG_RANGE[1])
        target = self.ess_target * cost.shape[-1]
        steps = torch.linspace(0.0, 1.0, ESS_GRID, dtype=cost.dtype, device=cost.device)
        grid_offset = offset.unsqueeze(-2) if isinstance(offset, Tensor) else offset
        for _ in range(ESS_ROUNDS):
            grid = lo.unsqueeze(-1) + (hi - lo).unsqueeze(-1) * steps  # (..., G)
            w = self.weights_at(cost.unsqueeze(-2), spread.unsqueeze(-1) * torch.exp(grid), grid_offset)
            ess = 1.0 / (w * w).sum(-1).clamp(min=1e-30)  # (..., G)
            above = (ess < target).sum(-1, keepdim=True).clamp(1, ESS_GRID - 1)  # first grid point reaching it
            lo, hi = grid.gather(-1, above - 1).squeeze(-1), grid.gather(-1, above).squeeze(-1)
        return spread * torch.exp(0.5 * (lo + hi))

    def information(self, state: PlanState, samples: Samples) -> Tensor | float:
        """``sum_i u_i^T Sigma^-1 eps_i`` per sample, ``(..., K)`` (0 without ``information_cost``)."""
        if not self.information_cost:
            return 0.0
        return torch.einsum("...nu,uv,...knv->...k", state.plan, self.noise.precision, samples.eps)

    # -- the update -------------------------------------------------------------------------------
    def update(self, state: PlanState, samples: Samples) -> tuple[PlanState, dict[str, Tensor]]:
        info = self.information(state, samples)
        offset = -info if isinstance(info, Tensor) else 0.0  # -S_k / lambda = -cost_k / lambda - info_k
        lam = self.temperature_of(samples.cost, offset)
        weights = self.weights_at(samples.cost, lam, offset)
        step = torch.einsum("...k,...knu->...nu", weights, samples.eps)
        new = PlanState(state.plan + step)  # all weights 0 where nothing is finite: the plan is kept
        total = samples.cost + lam.unsqueeze(-1) * info
        return new, {"weights": weights, "free_energy": free_energy(total, lam), "temperature": lam}
