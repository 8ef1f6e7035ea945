"""The command of a :class:`~torch_mppi.controllers.SamplingController`, eager or compiled by TorchInductor.

A command runs the controller's three stages, ``sample`` -> ``advance`` -> ``finish``. Compiled, each stage is
traced to a graph of ATen operations (``make_fx``) and compiled by TorchInductor (``torch._inductor.compile``,
the compiler behind ``torch.compile``) into fused C++ kernels (Triton on a GPU, not tried yet):

- the rollout is compiled in *chunks* of a few model steps, one graph reused along the horizon (so the
  compile time does not grow with the horizon, and there is no graph per step);
- the state is held as components whose inner (contiguous) dimension is the sample, so the kernels
  vectorise over samples, and the noise is computed inside the compiled code from the key drawn eagerly
  (the counter-based generator of :mod:`torch_mppi.noise`): the compiled command gives the eager command's
  numbers, up to floating-point rounding;
- calling the compiled graphs skips TorchDynamo (no guards: 10-20 us a call instead of 30-50 us for a
  ``torch.compile``'d function on this CPU), so the graphs are specialised to the controller's settings and
  shapes: they are rebuilt when :meth:`~torch_mppi.controllers.SamplingController.compile_key` or the shapes
  change. Scalar parameters and cost constants are literals of the generated code. AOTAutograd's runtime
  wrappers are skipped too where that is safe (:func:`direct_call`): a call then costs about 6 us;
- the kernels are built with ``-ffp-contract=fast`` (products and sums as fused multiply-adds) and without
  TorchInductor's vectorised tail kernels (the scalar kernel takes the last ``K % 16`` samples of a row): a
  faster rollout and a shorter cold compile.

Compiled graphs are kept in TorchInductor's on-disk caches (FX graph and AOTAutograd caches, on by default,
under ``TORCHINDUCTOR_CACHE_DIR``), so a second process compiles much faster. If compiling fails (no C++
compiler, an unsupported operation), a warning is given once and the command runs eagerly.
``TORCH_MPPI_COMPILE=0`` in the environment turns compiling off everywhere.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor

from torch_mppi.fastmath import register_lowering
from torch_mppi.integrators import EVALUATIONS
from torch_mppi.rollout import stack_states
from torch_mppi.systems.base import Components, as_numbers

CHUNK_EVALUATIONS = 10  # dynamics evaluations per compiled chunk of the rollout (compile time ~ chunk size)
_warned = False


@dataclass
class CommandRun:
    """What one command computed: see :meth:`~torch_mppi.controllers.SamplingController.finish`."""

    cost: Tensor
    plan: Tensor
    u: Tensor
    info: dict[str, Tensor]
    knots: Tensor
    clamped: Tensor
    states: Tensor | None


INDUCTOR_OPTIONS = {
    "compile_threads": int(os.environ.get("TORCH_MPPI_COMPILE_THREADS", "1")),  # no worker pool to start
    "cpp.vec_isa_ok": True,  # trust the CPU's flags: no probe builds and probe processes on every start
    "max_fusion_size": 4096,  # fuse a whole chunk of steps into one loop (intermediates stay in registers)
    "cpp.enable_loop_tail_vec": False,  # the last K % 16 samples by the scalar kernel: one code generation less
    "cpp.enable_floating_point_contract_flag": "fast",  # a * b + c as one FMA: a rollout chunk 0.9x as long
}


@contextlib.contextmanager
def _plain_vec_isa():
    """While compiling on an x86 CPU: take the plain AVX-512 / AVX2 code generation from the CPU's flags.

    TorchInductor otherwise builds and loads probe programs for AVX-512 VNNI and AMX (used by int8 and bf16
    matrix templates only) in every new process: about 4 s cold and 1 s warm on a 2-core machine. This swaps
    its list of usable instruction sets for the duration of our compiles (the compiled kernels' cache keys
    depend on it, so it must be the same in every process); any failure leaves it untouched.
    """
    try:
        from torch._inductor import cpu_vec_isa as isa
    except ImportError:  # pragma: no cover
        yield
        return
    original = getattr(isa, "valid_vec_isa_list", None)
    plain = (getattr(isa, "VecAVX512", None), getattr(isa, "VecAVX2", None))
    if original is None or None in plain or not hasattr(isa, "x86_isa_checker"):
        yield
        return

    @functools.cache
    def valid_vec_isa_list():
        import platform

        if platform.machine() not in ("x86_64", "AMD64"):
            return original()
        flags = isa.x86_isa_checker()
        usable = (v for v in isa.supported_vec_isa_list if type(v) in plain and all(f in flags for f in str(v).split()))
        return [v for v in usable if v]  # (bool(v) settles AVX-512's bf16 flag the same way in every process)

    isa.valid_vec_isa_list = valid_vec_isa_list
    try:
        yield
    finally:
        isa.valid_vec_isa_list = original


@contextlib.contextmanager
def _dtype_rules_once():
    """While compiling: set TorchInductor's table of dtype rules up once, not before every generated operation.

    ``DtypePropagationOpsHandler`` is a singleton whose ``__init__`` rebuilds the table of rules (a few hundred
    attributes and a check of them) each time the code generator asks for it, which is once per operation of
    every loop body: a fifth of the compile time of a rollout chunk. The table does not change, so after the
    first build ``__init__`` is skipped; any failure leaves the class untouched.
    """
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


def compile_graph(fn: Callable[..., tuple[Tensor, ...]], example_inputs: list[Tensor], numbers: bool = True
                  ) -> Callable:
    """``fn`` (tensors in, a tuple of tensors out) traced at ``example_inputs`` and compiled by TorchInductor.

    ``numbers``: trace under :func:`~torch_mppi.systems.base.as_numbers` (scalar coefficients become literals).
    The example inputs are handed to the compiler as fake tensors with a shape environment, which lets
    TorchInductor's on-disk caches (FX graph, AOTAutograd) serve a later process.
    """
    import torch._inductor
    import torch._inductor.config
    from torch._subclasses.fake_tensor import FakeTensorMode
    from torch.fx.experimental.proxy_tensor import make_fx
    from torch.fx.experimental.symbolic_shapes import ShapeEnv

    register_lowering()  # torch_mppi::sin_cos_v1 and log_v1 as arithmetic fused into their consumers
    with as_numbers() if numbers else contextlib.nullcontext():  # scalars become literals of the generated code
        graph = make_fx(fn)(*example_inputs)
    mode = FakeTensorMode(shape_env=ShapeEnv())
    fake = [mode.from_tensor(t, static_shapes=True) for t in example_inputs]
    options = {k: v for k, v in INDUCTOR_OPTIONS.items() if k != "cpp.vec_isa_ok" or torch.device(
        example_inputs[0].device).type == "cpu"}
    with torch._inductor.config.patch(options), _plain_vec_isa(), _dtype_rules_once():
        compiled = torch._inductor.compile(graph, fake)
    return direct_call(compiled, example_inputs)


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
    graph whose outputs the wrappers rebuild), ``compiled`` itself is returned.
    """
    try:
        from torch._inductor.output_code import CompiledFxGraph
    except ImportError:  # pragma: no cover - another torch release
        return compiled
    seen: list[tuple[Any, list[Any]]] = []
    original = CompiledFxGraph.__call__

    def watched(self, inputs):
        seen.append((self, list(inputs)))
        return original(self, inputs)

    CompiledFxGraph.__call__ = watched
    try:
        expected = compiled(*example_inputs)
    finally:
        CompiledFxGraph.__call__ = original
    if len(seen) != 1 or getattr(seen[0][0], "current_callable", None) is None:
        return compiled
    inner, given = seen[0][0].current_callable, seen[0][1]
    # the graph's constants (lifted by AOTAutograd) come first, then the inputs as they were given
    lifted = given[: len(given) - len(example_inputs)]
    if len(given) < len(example_inputs) or any(
        not isinstance(a, Tensor) or a.data_ptr() != b.data_ptr() or a.shape != b.shape
        for a, b in zip(given[len(lifted) :], example_inputs)
    ):
        return compiled
    try:
        found = inner([*lifted, *example_inputs])
    except Exception:  # noqa: BLE001 - a calling convention we do not know: keep the wrapped call
        return compiled
    if not _same_outputs(tuple(found), tuple(expected)):
        return compiled

    def call(*inputs: Tensor) -> tuple[Tensor, ...]:
        return inner([*lifted, *inputs])

    call.wrapped = compiled  # type: ignore[attr-defined]
    return call


