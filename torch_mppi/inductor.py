"""Compiling one traced graph with TorchInductor: :func:`compile_graph`, and what makes it cheap to build and call.

:func:`compile_graph` traces a function of tensors (``make_fx``) and compiles it with ``torch._inductor.compile``
under :data:`INDUCTOR_OPTIONS`, with a workaround for TorchInductor's cost on a small CPU (the dtype-rule table
of :func:`_dtype_rules_once`) and the fused operators of :mod:`torch_mppi.fastmath`; :func:`direct_call` then
calls the generated code without AOTAutograd's runtime wrappers where that returns exactly the same.
:func:`untraced` keeps a computation out of a traced graph. The command built from such graphs is
:mod:`torch_mppi.compiled`.

That workaround, the options and the lowerings reach into TorchInductor's private internals, which change
between torch releases: each applies only on the releases it was tested on (:data:`TESTED_ON`), and elsewhere
graphs compile with TorchInductor's defaults. The patches are process-global, so compiling holds one lock
(threads compile one after another) and every patch is undone when compiling raises.
"""

from __future__ import annotations

import contextlib
import os
import re
import threading
from collections.abc import Callable, Sequence
from typing import Any

import torch
from torch import Tensor

from torch_mppi._process import switched_off
from torch_mppi.fastmath import as_numbers, register_lowering

#: The private hooks of TorchInductor used for speed, each with the torch releases (major.minor) it was tested
#: on. On any other release a hook is skipped and TorchInductor's own behaviour stands: graphs still compile,
#: only without that optimisation. Add a release here once the compiled tests pass on it.
TESTED_ON: dict[str, tuple[str, ...]] = {
    "dtype_rules": ("2.13", "2.14"),  # _dtype_rules_once: patches DtypePropagationOpsHandler.__init__
    "direct_call": ("2.13", "2.14"),  # direct_call: watches CompiledFxGraph.__call__, then calls its current_callable
    "fastmath": ("2.13", "2.14"),  # torch_mppi.fastmath.register_lowering: lowerings via torch._inductor.lowering
    "compile_cache": ("2.13", "2.14"),  # torch_mppi.compile_cache: loads TorchInductor's generated wrapper by path
    "cpp.vec_isa_ok": ("2.13", "2.14"),  # the INDUCTOR_OPTIONS below but compile_threads (of long standing)
    "max_fusion_size": ("2.13", "2.14"),
    "cpp.enable_loop_tail_vec": ("2.13", "2.14"),
    "cpp.enable_floating_point_contract_flag": ("2.13", "2.14"),
}
TORCH_VERSION = ".".join(torch.__version__.split("+")[0].split(".")[:2])  # the running torch's major.minor

INDUCTOR_OPTIONS = {
    "compile_threads": int(os.environ.get("TORCH_MPPI_COMPILE_THREADS", "1")),  # no worker pool to start
    "cpp.vec_isa_ok": True,  # trust the CPU's flags: no probe builds and probe processes on every start
    "max_fusion_size": 4096,  # fuse a whole chunk of steps into one loop (intermediates stay in registers)
    "cpp.enable_loop_tail_vec": False,  # the last K % 16 samples by the scalar kernel: one code generation less
    "cpp.enable_floating_point_contract_flag": "fast",  # a * b + c as one FMA: a rollout chunk 0.9x as long
}


def hooks_enabled(version: str | None = None) -> frozenset[str]:
    """The hooks of :data:`TESTED_ON` that apply on torch ``version`` (major.minor; default the running one), less
    those switched off by name in ``TORCH_MPPI_OFF`` (:func:`torch_mppi._process.switched_off`)."""
    version = TORCH_VERSION if version is None else version
    if not isinstance(version, str) or not re.fullmatch(r"\d+\.\d+", version):
        raise ValueError(f"version={version!r} is not accepted: a torch release as major.minor (e.g. '2.13') is")
    off = switched_off()
    return frozenset(name for name, versions in TESTED_ON.items() if version in versions and name not in off)


# TorchInductor's config and the classes patched here are process-global: one thread compiles at a time
_LOCK = threading.RLock()


