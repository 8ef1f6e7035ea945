"""Input validation shared by the core: every check raises a ``ValueError`` that names the parameter,
the value it got and what is accepted, before any rollout starts."""

from __future__ import annotations

import math

import torch


def positive(name: str, value: float) -> float:
    """Require a finite ``value > 0``."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name}={value!r} is not accepted: it must be a finite number > 0")
    return float(value)


def nonnegative(name: str, value: float) -> float:
    """Require a finite ``value >= 0``."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name}={value!r} is not accepted: it must be a finite number >= 0")
    return float(value)


def open_unit(name: str, value: float) -> float:
    """Require a number strictly between 0 and 1."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or not 0 < value < 1:
        raise ValueError(f"{name}={value!r} is not accepted: it must be a number in (0, 1)")
    return float(value)


def unit_fraction(name: str, value: float) -> float:
    """Require a number in (0, 1]."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or not 0 < value <= 1:
        raise ValueError(f"{name}={value!r} is not accepted: it must be a number in (0, 1]")
    return float(value)


def at_least(name: str, value: int, lowest: int) -> int:
    """Require an integer ``value >= lowest``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < lowest:
        raise ValueError(f"{name}={value!r} is not accepted: it must be an integer >= {lowest}")
    return value


def one_of(name: str, value: str, accepted: tuple[str, ...]) -> str:
    """Require ``value`` to be one of ``accepted``."""
    if value not in accepted:
        raise ValueError(f"{name}={value!r} is not accepted: it must be one of {', '.join(accepted)}")
    return value


def last_dim(name: str, tensor: torch.Tensor, size: int) -> torch.Tensor:
    """Require a floating tensor of shape ``(..., size)``."""
    if not isinstance(tensor, torch.Tensor):
        raise ValueError(f"{name} must be a torch.Tensor of shape (..., {size}), got {type(tensor).__name__}")
    if not tensor.is_floating_point():
        raise ValueError(f"{name} has dtype {tensor.dtype}: a floating dtype (float32 or float64) is accepted")
    if tensor.ndim < 1 or tensor.shape[-1] != size:
        raise ValueError(f"{name} has shape {tuple(tensor.shape)}: shape (..., {size}) is accepted")
    return tensor


def finite(name: str, tensor: torch.Tensor) -> torch.Tensor:
    """Require every entry of ``tensor`` to be finite."""
    if not bool(torch.isfinite(tensor).all()):
        bad = (~torch.isfinite(tensor)).sum().item()
        shown = tensor.tolist() if tensor.numel() <= 16 else f"<a tensor of shape {tuple(tensor.shape)}>"
        raise ValueError(f"{name}={shown} is not accepted: it has {bad} non-finite entries; finite values are")
    return tensor


def bounds(name_min: str, u_min: torch.Tensor, name_max: str, u_max: torch.Tensor) -> None:
    """Require finite bounds with ``u_min < u_max`` elementwise."""
    if not bool(torch.all(u_min < u_max)) or not bool(torch.isfinite(u_min).all() and torch.isfinite(u_max).all()):
        raise ValueError(
            f"{name_min}={u_min.tolist()} and {name_max}={u_max.tolist()} are not accepted: "
            f"finite bounds with {name_min} < {name_max} in every component are required"
        )


def positive_definite(name: str, matrix: torch.Tensor) -> torch.Tensor:
    """Require a symmetric positive-definite square matrix; returns its Cholesky factor."""
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise ValueError(f"{name} has shape {tuple(matrix.shape)}: a square (n, n) matrix is accepted")
    if not torch.allclose(matrix, matrix.T, rtol=1e-6, atol=1e-9):
        raise ValueError(f"{name}={matrix.tolist()} is not accepted: it must be symmetric")
    chol, info = torch.linalg.cholesky_ex(matrix)
    if int(info) != 0 or not bool(torch.isfinite(chol).all()):
        eig = torch.linalg.eigvalsh(matrix).min().item()
        raise ValueError(
            f"{name}={matrix.tolist()} is not accepted: it must be positive definite "
            f"(smallest eigenvalue {eig:.3g} <= 0)"
        )
    return chol
