"""The hot loop: K control sequences through T model steps, as one batch, accumulating the cost.

The loop over the horizon is the only Python loop; every sample (and every episode in front of the samples)
advances together.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from torch_mppi.costs import Cost
from torch_mppi.integrators import Integrator
from torch_mppi.systems.base import ControlAffineSystem


@dataclass
class Rollout:
    """Result of :func:`rollout`.

    ``cost``: ``(..., K)`` total ``S = phi(x_T) + sum_t q(x_{t+1}, u_t) dt``, ``+inf`` where a sample became
    non-finite; ``states``: ``(..., K, T + 1, nx)`` when asked for, else ``None``.
    """

    cost: Tensor
    states: Tensor | None = None


def rollout(
    system: ControlAffineSystem,
    step: Integrator,
    x0: Tensor,
    controls: Tensor,
    cost: Cost,
    dt: float,
    keep_states: bool = False,
    state_noise: Tensor | None = None,
) -> Rollout:
    """Roll ``controls (..., K, T, nu)`` out from ``x0 (..., nx)`` through ``step`` at ``dt``.

    The running cost is charged on the state each control leads to, ``q(x_{t+1}, u_t) dt`` for
    ``t = 0 .. T-1``, then ``phi(x_T)``. ``state_noise (..., K, T, nx)``, if given, is added after each step
    (the ``B dw`` term, already scaled). Samples whose state or cost are not finite get ``S = +inf``.
    """
    x = x0.unsqueeze(-2).expand(controls.shape[:-2] + x0.shape[-1:])
    horizon = controls.shape[-2]
    total = x.new_zeros(x.shape[:-1])
    states = [x] if keep_states else None
    for t in range(horizon):
        u = controls[..., t, :]
        x = step(system, x, u, dt)
        if state_noise is not None:
            x = x + state_noise[..., t, :]
        total = total + cost.running(x, u) * dt
        if states is not None:
            states.append(x)
    total = total + cost.terminal(x)
    total = torch.where(torch.isfinite(total), total, torch.full_like(total, float("inf")))
    return Rollout(cost=total, states=torch.stack(states, dim=-2) if states is not None else None)
