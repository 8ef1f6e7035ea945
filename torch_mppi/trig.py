"""Sine and cosine of one angle together, from plain arithmetic (for compiled float32 CPU code).

TorchInductor compiles ``torch.sin`` and ``torch.cos`` on the CPU to two separate SLEEF calls, each with its own
range reduction; in the acrobot's rollout they were about two thirds of a step. :func:`sin_cos` reduces the
angle once and evaluates both on ``[-pi/4, pi/4]`` with short polynomials (:func:`sin_cos_of`).

In a traced graph (:func:`sin_cos` with ``fused=True``) the pair is one operator, ``torch_mppi::sin_cos``, that
:func:`register_lowering` teaches TorchInductor to generate as these ~35 arithmetic operations, fused into the
loop of its consumers. Written as ~35 tensor operations instead, the compiler would inline every shared
intermediate (the reduced angle, its square) into each of its uses, over and over: a rollout chunk took three
times as long to compile. Without the lowering (another torch, or its internals moved) the operator runs as
``torch.sin`` and ``torch.cos``: slower, the same values to 1e-7.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor

# pi/2 in two float32 parts (Cody and Waite): n * _PIO2_A is exact for |n| < 2^15, and the rounding of
# _PIO2_B (3e-11) adds n * 3e-11 to the reduced angle
_PIO2_A, _PIO2_B = 1.5703125, 4.8382679e-4
# minimax polynomials on [-pi/4, pi/4] (Cephes' sinf and cosf): sin r = r + r^3 S(r^2), cos r = 1 - r^2/2 + r^4 C(r^2)
_S = (-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4)
_C = (4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5)


def sin_cos_of(x: Any, k: Callable[[float], Any], round_: Callable, floor_: Callable) -> tuple[Any, Any]:
    """``(sin x, cos x)`` from arithmetic on ``x`` (a tensor, or a value of TorchInductor's ``ops``).

    ``k`` makes a constant, ``round_`` rounds half to even, ``floor_`` floors. ``x = n pi/2 + r`` with
    ``n = round(2x / pi)`` and ``|r| <= pi/4``; the quadrant ``n mod 4`` swaps and negates the polynomial values
    of ``sin r`` and ``cos r``. In float32 the largest error for ``|x| <= 4000`` is 1.2e-7 compiled (with FMAs)
    and 1.5e-7 as tensor operations (the compiler's SLEEF sine: 1.0e-7, eager ``torch.sin``: 3.6e-8); the
    reduction loses about ``|x| * 2^-24`` beyond that.
    """
    n = round_(x * k(2 / math.pi))
    r = (x - n * k(_PIO2_A)) - n * k(_PIO2_B)
    r2 = r * r
    s = r + r * r2 * (k(_S[0]) + r2 * (k(_S[1]) + r2 * k(_S[2])))
    c = k(1.0) + r2 * (k(-0.5) + r2 * (k(_C[0]) + r2 * (k(_C[1]) + r2 * k(_C[2]))))
    half = floor_(n * k(0.5))
    odd = n - k(2.0) * half  # bit 0 of n: sine and cosine swap
    high = half - k(2.0) * floor_(half * k(0.5))  # bit 1 of n
    one, two = k(1.0), k(2.0)
    sin_x = (s + odd * (c - s)) * (one - two * high)  # quadrants 2 and 3: negative
    cos_x = (c + odd * (s - c)) * (one - two * (odd + high - two * odd * high))  # quadrants 1 and 2: negative
    return sin_x, cos_x


@torch.library.custom_op("torch_mppi::sin_cos_v1", mutates_args=())
def _sin_cos_op(x: Tensor) -> tuple[Tensor, Tensor]:
    """The operator behind ``sin_cos(x, fused=True)``; compiled through :func:`register_lowering`, and
    ``torch.sin``, ``torch.cos`` where it runs as it is. (Rename it when the lowering changes: compiled graphs
    are cached by what they call.)"""
    return torch.sin(x), torch.cos(x)


@_sin_cos_op.register_fake
def _(x: Tensor) -> tuple[Tensor, Tensor]:
    return torch.empty_like(x), torch.empty_like(x)


def sin_cos(x: Tensor, fused: bool = False) -> tuple[Tensor, Tensor]:
    """``(sin x, cos x)`` of a float32 tensor by :func:`sin_cos_of`: as tensor operations, or with
    ``fused=True`` as the one operator ``torch_mppi::sin_cos_v1`` (for graphs traced to be compiled)."""
    if fused:
        return torch.ops.torch_mppi.sin_cos_v1(x)
    return sin_cos_of(x, lambda c: c, torch.round, torch.floor)


_registered: list[bool] = []


def register_lowering() -> bool:
    """Teach TorchInductor to generate ``torch_mppi::sin_cos_v1`` as :func:`sin_cos_of` (once per process).

    Returns whether it is registered; where TorchInductor's lowering interface is not what this expects, the
    operator stays a call of ``torch.sin`` and ``torch.cos``.
    """
    if not _registered:
        try:
            from torch._inductor.lowering import make_pointwise
            from torch._inductor.lowering import register_lowering as register
            from torch._inductor.virtualized import ops

            def k(value: float):
                return ops.constant(value, torch.float32)

            def part(i: int):
                return make_pointwise(lambda v: sin_cos_of(v, k, ops.round, ops.floor)[i])

            sin_part, cos_part = part(0), part(1)

            @register(torch.ops.torch_mppi.sin_cos_v1.default, type_promotion_kind=None)
            def _lower(x):
                return sin_part(x), cos_part(x)

            _registered.append(True)
        except Exception:  # pragma: no cover - another torch: the operator runs as torch.sin and torch.cos
            _registered.append(False)
    return _registered[0]
