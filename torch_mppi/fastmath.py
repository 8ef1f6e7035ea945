"""Sine, cosine and logarithm from plain arithmetic, for compiled float32 CPU code.

TorchInductor compiles ``torch.sin``, ``torch.cos`` and ``torch.log`` on the CPU to SLEEF calls: a sine and a
cosine of one angle are two calls with a range reduction each (in the acrobot's rollout about two thirds of
a step), and Box-Muller's logarithm was a third of the sampling. :func:`sin_cos_of` reduces the angle once and
evaluates both on ``[-pi/4, pi/4]`` with short polynomials; :func:`log_of` takes the exponent from the bits and
a polynomial of the mantissa (both after Cephes' ``sinf``, ``cosf`` and ``logf``).

In a traced graph (``fused=True``) each is one operator, ``torch_mppi::sin_cos_v1`` and ``torch_mppi::log_v1``,
that :func:`register_lowering` teaches TorchInductor to generate as these few dozen arithmetic operations,
fused into the loop of their consumers. Written as tensor operations instead, the compiler would inline every
shared intermediate (the reduced angle, its square) into each of its uses, over and over: a rollout chunk
took three times as long to compile. Without the lowering (its internals moved) the operators run as
``torch.sin``, ``torch.cos`` and ``torch.log``: slower, the same values to 1e-7. On a torch release the
lowering was not tested on (:data:`torch_mppi.inductor.TESTED_ON`) graphs are traced with ``torch.sin``,
``torch.cos`` and ``torch.log`` themselves (``as_numbers(fused=False)``).

Which code uses them is decided here, not by the code itself: while a graph is traced for compiling
(:func:`as_numbers`), every ``torch.sin`` and ``torch.cos`` of a float32 CPU tensor is taken from the fused pair
of that tensor (computed once per tensor, so a cost and the dynamics at the same state share it), and
:func:`fast_log` and :func:`sin_and_cos` (the noise's Box-Muller transform) are the fused operators. Physics and
costs call ``torch.sin`` and ``torch.cos`` and know nothing of this.
"""

from __future__ import annotations

import contextlib
import functools
import math
import threading
from collections.abc import Callable, Iterator
from typing import Any

import torch
from torch import Tensor
from torch.overrides import TorchFunctionMode

# pi/2 in two float32 parts (Cody and Waite): n * _PIO2_A is exact for |n| < 2^15, and the rounding of
# _PIO2_B (3e-11) adds n * 3e-11 to the reduced angle
_PIO2_A, _PIO2_B = 1.5703125, 4.8382679e-4
# minimax polynomials on [-pi/4, pi/4] (Cephes' sinf and cosf): sin r = r + r^3 S(r^2), cos r = 1 - r^2/2 + r^4 C(r^2)
_S = (-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4)
_C = (4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5)
# log(1 + f) = f - f^2/2 + f^3 P(f) on [sqrt(1/2) - 1, sqrt(2) - 1] (Cephes' logf), and ln 2 in two parts
_P = (7.0376836292e-2, -1.1514610310e-1, 1.1676998740e-1, -1.2420140846e-1, 1.4249322787e-1, -1.6668057665e-1,
      2.0000714765e-1, -2.4999993993e-1, 3.3333331174e-1)
_LN2_A, _LN2_B = 0.693359375, -2.12194440e-4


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


def log_of(x: Any, k: Callable[[float], Any], exponent_mantissa: Callable, where: Callable, to_float: Callable) -> Any:
    """``log x`` for positive normal float32 ``x`` from arithmetic (a tensor, or a value of TorchInductor's ``ops``).

    ``exponent_mantissa(x)`` splits ``x = m 2^e`` with ``m`` in ``[1, 2)`` (from the bits: ``e`` an int32);
    ``m > sqrt 2`` is halved (and ``e`` raised by 1), so that ``f = m - 1`` lies in ``[sqrt(1/2) - 1, sqrt 2 - 1]``
    where ``log(1 + f)`` is a polynomial of degree 11. Largest relative error 8e-8 (one unit in the last place).
    """
    e, m = exponent_mantissa(x)
    big = m > k(1.4142135623730951)
    m = where(big, m * k(0.5), m)
    f = m - k(1.0)
    ef = to_float(e) + where(big, k(1.0), k(0.0))
    z = f * f
    p = k(_P[0])
    for c in _P[1:]:
        p = p * f + k(c)
    y = f * z * p + ef * k(_LN2_B) - k(0.5) * z
    return f + y + ef * k(_LN2_A)