def warn_once(exc: Exception) -> None:
    """The one warning of a process about compiled code that failed (and runs eagerly instead)."""
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(
            f"torch_mppi: the compiled command failed ({type(exc).__name__}: {exc}); running it eagerly",
            RuntimeWarning,
            stacklevel=5,
        )


class CompiledFunction:
    """``fn(*tensors) -> tuple of tensors`` compiled at the first call with each input signature (shapes,
    dtypes), eager where compiling fails; ``numbers`` as in :func:`compile_graph`."""

    def __init__(self, fn: Callable[..., tuple[Tensor, ...]], numbers: bool = True) -> None:
        self.fn, self.numbers = fn, numbers
        self.graphs: dict[tuple, Callable] = {}
        self.compile_seconds = 0.0
        self.failed = False

    def __call__(self, *args: Tensor) -> tuple[Tensor, ...]:
        if not self.failed and os.environ.get("TORCH_MPPI_COMPILE", "1") != "0":
            args = tuple(t if t.is_contiguous() else t.contiguous() for t in args)
            key = tuple((t.shape, t.dtype, t.device) for t in args)
            try:
                graph = self.graphs.get(key)
                if graph is None:
                    start = time.perf_counter()
                    graph = self.graphs[key] = compile_graph(self.fn, list(args), self.numbers)
                    self.compile_seconds += time.perf_counter() - start
                return graph(*args)
            except Exception as exc:  # noqa: BLE001 - any failure to compile or run compiled code
                self.failed = True
                warn_once(exc)
        return self.fn(*args)