@contextlib.contextmanager
def _dtype_rules_once():
    """While compiling: set TorchInductor's table of dtype rules up once, not before every generated operation.

    ``DtypePropagationOpsHandler`` is a singleton whose ``__init__`` rebuilds the table of rules (a few hundred
    attributes and a check of them) each time the code generator asks for it, which is once per operation of
    every loop body: a fifth of the compile time of a rollout chunk. The table does not change, so after the
    first build ``__init__`` is skipped; any failure leaves the class untouched.
    """
    if "dtype_rules" not in hooks_enabled():
        yield
        return
    try:
        from torch._inductor.dtype_propagation import DtypePropagationOpsHandler as handler
    except ImportError:  # pragma: no cover
        yield
        return
    original = handler.__dict__.get("__init__")
    if original is None or not callable(original):  # pragma: no cover
        yield
        return
    built: list[int] = []

    def init_once(self) -> None:
        if id(self) not in built:
            original(self)
            built.append(id(self))

    handler.__init__ = init_once
    try:
        yield
    finally:
        handler.__init__ = original


def _positional(fn: Callable, count: int, skip: int = 0) -> Callable:
    """``fn`` of the last ``count - skip`` of exactly ``count`` positional tensors (the tracer needs a fixed
    signature; the first ``skip`` are the captured tensors, read by ``fn`` through the objects it holds)."""
    names = [f"t{i}" for i in range(count)]
    namespace: dict[str, Any] = {"fn": fn}
    exec(f"def traced({', '.join(names)}):\n    return fn({', '.join(names[skip:])})", namespace)  # noqa: S102
    return namespace["traced"]


def as_input(t: Tensor) -> Tensor:
    """A captured tensor as handed to a compiled graph: itself, or detached where it requires grad (a
    network's parameters: the graph computes no gradients, and sees the same memory)."""
    return t.detach() if t.requires_grad else t


def compile_graph(fn: Callable[..., tuple[Tensor, ...]], example_inputs: list[Tensor], numbers: bool = True,
                  captured: Sequence[Tensor] = ()) -> Callable:
    """``fn`` (tensors in, a tuple of tensors out) traced at ``example_inputs`` and compiled by TorchInductor.

    ``captured``: the tensors of the objects ``fn`` closes over (:attr:`torch_mppi.capture.Walk.tensors`). Each
    one the traced code reads is an input of the graph, never a constant of it: the result takes
    ``(*[captured[i] for i in result.used], *example_inputs)`` (:func:`as_input` of each captured one), so a value
    changed in place is seen by the next call. Code that reads a captured tensor's value in Python while it is
    traced (``.item()``, a branch on it) fails to compile (then the command runs eagerly).
    ``numbers``: trace under :func:`~torch_mppi.fastmath.as_numbers` (the fused sines and cosines, the
    components). The example inputs are handed to the compiler as fake tensors with a shape environment, which
    lets TorchInductor's on-disk caches (FX graph, AOTAutograd) serve a later process.
    """
    import torch._inductor
    import torch._inductor.config
    from torch._subclasses.fake_tensor import FakeTensorMode
    from torch.fx.experimental.symbolic_shapes import ShapeEnv

    hooks = hooks_enabled()
    cpu = torch.device(example_inputs[0].device).type == "cpu"
    options = {k: v for k, v in INDUCTOR_OPTIONS.items()  # (the C++ code generation's own: for CPU graphs only)
               if (k not in TESTED_ON or k in hooks) and (cpu or not k.startswith("cpp."))}
    with _LOCK, torch.no_grad():
        graph, used = trace(fn, example_inputs, numbers, captured)
        inputs = [as_input(captured[i]) for i in used] + list(example_inputs)
        mode = FakeTensorMode(shape_env=ShapeEnv())
        fake = [mode.from_tensor(t, static_shapes=True) for t in inputs]
        with torch._inductor.config.patch(options), _dtype_rules_once():
            compiled = torch._inductor.compile(graph, fake)
        call = direct_call(compiled, inputs)
        call.used = used  # type: ignore[attr-defined]
        call.pure = True  # type: ignore[attr-defined] # a function of its inputs alone: objects built alike share it
        return call


def trace(fn: Callable[..., tuple[Tensor, ...]], example_inputs: Sequence[Tensor], numbers: bool = True,
          captured: Sequence[Tensor] = ()) -> tuple[Any, list[int]]:
    """``fn`` traced to a graph of ATen operations (``make_fx``) as :func:`compile_graph` traces it: the graph
    (an ``fx.GraphModule`` of ``(*[captured[i] for i in used], *example_inputs)``) and ``used``."""
    from torch.fx.experimental.proxy_tensor import make_fx

    n = len(captured)
    with _LOCK, torch.no_grad():
        # torch_mppi::sin_cos_v1 as arithmetic fused into its consumers (else torch.sin and torch.cos)
        fused = "fastmath" in hooks_enabled() and register_lowering()
        traced = _positional(fn, n + len(example_inputs), n)
        with as_numbers(fused) if numbers else contextlib.nullcontext():
            # the captured tensors themselves are the tracer's first inputs: where the code reads one through
            # the objects it holds, the tracer finds that input
            graph = make_fx(traced)(*captured, *example_inputs)
        return graph, _drop_unused(graph, n)