def _exponent_mantissa(x: Tensor) -> tuple[Tensor, Tensor]:
    bits = x.view(torch.int32)
    return (bits >> 23) - 127, ((bits & 0x7FFFFF) | 0x3F800000).view(torch.float32)


def _define_operators() -> bool:
    """Define ``torch_mppi::sin_cos_v1`` and ``torch_mppi::log_v1`` (``torch.library.custom_op``, torch >= 2.4).

    Each is compiled through :func:`register_lowering`, and runs as ``torch.sin``, ``torch.cos`` and
    ``torch.log`` where it runs as it is. Rename an operator when its lowering changes: compiled graphs are
    cached by what they call. Returns whether they are defined (an older torch: the fused forms are then the
    torch functions themselves).
    """
    custom_op = getattr(torch.library, "custom_op", None)
    if custom_op is None:  # pragma: no cover - torch < 2.4
        return False
    try:
        sin_cos_op = custom_op("torch_mppi::sin_cos_v1", mutates_args=())(_torch_sin_cos)
        sin_cos_op.register_fake(lambda x: (torch.empty_like(x), torch.empty_like(x)))
        log_op = custom_op("torch_mppi::log_v1", mutates_args=())(_torch_log)
        log_op.register_fake(lambda x: torch.empty_like(x))
    except Exception:  # pragma: no cover - a torch whose library interface differs
        return False
    return True


def _torch_sin_cos(x: Tensor) -> tuple[Tensor, Tensor]:
    return torch.sin(x), torch.cos(x)


def _torch_log(x: Tensor) -> Tensor:
    return torch.log(x)


OPERATORS = _define_operators()  # whether the fused operators exist in this torch


def log(x: Tensor, fused: bool = False) -> Tensor:
    """``log x`` of a positive float32 tensor by :func:`log_of`: as tensor operations, or with ``fused=True`` as
    the one operator ``torch_mppi::log_v1`` (for graphs traced to be compiled)."""
    if fused:
        return torch.ops.torch_mppi.log_v1(x) if OPERATORS else torch.log(x)
    return log_of(x, lambda c: c, _exponent_mantissa, torch.where, lambda e: e.to(torch.float32))


def sin_cos(x: Tensor, fused: bool = False) -> tuple[Tensor, Tensor]:
    """``(sin x, cos x)`` of a float32 tensor by :func:`sin_cos_of`: as tensor operations, or with
    ``fused=True`` as the one operator ``torch_mppi::sin_cos_v1`` (for graphs traced to be compiled)."""
    if fused:
        return torch.ops.torch_mppi.sin_cos_v1(x) if OPERATORS else (torch.sin(x), torch.cos(x))
    return sin_cos_of(x, lambda c: c, torch.round, torch.floor)


@functools.cache
def register_lowering() -> bool:
    """Teach TorchInductor to generate ``torch_mppi::sin_cos_v1`` as :func:`sin_cos_of` and ``torch_mppi::log_v1``
    as :func:`log_of` (once per process).

    Returns whether it is registered; where TorchInductor's lowering interface is not what this expects, the
    operators stay calls of ``torch.sin``, ``torch.cos`` and ``torch.log``.
    """
    if not OPERATORS:  # pragma: no cover - torch < 2.4
        return False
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

        def exponent_mantissa(v):
            bits = ops.to_dtype_bitcast(v, torch.int32, torch.float32)
            exponent = ops.sub(ops.bitwise_right_shift(bits, ops.constant(23, torch.int32)),
                               ops.constant(127, torch.int32))
            mantissa = ops.bitwise_or(ops.bitwise_and(bits, ops.constant(0x7FFFFF, torch.int32)),
                                      ops.constant(0x3F800000, torch.int32))
            return exponent, ops.to_dtype_bitcast(mantissa, torch.float32, torch.int32)

        log_part = make_pointwise(lambda v: log_of(v, k, exponent_mantissa, ops.where,
                                                   lambda e: ops.to_dtype(e, torch.float32)))

        @register(torch.ops.torch_mppi.log_v1.default, type_promotion_kind=None)
        def _lower_log(x):
            return log_part(x)

        return True
    except Exception:  # pragma: no cover - another torch: the operators run as torch.sin, torch.cos, torch.log
        return False


