"""Faults injected on purpose, to test that a controller survives them: a model whose rollouts turn NaN or
infinite for a chosen share of the samples, a cost that overflows, a model that raises.

These wrap a model or a cost and change nothing else; they work eagerly and compiled (the faulty samples are a
fixed mask over the sample dimension, the innermost one of the rollout's state). ``experiments/faults.py``
runs every controller against them and prints a table.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi.costs import Cost
from torch_mppi.systems.base import ControlAffineSystem


def sample_mask(num_samples: int, share: float, seed: int = 0) -> Tensor:
    """A fixed boolean mask ``(K,)`` with ``round(share * K)`` true entries at seeded random places."""
    if not 0.0 <= share <= 1.0:
        raise ValueError(f"share={share!r} is not accepted: it must be in [0, 1]")
    count = int(round(share * num_samples))
    chosen = torch.randperm(num_samples, generator=torch.Generator().manual_seed(seed))[:count]
    mask = torch.zeros(num_samples, dtype=torch.bool)
    mask[chosen] = True
    return mask


class FaultyModel:
    """``model`` whose state derivative is ``value`` (NaN by default, or +-inf) for a share of the samples.

    ``num_samples`` is the K of the rollouts it is used in (the mask is over the sample dimension, the one before
    the state's); ``raises``: every evaluation raises a ``RuntimeError`` instead. Everything else (parameters,
    bounds, geometry) is the wrapped model's: attributes are looked up there.
    """

    def __init__(self, model: ControlAffineSystem, share: float, num_samples: int, value: float = math.nan,
                 raises: bool = False, seed: int = 0) -> None:
        self.inner, self.share, self.value, self.raises = model, share, float(value), raises
        self.mask = sample_mask(num_samples, share, seed).to(model.device)

    def __getattr__(self, name: str):
        return getattr(self.__dict__["inner"], name)

    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        if self.raises:
            raise RuntimeError("FaultyModel: the model raised (an injected fault)")
        xdot = self.inner.dynamics(x, u)
        if self.share == 0.0 or xdot.ndim < 2 or xdot.shape[-2] != self.mask.shape[0]:
            return xdot  # the plant's step (one state per episode) stays healthy
        return torch.where(self.mask.unsqueeze(-1), torch.full_like(xdot, self.value), xdot)

    def __repr__(self) -> str:
        return f"FaultyModel({self.inner!r}, share={self.share}, value={self.value})"


class OverflowingCost(Cost):
    """``cost`` plus ``1e30`` per step for a share of the samples: the total overflows float32 (and is huge in
    float64)."""

    def __init__(self, cost: Cost, share: float, num_samples: int, seed: int = 0) -> None:
        self.cost, self.share = cost, share
        self.mask = sample_mask(num_samples, share, seed)

    def running(self, x: Tensor, u: Tensor) -> Tensor:
        value = self.cost.running(x, u)
        if value.ndim < 1 or value.shape[-1] != self.mask.shape[0]:
            return value
        return value + torch.where(self.mask.to(value.device), 1e30, 0.0).to(value.dtype) * 1e30

    def terminal(self, x: Tensor) -> Tensor:
        return self.cost.terminal(x)
