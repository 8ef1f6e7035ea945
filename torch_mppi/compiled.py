"""The compiled command of a :class:`~torch_mppi.controllers.SamplingController` (``compile=True``).

A command runs the controller's stages, ``sample_stage`` -> ``rollout_stage`` -> ``finish_stage``, once per
iteration. :class:`CompiledEngine` wraps a controller from outside: each stage is traced to a graph of ATen
operations (``make_fx``) and compiled by TorchInductor (``torch._inductor.compile``, the compiler behind
``torch.compile``) into fused C++ kernels (Triton kernels on a CUDA GPU, where the whole command is then
captured as one CUDA graph: :mod:`torch_mppi.cuda_graph`). The controller's state (its plan and whatever the
variant adapts) goes in and comes out of the graphs as tensors, so nothing is frozen in them:

- the rollout is compiled in *chunks* of a few model steps, one graph reused along the horizon (so the
  compile time does not grow with the horizon, and there is no graph per step);
- the state is held as components whose inner (contiguous) dimension is the sample, so the kernels
  vectorise over samples, and the noise is computed inside the compiled code from the key drawn eagerly
  (the counter-based generator of :mod:`torch_mppi.noise`): the compiled command gives the eager command's
  numbers, up to floating-point rounding;
- calling the compiled graphs skips TorchDynamo (no guards: 10-20 us a call instead of 30-50 us for a
  ``torch.compile``'d function on this CPU), so the graphs are specialised to the controller's settings and
  shapes: they are rebuilt when :meth:`~torch_mppi.controllers.SamplingController.compile_key` or the shapes
  change. Every tensor of the controller, its model and its cost is found by a walk of them
  (:mod:`torch_mppi.capture`): small constants are literals of the generated code, watched for changes in place,
  every other tensor (a network's parameters) is an input of the graphs, and before each command the walk's
  paths are checked to reach the same tensors. AOTAutograd's runtime
  wrappers are skipped too where that is safe (:func:`torch_mppi.inductor.direct_call`): a call then costs about 6 us;
- the kernels are built with ``-ffp-contract=fast`` (products and sums as fused multiply-adds) and without
  TorchInductor's vectorised tail kernels (the scalar kernel takes the last ``K % 16`` samples of a row): a
  faster rollout and a shorter cold compile.

Compiled graphs are shared by objects built alike in one process and kept in the persistent compile cache
(:mod:`torch_mppi.compile_cache`, per user, keyed by the structure the walk found, shapes, dtypes and
versions): a later process with the same configuration loads the generated code and kernels without tracing
or compiling (tens of milliseconds instead
of seconds). Graphs the cache does not hold still find TorchInductor's own on-disk caches (FX graph and
AOTAutograd, under ``TORCHINDUCTOR_CACHE_DIR``). If compiling fails (no C++ compiler, an unsupported
operation), a warning is given once and the command runs eagerly.
``TORCH_MPPI_COMPILE=0`` in the environment turns compiling off everywhere.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor

from torch_mppi import cuda_graph
from torch_mppi.capture import Capture
from torch_mppi.controllers.base import state_tensors, use_compiled_engine
from torch_mppi.inductor import compile_graph
from torch_mppi.integrators import EVALUATIONS

#: controller attributes that tracing a stage sets (the names of the diagnostics among the outputs), restored
#: when a stage's graph is loaded from the persistent cache instead of traced
TRACED_ATTRIBUTES = ("_diag_names",)
CHUNK_EVALUATIONS = 10  # dynamics evaluations per compiled chunk of the rollout (compile time ~ chunk size)
_warned: set[str] = set()  # what has failed in this process and was warned about
_FAILURES = {"compile": ("the compiled command failed", "running it eagerly"),
             "capture": ("capturing the compiled command as a CUDA graph failed",
                         "running it compiled without the graph")}


def warn_once(exc: Exception, what: str = "compile") -> None:
    """The one warning of a process about compiled code that failed (``what="compile"``: it runs eagerly
    instead; ``"capture"``: a CUDA graph, the command runs compiled without it)."""
    if what not in _warned:
        _warned.add(what)
        failed, instead = _FAILURES[what]
        warnings.warn(f"torch_mppi: {failed} ({type(exc).__name__}: {exc}); {instead}", RuntimeWarning,
                      stacklevel=6 if what == "capture" else 5)


class CompiledFunction:
    """``fn(*tensors) -> tuple of tensors`` compiled at the first call with each input signature (shapes,
    dtypes), eager where compiling fails. The tensors of what ``fn`` closes over are inputs of the graph
    (:class:`~torch_mppi.capture.Capture` of ``fn``; with ``numbers``, the small constants are literals guarded
    by their version counters, else every tensor is an input), read again at every call: a second function of
    the same code and shapes shares the compiled graph and computes with its own tensors."""

    def __init__(self, fn: Callable[..., tuple[Tensor, ...]], numbers: bool = True) -> None:
        self.fn, self.numbers = fn, numbers
        self.graphs: dict[tuple, tuple[Callable, list[Tensor]]] = {}
        self.compile_seconds = 0.0
        self.failed = False
        self.capture: Capture | None = None
        self._mutable: frozenset[int] = frozenset()

    def __call__(self, *args: Tensor) -> tuple[Tensor, ...]:
        if not self.failed and os.environ.get("TORCH_MPPI_COMPILE", "1") != "0":
            args = tuple(t if t.is_contiguous() else t.contiguous() for t in args)
            key = tuple((t.shape, t.dtype, t.device) for t in args)
            try:
                if self.capture is None or not self.capture.current():
                    self._mutable, self.graphs = _mutable(self.capture, self._mutable), {}
                    self.capture = Capture(self.fn, constants=self.numbers, mutable=self._mutable)
                found = self.graphs.get(key)
                if found is None:
                    start = time.perf_counter()
                    from torch_mppi import compile_cache  # (not at import: python -m torch_mppi.compile_cache)

                    found = self.graphs[key] = compile_cache.lookup_or_compile(
                        self.capture, "function", list(args),
                        lambda captured: compile_graph(self.fn, list(args), self.numbers, captured), self.numbers)
                    graph, bound = found
                    out = graph(*bound, *args)  # (a graph's first call loads what it loads lazily: compiling's)
                    self.compile_seconds += time.perf_counter() - start
                    return out
                graph, bound = found
                return graph(*bound, *args)
            except Exception as exc:  # noqa: BLE001 - any failure to compile or run compiled code
                self.failed = True
                warn_once(exc)
        return self.fn(*args)


def _mutable(capture: Capture | None, before: frozenset[int]) -> frozenset[int]:
    """The constants seen changed in place so far (inputs of the graphs from now on)."""
    return before if capture is None else before | capture.changed()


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


class CompiledEngine:
    """Runs a controller's command compiled (and eagerly where compiling fails): the controller's own stages
    (:meth:`~torch_mppi.controllers.SamplingController.sample_stage`, ``rollout_stage`` in chunks of steps,
    ``finish_stage``) traced and compiled once per setting and shape. The state's tensors are inputs and
    outputs of the graphs: nothing the controller adapts is frozen into one."""

    def __init__(self, controller: Any, chunk: int | None = None) -> None:
        self.controller = controller
        self.requested = os.environ.get("TORCH_MPPI_COMPILE", "1") != "0"
        self.chunk = chunk
        self.compile_seconds = 0.0
        self.failed = False
        self._key: tuple | None = None
        self._graphs: dict[Any, tuple[Callable, list[Tensor]]] = {}  # name -> (graph, the captured tensors it reads)
        self.capture: Capture | None = None  # the controller's tensors, walked when the key is new
        self._mutable: frozenset[int] = frozenset()
        self.graphed: cuda_graph.GraphedCommand | None = None  # the command as a CUDA graph (made on a GPU only)

    def current(self) -> bool:
        """Whether the graphs built so far still read the controller's tensors (none rebound, no constant changed
        in place)."""
        return self.capture is not None and self.capture.current()

    def _traced(self) -> dict[str, Any]:
        """What tracing a stage sets on the controller besides the graph (kept with a cached graph)."""
        return {name: list(getattr(self.controller, name)) for name in TRACED_ATTRIBUTES
                if isinstance(getattr(self.controller, name, None), list)}

    def _restore(self, traced: Any) -> None:
        for name, value in (traced or {}).items():
            if name in TRACED_ATTRIBUTES and value:
                setattr(self.controller, name, list(value))

    @property
    def active(self) -> bool:
        return self.requested and not self.failed

    def run(self, x: Tensor, state: Any, draws: list[Tensor]) -> Any:
        c = self.controller
        if self.active:
            try:
                if cuda_graph.wanted(c, x):
                    if self.graphed is None:
                        self.graphed = cuda_graph.GraphedCommand(self)
                    run = self.graphed.run(x, state, draws)  # None: capturing failed (warned), no graph from now on
                    if run is not None:
                        return run
                return self._run_compiled(x, state, draws)
            except Exception as exc:  # noqa: BLE001 - any failure to compile or run compiled code
                self.failed = True
                warn_once(exc)
        return c.run_stages(x, state, draws, c.sample_stage, c.rollout_stage, c.finish_stage)

    def command_key(self, x: Tensor, state: Any, draws: list[Tensor]) -> tuple:
        """What the compiled graphs are specialised to: shapes, dtypes, device and the controller's
        :meth:`~torch_mppi.controllers.SamplingController.compile_key` (compared with :func:`_same`)."""
        c = self.controller
        return (x.shape, x.dtype, x.device, draws[0].shape, draws[0].dtype, c.State,
                *(t.shape for t in state_tensors(state)), *c.compile_key())

    def _call(self, name: Any, fn: Callable, inputs: list[Tensor], check: bool = True) -> tuple[Tensor, ...]:
        """Run the graph ``name`` (compiling ``fn`` first if needed) on ``inputs``, made contiguous unless
        ``check`` is false (the graphs are specialised to contiguous inputs; the rollout's pieces are contiguous
        outputs of other graphs already)."""
        if check:
            inputs = [t if t.is_contiguous() else t.contiguous() for t in inputs]
        found = self._graphs.get(name)
        if found is None:
            start = time.perf_counter()
            from torch_mppi import compile_cache

            found = self._graphs[name] = compile_cache.lookup_or_compile(
                self.capture, name, inputs, lambda captured: compile_graph(fn, inputs, captured=captured),
                traced=self._traced, restore=self._restore)
            graph, bound = found
            out = graph(*bound, *inputs)  # (a graph's first call loads what it loads lazily: counted as compiling)
            self.compile_seconds += time.perf_counter() - start
            return out
        graph, bound = found
        return graph(*bound, *inputs)

    def _run_compiled(self, x: Tensor, state: Any, draws: list[Tensor]) -> Any:
        c = self.controller
        key = self.command_key(x, state, draws)
        if self._key is None or not _same(key, self._key) or not self.capture.current():
            self._mutable = _mutable(self.capture, self._mutable)
            self._key, self._graphs = key, {}
            self.capture = Capture(c, mutable=self._mutable)

        # (the traced functions carry no annotations: a string annotation in a graph defeats the caches)
        def sample(*inputs):
            return self._call("sample", c.sample_stage, list(inputs))

        def rollout(rollout_state, controls):
            lengths = chunk_lengths(controls.shape[0], EVALUATIONS.get(c.integrator_name, 4), self.chunk)
            kept: list[Tensor] | None = [] if c.keep_states else None
            for length, piece in zip(lengths, controls.split(lengths)):  # pieces of a contiguous (T, ...)
                rollout_state, *states = self._call(("rollout", length), c.rollout_stage, [rollout_state, piece],
                                                    check=False)
                if kept is not None:
                    kept.append(states[0])
            return (rollout_state,) if kept is None else (rollout_state, *kept)  # joined once, with the start

        def finish(*inputs):
            return self._call("finish", c.finish_stage, list(inputs))

        return c.run_stages(x, state, draws, sample, rollout, finish)


use_compiled_engine(CompiledEngine)