def chunk_lengths(steps: int, evaluations: int, chunk: int | None = None) -> list[int]:
    """Model steps of each compiled piece of a ``steps``-step rollout: equal pieces where possible.

    ``chunk`` (default ``CHUNK_EVALUATIONS // evaluations``) is the most steps a piece may have; the largest
    divisor of ``steps`` not above it is used when it is at least half of it (one graph), otherwise pieces of
    ``chunk`` steps and one shorter last piece (two graphs).
    """
    chunk = min(steps, chunk if chunk is not None else max(1, CHUNK_EVALUATIONS // evaluations))
    divisor = max(d for d in range(1, chunk + 1) if steps % d == 0)
    if 2 * divisor >= chunk:
        return [divisor] * (steps // divisor)
    full, rest = divmod(steps, chunk)
    return [chunk] * full + ([rest] if rest else [])


_PLAIN = (int, float, str, bool, type(None), torch.dtype, torch.device, torch.Size)


def _same(a: tuple, b: tuple) -> bool:
    """Equal keys: tensors, dicts and other objects by identity, plain values by value."""
    if len(a) != len(b):
        return False
    return all(x is y or (type(x) in _PLAIN and type(x) is type(y) and x == y) for x, y in zip(a, b))


def untraced() -> contextlib.AbstractContextManager:
    """A context in which tensor operations are not recorded while a graph is traced (``make_fx``): what is
    computed there, once, becomes a constant of the graph (a no-op where the tracer's switch is unavailable)."""
    try:
        from torch.fx.experimental.proxy_tensor import disable_proxy_modes_tracing
    except ImportError:  # pragma: no cover
        return contextlib.nullcontext()
    return disable_proxy_modes_tracing()


def k_inside(knots: Tensor) -> Tensor:
    """``(..., K, N, nu)`` -> ``(N, nu, ..., K)`` (a view)."""
    return knots.movedim((-2, -1), (0, 1))


def k_outside(knots_t: Tensor) -> Tensor:
    """``(N, nu, ..., K)`` -> ``(..., K, N, nu)`` (a view)."""
    return knots_t.movedim((0, 1), (-2, -1))


class CommandEngine:
    """Runs a controller's command, compiled when asked (and possible), else eagerly."""

    def __init__(self, controller: Any, compile: bool = False, chunk: int | None = None) -> None:
        self.controller = controller
        self.requested = compile and os.environ.get("TORCH_MPPI_COMPILE", "1") != "0"
        self.chunk = chunk
        self.compile_seconds = 0.0
        self.failed = False
        self._key: tuple | None = None
        self._graphs: dict[Any, Callable] = {}
        self._info_names: list[str] = []

    @property
    def active(self) -> bool:
        return self.requested and not self.failed

    def run(self, x: Tensor, plan: Tensor, drawn: Tensor) -> CommandRun:
        if self.active:
            try:
                return self._run_compiled(x, plan, drawn)
            except Exception as exc:  # noqa: BLE001 - any failure to compile or run compiled code
                self._fall_back(exc)
        return self._run_eager(x, plan, drawn)

    def _fall_back(self, exc: Exception) -> None:
        self.failed = True
        warn_once(exc)

    # -- eager ------------------------------------------------------------------------------------
    def _run_eager(self, x: Tensor, plan: Tensor, drawn: Tensor) -> CommandRun:
        c = self.controller
        knots_t, clamped, controls = c.sample(plan, drawn)
        knots = k_outside(knots_t)
        x0 = c.start(x)
        states = [x0] if c.keep_states else None
        end, total = c.advance(x0, x.new_zeros(x0[0].shape), controls, states)
        cost, next_plan, u, info = c.finish(end, total, plan, knots, clamped)
        kept = None if states is None else stack_states(states)
        return CommandRun(cost, next_plan, u, info, knots, clamped, kept)

    # -- compiled ---------------------------------------------------------------------------------
    def _call(self, name: Any, fn: Callable, inputs: list[Tensor]) -> tuple[Tensor, ...]:
        """Run the graph ``name`` (compiling ``fn`` first if needed) on ``inputs``, which must be contiguous (the
        graphs are specialised to contiguous inputs; the command's own tensors are, and ``x`` and ``plan`` are made
        so before the first stage)."""
        graph = self._graphs.get(name)
        if graph is None:
            start = time.perf_counter()
            graph = compile_graph(fn, inputs)
            self.compile_seconds += time.perf_counter() - start
            self._graphs[name] = graph
        return graph(*inputs)

    def _run_compiled(self, x: Tensor, plan: Tensor, drawn: Tensor) -> CommandRun:
        c = self.controller
        key = (x.shape, x.dtype, x.device, drawn.shape, drawn.dtype, *c.compile_key())
        if self._key is None or not _same(key, self._key):
            self._key, self._graphs = key, {}
        nx = c.model.nx
        same_layout = c.substeps == 1 and c.interpolation == "hold"  # the controls are the knots

        # (the traced functions carry no annotations: a string annotation in a graph defeats the caches)
        # The rollout's state travels between graphs as one tensor (nx + 1, ..., K): the components and the
        # running total (fewer inputs and outputs make a call cheaper).
        def sample(x, plan, drawn):
            knots_t, clamped, controls = c.sample(plan, drawn)
            x0 = c.start(x)
            state = torch.stack([*x0, x.new_zeros(x0[0].shape)])
            return (state, knots_t, clamped) + (() if same_layout else (controls,))

        def advance(state, controls):
            states: list[Components] | None = [] if c.keep_states else None
            end, total = c.advance(Components(state[:nx].unbind(0)), state[nx], controls, states)
            return (torch.stack([*end, total]),) + (() if states is None else (stack_states(states),))

        def finish(state, plan, knots_t, clamped):
            x = Components(state[:nx].unbind(0))
            cost, next_plan, u, info = c.finish(x, state[nx], plan, k_outside(knots_t), clamped)
            self._info_names = list(info)
            kept = [getattr(c, name) for name in c.kept_by_update]  # set by the update just traced
            return (cost, next_plan.contiguous(), u.contiguous(), *info.values(), *(t.contiguous() for t in kept))

        x, plan = x.contiguous(), plan.contiguous()
        state, knots_t, clamped, *extra = self._call("sample", sample, [x, plan, drawn])
        controls = knots_t if same_layout else extra[0]
        states = [stack_states([Components(state[:nx].unbind(0))])] if c.keep_states else None
        lengths = chunk_lengths(controls.shape[0], EVALUATIONS.get(c.integrator_name, 4), self.chunk)
        for length, piece in zip(lengths, controls.split(lengths)):  # pieces of a contiguous (T, ...): contiguous
            state, *kept = self._call(("advance", length), advance, [state, piece])
            if states is not None:
                states.append(kept[0])
        out = self._call("finish", finish, [state, plan, knots_t, clamped])
        n = 3 + len(self._info_names)
        info = dict(zip(self._info_names, out[3:n]))
        for name, value in zip(c.kept_by_update, out[n:]):
            setattr(c, name, value)  # what the traced update set holds the values of the trace, not of this command
        kept = None if states is None else torch.cat(states, dim=-2)
        return CommandRun(out[0], out[1], out[2], info, k_outside(knots_t), clamped, kept)
