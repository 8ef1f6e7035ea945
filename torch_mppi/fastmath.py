"""Float32 sine and cosine for compiled kernels: one range reduction, two short polynomials, no library call.

TorchInductor's CPU code calls SLEEF for ``sin`` and ``cos``; inside a fused rollout loop every call spills the
loop's live vector registers, and a sine and a cosine of the same angle reduce the argument twice.
:func:`fast_sincos` computes both from one Cody-Waite reduction by ``pi / 2`` and the Cephes minimax
polynomials on ``[-pi/4, pi/4]``, in plain tensor operations that the compiler inlines and vectorises
(measured: the acrobot's compiled rollout about 0.8x the time with SLEEF). The compiled command uses it for
float32 only (float64 keeps ``torch.sin``/``torch.cos``); the eager command never does.

Accuracy: absolute error below 2e-7 for ``|x| <= 1e4`` (about 2 float32 ulps near 1, against 1 for
``torch.sin``), growing slowly beyond, where a float32 angle has lost its fractional digits anyway; NaN and
infinity give NaN.
"""

from __future__ import annotations

import torch
from torch import Tensor

_TWO_OVER_PI = 0.6366197723675814
_PIO2 = (1.5703125, 4.837512969970703125e-4, 7.549789954891882e-8)  # pi / 2 = sum, the first two exact in float32
_SIN = (-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4)  # sin r = r + r^3 (s0 + r^2 (s1 + r^2 s2))
_COS = (4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5)  # cos r = 1 - r^2/2 + r^4 (...)


def fast_sincos(x: Tensor) -> tuple[Tensor, Tensor]:
    """``(sin x, cos x)`` of a float32 tensor (any shape).

    ``x = k pi/2 + r`` with ``|r| <= pi/4``; ``sin r`` and ``cos r`` by polynomials; the quadrant ``k mod 4``
    swaps them (odd ``k``) and gives their signs.
    """
    k = torch.round(x * _TWO_OVER_PI)
    r = x - k * _PIO2[0] - k * _PIO2[1] - k * _PIO2[2]
    r2 = r * r
    s = r + r * r2 * (_SIN[0] + r2 * (_SIN[1] + r2 * _SIN[2]))
    c = 1.0 - 0.5 * r2 + r2 * r2 * (_COS[0] + r2 * (_COS[1] + r2 * _COS[2]))
    q = k.to(torch.int32)
    swap = (q & 1) != 0
    sin = torch.where(swap, c, s) * (1.0 - (q & 2).to(x.dtype))  # negative in quadrants 2 and 3
    cos = torch.where(swap, s, c) * (1.0 - ((q + 1) & 2).to(x.dtype))  # negative in quadrants 1 and 2
    return sin, cos
