"""The rollout's sample-innermost layout, and how code written on ``(..., n)`` tensors runs on it.

A controller's command holds the state of its ``K`` rollouts as components: ``n`` tensors of the batch shape
``(..., K)``, the sample innermost in memory (:class:`Components`). Physics, costs and integrators are written
on ``(..., n)`` tensors (``x[..., 2]``, ``x - goal``, ``(e * e * w).sum(-1)``, ``torch.stack(parts, -1)``), and
are handed the state in the form that suits how the command runs:

- eagerly, a real tensor ``(..., K, n)`` whose memory is component by component (:func:`state_view`: the
  components stacked once and viewed with the sample innermost): ``x[..., i]`` is a contiguous view;
- traced for compiling, a :class:`Stacked`: the components themselves, behind the interface of a
  ``(..., n)`` tensor. Every elementwise operation, ``x[..., i]``, ``unbind(-1)``, ``sum(-1)``, ``mean(-1)``
  and a product with a constant matrix act on the components, and ``torch.stack`` / ``torch.cat`` along the
  last dimension give a :class:`Stacked` again (within :func:`component_mode`), so the traced graph holds
  operations on ``(..., K)`` tensors only, which TorchInductor fuses into one loop over the samples (a
  ``(..., K, n)`` tensor in a graph is a buffer in memory and a loop of its own). Any other operation gets
  the components stacked into a real tensor first: the same numbers, at the cost of that buffer.

So a user's model or cost written on tensors compiles to the same loop as a built-in one.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import torch
from torch import Tensor
from torch.overrides import TorchFunctionMode

from torch_mppi.fastmath import traced_for_compiling


class Components(tuple):
    """The components ``(x_0, ..., x_{n-1})`` of a batch of states, each a tensor of the batch shape."""

    @classmethod
    def of(cls, x: Tensor | Stacked) -> Components:
        """The components of ``x (..., n)``, each of the full batch shape."""
        return cls(x.unbind(-1))

    def stack(self, dim: int = -1) -> Tensor:
        """Back to one tensor ``(..., n)`` (the components along ``dim``: ``0`` gives ``(n, ...)``)."""
        shape = torch.broadcast_shapes(*(p.shape for p in self))
        return torch.stack([p.expand(shape) for p in self], dim=dim)


def _elementwise() -> frozenset:
    names = (
        "add sub subtract mul multiply div divide true_divide floor_divide remainder fmod pow float_power neg "
        "negative abs absolute sin cos tan asin acos atan arcsin arccos arctan atan2 arctan2 sinh cosh tanh exp "
        "exp2 expm1 log log2 log10 log1p sqrt rsqrt square reciprocal sigmoid relu clamp clip clamp_min clamp_max "
        "minimum maximum fmin fmax where sign sgn floor ceil round trunc frac lt gt le ge eq ne less greater "
        "less_equal greater_equal logical_and logical_or logical_not logical_xor hypot lerp nan_to_num erf "
        "isfinite isnan isinf zeros_like ones_like full_like to type_as float double clone contiguous detach "
        "and or xor invert"
    ).split()
    found = set()
    for name in names:
        for owner, attr in ((torch, name), (Tensor, name), (Tensor, f"__{name}__"), (Tensor, f"__r{name}__")):
            fn = getattr(owner, attr, None)
            if fn is not None:
                found.add(fn)
    found.update((Tensor.__truediv__, Tensor.__rtruediv__, Tensor.__floordiv__, Tensor.__rfloordiv__,
                  Tensor.__mod__, Tensor.__rmod__, Tensor.__neg__, Tensor.__abs__, Tensor.__invert__,
                  torch.nn.functional.relu, torch.nn.functional.softplus, torch.nn.functional.silu))
    return frozenset(found)


ELEMENTWISE = _elementwise()  # the operations that act on each component alone


def _constant_values(t: Tensor) -> list | None:
    """The values of ``t`` as Python numbers if it is a constant of the graph being traced (made outside it):
    literals of the compiled code instead of loads from memory. ``None`` for a traced tensor (or where the
    tracer's interface is not what this expects)."""
    try:
        from torch.fx.experimental.proxy_tensor import disable_proxy_modes_tracing, get_proxy_mode, has_proxy_slot

        mode = get_proxy_mode()
        if mode is None or has_proxy_slot(t, mode.tracer) or t.numel() > 64:
            return None
        with disable_proxy_modes_tracing():
            return t.tolist()
    except Exception:  # noqa: BLE001 - another torch: use the tensor itself
        return None


class _NotComponentwise(Exception):
    """An operand that does not split into the components: the operation runs on the stacked tensor."""


def _split(a: Any, n: int, dtype: torch.dtype) -> list:
    """``a`` as ``n`` operands, one for each component of a ``(..., n)`` operand it broadcasts against."""
    if isinstance(a, Stacked):
        if len(a.parts) != n:
            raise _NotComponentwise
        return list(a.parts)
    if isinstance(a, Tensor):
        if a.ndim > 0 and a.shape[-1] not in (1, n):
            raise _NotComponentwise
        if a.ndim <= 1 and a.dtype == dtype:
            values = _constant_values(a)  # a constant: literals
            if values is not None:
                return [values] * n if a.ndim == 0 else values * n if len(values) == 1 else values
        if a.ndim == 0:
            return [a] * n
        return [a[..., 0]] * n if a.shape[-1] == 1 else list(a.unbind(-1))
    if isinstance(a, (list, tuple)) and any(isinstance(v, (Stacked, Tensor)) for v in a):
        raise _NotComponentwise
    return [a] * n


def _find(args: Iterable) -> Stacked | None:
    for a in args:
        if isinstance(a, Stacked):
            return a
        if isinstance(a, (list, tuple)):
            found = _find(a)
            if found is not None:
                return found
    return None


def _materialized(a: Any) -> Any:
    if isinstance(a, Stacked):
        return a.tensor()
    if isinstance(a, (list, tuple)):
        return type(a)(_materialized(v) for v in a)
    return a


def _last(dim: Any, ndim: int) -> bool:
    """Whether ``dim`` (an int, or a one-element list or tuple) is the last of ``ndim`` dimensions."""
    if isinstance(dim, (list, tuple)) and len(dim) == 1:
        dim = dim[0]
    return isinstance(dim, int) and dim in (-1, ndim - 1)


def dispatch(func: Any, args: Sequence, kwargs: dict | None = None) -> Any:
    """``func(*args, **kwargs)`` where some operands are :class:`Stacked`: on the components where it can be,
    on the stacked tensor otherwise."""
    kwargs = kwargs or {}
    x = _find((*args, *kwargs.values()))
    if x is None:
        return func(*args, **kwargs)
    handler = _STRUCTURAL.get(func)
    try:
        if handler is not None:
            return handler(*args, **kwargs)
        if func in ELEMENTWISE:
            n = len(x.parts)
            split_args = [_split(a, n, x.dtype) for a in args]
            split_kwargs = {k: _split(v, n, x.dtype) for k, v in kwargs.items()}
            out = [func(*(a[i] for a in split_args), **{k: v[i] for k, v in split_kwargs.items()}) for i in range(n)]
            if all(isinstance(o, Tensor) for o in out):
                return Stacked(out)
    except _NotComponentwise:
        pass
    return func(*_materialized(args), **{k: _materialized(v) for k, v in kwargs.items()})


class Stacked:
    """A tensor ``(..., n)`` held as its ``n`` components (tensors of the batch shape, or broadcastable to it).

    It answers ``shape``, ``ndim``, ``dtype``, ``device``, indexing, the arithmetic operators and the methods
    of a tensor; see the module's docstring for which operations act on the components. :meth:`tensor` gives
    the real stacked tensor.
    """

    __slots__ = ("parts", "shape")

    def __init__(self, parts: Iterable[Tensor]) -> None:
        self.parts = tuple(parts)
        batch = torch.broadcast_shapes(*(p.shape for p in self.parts))
        self.shape = torch.Size((*batch, len(self.parts)))

    @classmethod
    def __torch_function__(cls, func, types, args=(), kwargs=None):
        return dispatch(func, args, kwargs)

    # -- what a tensor tells about itself ---------------------------------------------------------
    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def dtype(self) -> torch.dtype:
        return self.parts[0].dtype

    @property
    def device(self) -> torch.device:
        return self.parts[0].device

    def dim(self) -> int:
        return self.ndim

    def size(self, dim: int | None = None) -> torch.Size | int:
        return self.shape if dim is None else self.shape[dim]

    def numel(self) -> int:
        return self.shape.numel()

    def __len__(self) -> int:
        return self.shape[0]

    def __repr__(self) -> str:
        return f"Stacked(shape={tuple(self.shape)}, dtype={self.dtype})"

    def tensor(self) -> Tensor:
        """The real tensor ``(..., n)``."""
        global _materializing
        before, _materializing = _materializing, True
        try:
            return Components(self.parts).stack()
        finally:
            _materializing = before

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        method = getattr(Tensor, name, None)
        if method is None or not callable(method):
            return getattr(self.tensor(), name)  # e.g. .T, .mT: on the stacked tensor
        return _Method(method, self)

    def __iter__(self) -> Iterator:
        return iter(self.tensor())

    def __bool__(self) -> bool:
        return bool(self.tensor())

    # -- operators (Python calls these directly, not through __torch_function__) ------------------
    def __getitem__(self, key: Any) -> Any:
        return _getitem(self, key)


class _Method:
    """``stacked.name(*args, **kwargs)`` as ``dispatch(Tensor.name, (stacked, *args), kwargs)``."""

    __slots__ = ("method", "owner")

    def __init__(self, method: Any, owner: Stacked) -> None:
        self.method, self.owner = method, owner

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return dispatch(self.method, (self.owner, *args), kwargs)


def _operator(name: str):
    method = getattr(Tensor, name)

    def op(self, *args):
        return dispatch(method, (self, *args))

    op.__name__ = name
    return op


for _name in ("add radd sub rsub mul rmul truediv rtruediv floordiv rfloordiv mod rmod pow rpow matmul rmatmul "
              "neg pos abs invert lt le gt ge eq ne and rand or ror xor rxor").split():
    if hasattr(Tensor, f"__{_name}__"):
        setattr(Stacked, f"__{_name}__", _operator(f"__{_name}__"))
Stacked.__hash__ = object.__hash__  # (__eq__ is elementwise, as a tensor's)


def _full(p: Tensor, shape: torch.Size) -> Tensor:
    """``p`` broadcast to ``shape`` (itself where it has that shape: the same tensor object, so that what is
    computed from it once, e.g. its sine, is found again)."""
    return p if p.shape == shape else p.expand(shape)


def _getitem(x: Stacked, key: Any) -> Any:
    """``x[key]``: the component dimension is addressed by the last index when the key reaches it (through
    ``...`` or an index for every dimension); the batch dimensions' indices apply to every component."""
    items = key if isinstance(key, tuple) else (key,)
    if any(i is None or isinstance(i, (Tensor, Stacked)) or (isinstance(i, list) and not
           all(isinstance(j, int) for j in i)) for i in items):
        return x.tensor()[key]
    if Ellipsis in items:
        at = items.index(Ellipsis)
        after = items[at + 1:]
        if len(after) == 0:
            return Stacked(p[items[:at]] for p in x.parts) if at else x
        if len(after) > 1:
            return x.tensor()[key]
        batch, last = items[:at] + (Ellipsis,), after[0]
    elif len(items) == x.ndim:
        batch, last = items[:-1], items[-1]
    elif len(items) < x.ndim:
        return Stacked(p[items] for p in x.parts)
    else:
        return x.tensor()[key]
    parts = [_full(p, x.shape[:-1]) for p in x.parts]
    if batch and batch != (Ellipsis,):
        parts = [p[batch] for p in parts]
    if isinstance(last, int):
        return parts[last]
    if isinstance(last, slice):
        return Stacked(parts[last])
    return Stacked(parts[j] for j in last)  # a list or tuple of indices


def _reduce(kind: str):
    def reduce(x: Any, dim: Any = None, keepdim: bool = False, *, dtype: torch.dtype | None = None) -> Any:
        if not isinstance(x, Stacked) or not _last(dim, x.ndim):
            raise _NotComponentwise
        total = x.parts[0]
        for p in x.parts[1:]:
            total = total + p
        if kind == "mean":
            total = total / len(x.parts)
        if dtype is not None:
            total = total.to(dtype)
        total = _full(total, x.shape[:-1])
        return total.unsqueeze(-1) if keepdim else total

    return reduce


def _unbind(x: Any, dim: int = 0) -> tuple[Tensor, ...]:
    if not isinstance(x, Stacked) or not _last(dim, x.ndim):
        raise _NotComponentwise
    return tuple(_full(p, x.shape[:-1]) for p in x.parts)


def _matmul(a: Any, b: Any) -> Any:
    """``x @ M`` for a constant matrix ``M (n, m)`` (or vector ``(n,)``): sums of the components' multiples."""
    if not isinstance(a, Stacked) or not isinstance(b, Tensor) or b.ndim not in (1, 2):
        raise _NotComponentwise
    values = _constant_values(b) if b.dtype == a.dtype else None
    if values is None or len(values) != len(a.parts):
        raise _NotComponentwise
    columns = [[row] for row in values] if b.ndim == 1 else values
    out = []
    for j in range(len(columns[0])):
        total = None
        for part, row in zip(a.parts, columns):
            if row[j] != 0.0:
                term = part * row[j]
                total = term if total is None else total + term
        out.append(total if total is not None else torch.zeros_like(a.parts[0]))
    return _full(out[0], a.shape[:-1]) if b.ndim == 1 else Stacked(out)


_STRUCTURAL = {
    Tensor.__getitem__: _getitem,
    torch.sum: _reduce("sum"), Tensor.sum: _reduce("sum"),
    torch.mean: _reduce("mean"), Tensor.mean: _reduce("mean"),
    torch.unbind: _unbind, Tensor.unbind: _unbind,
    torch.matmul: _matmul, Tensor.matmul: _matmul, Tensor.__matmul__: _matmul,
}


_materializing = False  # within Stacked.tensor(): torch.stack is the real one
_NONE = object()
# a binary operation ``c op x`` whose left operand ``c`` is a constant, as an operation of ``x`` and the number
_REFLECTED: dict[Any, Any] = {
    Tensor.add: lambda x, c: Tensor.add(x, c), Tensor.mul: lambda x, c: Tensor.mul(x, c),
    Tensor.sub: lambda x, c: torch.rsub(x, c), Tensor.div: lambda x, c: Tensor.__rtruediv__(x, c),
    Tensor.pow: lambda x, c: torch.pow(c, x),
}


def _scalar_constant(a: Any) -> float | None:
    """A 0-d floating-point constant of the graph being traced as a Python number (else ``None``)."""
    if type(a) is Tensor and a.ndim == 0 and a.dtype.is_floating_point:
        value = _constant_values(a)
        return float(value) if value is not None else None
    return None


def _literals(func: Any, args: Sequence, kwargs: dict) -> tuple[Any, Sequence, Any]:
    """``func`` and ``args`` with 0-d constants (a system's parameters, a cost's weights) as Python numbers, so
    that they are literals of the compiled code rather than loads from memory: an operation on constants
    alone is computed outside the trace (a constant again), a binary operator whose left operand is a
    constant becomes the reflected operator of the right one. Returns ``(func, args, result or _NONE)``."""
    values = [_scalar_constant(a) for a in args]
    if all(v is None for v in values):
        return func, args, _NONE
    if not any(isinstance(a, (Tensor, Stacked)) and v is None for a, v in zip(args, values)) and not any(
            isinstance(v, (Tensor, Stacked)) for v in kwargs.values()):
        from torch.fx.experimental.proxy_tensor import disable_proxy_modes_tracing

        with disable_proxy_modes_tracing():  # constants only: folded now
            return func, args, func(*args, **kwargs)
    if func not in ELEMENTWISE:
        return func, args, _NONE
    if values[0] is not None:  # the constant is the tensor the method is called on
        if func not in _REFLECTED or len(args) != 2 or kwargs:
            return func, args, _NONE
        return _REFLECTED[func], (args[1], values[0]), _NONE  # (the numbers are the same)
    return func, tuple(a if v is None else v for a, v in zip(args, values)), _NONE


class _ComponentMode(TorchFunctionMode):
    """``torch.stack`` / ``torch.cat`` along the last dimension give a :class:`Stacked`; operations with a
    :class:`Stacked` operand go to :func:`dispatch`."""

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if any(type(a) is Tensor and a.ndim == 0 for a in args):
            func, args, folded = _literals(func, args, kwargs)
            if folded is not _NONE:
                return folded
        if (func is torch.stack or func is torch.cat) and not _materializing:
            items = args[0] if args else kwargs.get("tensors")
            dim = args[1] if len(args) > 1 else kwargs.get("dim", 0)
            extra = set(kwargs) - {"tensors", "dim"}
            if not extra and isinstance(items, (list, tuple)) and items:
                stacked = _lazy_stack(func is torch.stack, list(items), dim)
                if stacked is not None:
                    return stacked
        return dispatch(func, args, kwargs)


def _lazy_stack(stack: bool, items: list, dim: Any) -> Stacked | None:
    if stack:
        if not all(type(t) is Tensor for t in items) or not isinstance(dim, int):
            return None
        shape = items[0].shape
        if dim not in (-1, len(shape)) or any(t.shape != shape for t in items):
            return None  # (torch.stack itself: its own error for unequal shapes)
        return Stacked(items)
    if not isinstance(dim, int) or not all(isinstance(t, (Tensor, Stacked)) for t in items):
        return None
    ndim = items[0].ndim
    if dim not in (-1, ndim - 1) or any(t.ndim != ndim for t in items):
        return None
    parts: list[Tensor] = []
    for t in items:
        parts.extend(t.parts if isinstance(t, Stacked) else t.unbind(-1))
    return Stacked(parts)


@contextlib.contextmanager
def component_mode() -> Iterator[None]:
    """Within (when traced for compiling): ``torch.stack`` and ``torch.cat`` along the last dimension keep the
    components (see :class:`Stacked`); elsewhere a no-op."""
    if traced_for_compiling():
        with _ComponentMode():
            yield
    else:
        yield


def state_view(x: Sequence[Tensor]) -> Tensor | Stacked:
    """The components ``x`` as the ``(..., n)`` tensor handed to physics and costs: a :class:`Stacked` when
    traced for compiling, else a real tensor whose memory is component by component."""
    if isinstance(x, (Tensor, Stacked)):
        return x
    if traced_for_compiling():
        return Stacked(x)
    shape = torch.broadcast_shapes(*(p.shape for p in x))
    return torch.stack([p.expand(shape) for p in x], dim=0).movedim(0, -1)


def layout_view(t: Tensor) -> Tensor | Stacked:
    """A tensor ``(n, ..., K)`` (components first, as the command lays out controls and noise) as the
    ``(..., K, n)`` tensor handed to physics and costs: a view (or, traced, a :class:`Stacked`)."""
    return Stacked(t.unbind(0)) if traced_for_compiling() else t.movedim(0, -1)


def components_of(x: Tensor | Stacked) -> Components:
    """``x (..., n)`` as :class:`Components`, each of the full batch shape."""
    if isinstance(x, Stacked):
        return Components(_full(p, x.shape[:-1]) for p in x.parts)
    return Components(x.unbind(-1))