class _Tracing(threading.local):
    """Within :func:`as_numbers`, in this thread: ``traced`` (a graph is being traced for compiling) and ``fused``
    (its sines, cosines and logarithms are the fused operators). Per thread: code that runs eagerly in another
    thread meanwhile is not traced."""

    traced = False
    fused = False


_tracing = _Tracing()


def traced_for_compiling() -> bool:
    """Whether the code running now is being traced for compiling (within :func:`as_numbers`)."""
    return _tracing.traced


def _fast_math(x: Tensor) -> bool:
    """Whether the sine, cosine and logarithm of ``x`` are the fused operators: in float32 CPU code traced for
    compiling with ``fused`` (there a sine and cosine together cost about half of the compiler's two calls, a
    logarithm about two thirds of its call)."""
    return _tracing.traced and _tracing.fused and x.dtype == torch.float32 and x.device.type == "cpu"


def fast_log(x: Tensor) -> Tensor:
    """``log x`` (positive ``x``): the fused polynomial where :func:`_fast_math` says so, else ``torch.log``."""
    return log(x, fused=True) if _fast_math(x) else torch.log(x)


def sin_and_cos(x: Tensor) -> tuple[Tensor, Tensor]:
    """``(sin x, cos x)``: the fused polynomial where :func:`_fast_math` says so, else ``torch.sin`` and
    ``torch.cos``."""
    if _fast_math(x):
        return sin_cos(x, fused=True)
    return torch.sin(x), torch.cos(x)


_SINES = {torch.sin: 0, Tensor.sin: 0, torch.cos: 1, Tensor.cos: 1}


class _FusedSineCosine(TorchFunctionMode):
    """``torch.sin`` / ``torch.cos`` of a float32 CPU tensor as one half of its fused pair, computed once per
    tensor (the tensors are kept alive while the mode lives, so that an ``id`` is never reused)."""

    def __init__(self) -> None:
        super().__init__()
        self.pairs: dict[int, tuple[Tensor, tuple[Tensor, Tensor]]] = {}

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        which = _SINES.get(func)
        if which is not None and len(args) == 1 and not kwargs:
            x = args[0]
            if type(x) is Tensor and x.dtype == torch.float32 and x.device.type == "cpu":
                found = self.pairs.get(id(x))
                if found is None:
                    found = self.pairs[id(x)] = (x, sin_cos(x, fused=True))
                return found[1][which]
        return func(*args, **kwargs)


@contextlib.contextmanager
def as_numbers(fused: bool = True) -> Iterator[None]:
    """Within: code is traced for compiling (:func:`traced_for_compiling`): with ``fused``, sines, cosines and
    logarithms of float32 CPU tensors are the fused operators (else ``torch.sin``, ``torch.cos``, ``torch.log``),
    and code written on ``(..., n)`` tensors runs on the rollout's components (:mod:`torch_mppi.components`).
    Python numbers (the systems' scalar parameters, the costs' weights) are literals of the traced graph in any
    case."""
    before = _tracing.traced, _tracing.fused
    _tracing.traced, _tracing.fused = True, fused and OPERATORS
    try:
        if _tracing.fused:
            with _FusedSineCosine():
                yield
        else:
            yield
    finally:
        _tracing.traced, _tracing.fused = before
