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
  wrappers are skipped too where that is safe (:func:`torch_mppi.inductor.direct_call`): a call then costs about 6 us;
- the kernels are built with ``-ffp-contract=fast`` (products and sums as fused multiply-adds) and without
  TorchInductor's vectorised tail kernels (the scalar kernel takes the last ``K % 16`` samples of a row): a
  faster rollout and a shorter cold compile.

Compiled graphs are kept in TorchInductor's on-disk caches (FX graph and AOTAutograd caches, on by default,
under ``TORCHINDUCTOR_CACHE_DIR``), so a second process compiles much faster. If compiling fails (no C++
compiler, an unsupported operation), a warning is given once and the command runs eagerly.
``TORCH_MPPI_COMPILE=0`` in the environment turns compiling off everywhere.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor

from torch_mppi.components import Components
from torch_mppi.inductor import compile_graph
from torch_mppi.integrators import EVALUATIONS
from torch_mppi.rollout import stack_states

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
    dtypes), eager where compiling fails; ``numbers`` as in :func:`~torch_mppi.inductor.compile_graph`."""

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