def _drop_unused(graph: Any, count: int) -> list[int]:
    """Remove the first ``count`` inputs of the traced ``graph`` that nothing reads; the indices of the others."""
    placeholders = [node for node in graph.graph.nodes if node.op == "placeholder"][:count]
    used = []
    for i, node in enumerate(placeholders):
        if node.users:
            used.append(i)
        else:
            graph.graph.erase_node(node)
    graph.graph.lint()
    graph.recompile()
    return used


def _same_outputs(a: Any, b: Any) -> bool:
    """Whether two tuples of tensors are equal: shapes, strides, dtypes, devices and values (NaN equal to NaN)."""
    if not isinstance(a, (tuple, list)) or not isinstance(b, (tuple, list)) or len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if not (isinstance(x, Tensor) and isinstance(y, Tensor)):
            return False
        if (x.shape, x.stride(), x.dtype, x.device) != (y.shape, y.stride(), y.dtype, y.device):
            return False
        if not torch.equal(x, y) and not bool(((x == y) | (x.isnan() & y.isnan())).all()):
            return False
    return True


def direct_call(compiled: Callable, example_inputs: list[Tensor]) -> Callable:
    """``compiled`` (what ``torch._inductor.compile`` returned) as a function that calls TorchInductor's generated
    code directly, without AOTAutograd's runtime wrappers (about 4 us a call of 11 on this CPU: a command makes a
    dozen calls).

    The generated code is found by watching one call of ``compiled`` on ``example_inputs`` (its ``OutputCode``,
    a private class of TorchInductor) and used only where it returns exactly what the wrapped call returned (the
    same tensors' shapes, strides and values): where anything differs or is missing (another torch release, a
    graph whose outputs the wrappers rebuild), ``compiled`` itself is returned, as it is on a torch release not
    in :data:`TESTED_ON`.
    """
    if "direct_call" not in hooks_enabled():
        return _wrapped(compiled)
    try:
        from torch._inductor.output_code import CompiledFxGraph
    except ImportError:  # pragma: no cover - another torch release
        return _wrapped(compiled)
    seen: list[tuple[Any, list[Any]]] = []
    thread = threading.get_ident()

    def watched(self, inputs):
        if threading.get_ident() == thread:  # (another thread's compiled graphs run meanwhile: not watched)
            seen.append((self, list(inputs)))
        return original(self, inputs)

    with _LOCK:
        original = CompiledFxGraph.__call__
        CompiledFxGraph.__call__ = watched
        try:
            expected = compiled(*example_inputs)
        finally:
            CompiledFxGraph.__call__ = original
    if len(seen) != 1 or getattr(seen[0][0], "current_callable", None) is None:
        return _wrapped(compiled)
    inner, given = seen[0][0].current_callable, seen[0][1]
    # the graph's constants (lifted by AOTAutograd) come first, then the inputs as they were given
    lifted = given[: len(given) - len(example_inputs)]
    if len(given) < len(example_inputs) or any(
        not isinstance(a, Tensor) or a.data_ptr() != b.data_ptr() or a.shape != b.shape
        for a, b in zip(given[len(lifted) :], example_inputs)
    ):
        return _wrapped(compiled)
    try:
        found = inner([*lifted, *example_inputs])
    except Exception:  # noqa: BLE001 - a calling convention we do not know: keep the wrapped call
        return _wrapped(compiled)
    if not _same_outputs(tuple(found), tuple(expected)):
        return _wrapped(compiled)

    def call(*inputs: Tensor) -> tuple[Tensor, ...]:
        return inner([*lifted, *inputs])

    call.wrapped, call.inner, call.lifted = compiled, inner, lifted  # type: ignore[attr-defined]
    return call


def _wrapped(compiled: Callable) -> Callable:
    """``compiled`` as a plain function (which can carry attributes), called through AOTAutograd's wrappers."""

    def call(*inputs: Tensor) -> tuple[Tensor, ...]:
        return compiled(*inputs)

    return call


def untraced() -> contextlib.AbstractContextManager:
    """A context in which tensor operations are not recorded while a graph is traced (``make_fx``): what is
    computed there, once, becomes a constant of the graph (a no-op where the tracer's switch is unavailable)."""
    try:
        from torch.fx.experimental.proxy_tensor import disable_proxy_modes_tracing
    except ImportError:  # pragma: no cover
        return contextlib.nullcontext()
    return disable_proxy_modes_tracing()
