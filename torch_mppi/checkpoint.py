"""What a run keeps when it is stopped: checkpoints of the episode so far, SIGINT and SIGTERM as a clean stop.

- :class:`Checkpoint` is an observer of the loop: every ``every`` control steps it flushes the recorders
  (``recording.rrd``) and then writes the episode so far (``episode.npz``) and ``metrics.json`` with
  ``status: running`` and the step reached. Every file is written to a temporary name in the run's folder and
  renamed into place (:func:`torch_mppi.outputs.write_json`, :func:`torch_mppi.outputs.save_npz`), so a
  process killed at any moment (``SIGKILL``, the kernel's OOM killer) leaves whole files: ``metrics.json`` and
  ``episode.npz`` of the last checkpoint, and a recording at least as long.
- :func:`stop_signals` (used by the app) turns SIGINT and SIGTERM into :class:`Interrupted`, an exception of
  the main thread, so that :func:`torch_mppi.run.run` finishes the files up to the last step and records
  ``status: interrupted``. Within the episode loop the signal waits for the end of the step
  (:func:`whole_steps`, :func:`at_step_end`), so that the data and the recording hold the same steps;
  :func:`deferred` keeps a signal from cutting a write short.
- :func:`faults` reads ``TORCH_MPPI_FAULT``, a testing aid that makes a run fail on purpose (see its docstring).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from torch import Tensor

from torch_mppi import outputs

FAULT_ENV = "TORCH_MPPI_FAULT"
FAULT_ACTIONS = ("raise", "kill", "term", "int")


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM received: the run stops after finishing its files (``status: interrupted``)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}")


# -- signals ----------------------------------------------------------------------------------------
class _State:
    """Where the run is, for the signal handler of :func:`stop_signals`."""

    def __init__(self) -> None:
        self.holds = 0  # > 0: a signal waits for release() (the final writes, one checkpoint)
        self.stepping = False  # in the episode loop: a signal waits for the end of the step
        self.pending: int | None = None  # a signal that waits
        self.stopping = False  # Interrupted was raised: later signals wait (the files are being finished)


_state = _State()


def _stop(signum: int) -> None:
    _state.stopping, _state.pending = True, None
    raise Interrupted(signum)


def _handler(signum: int, frame: Any) -> None:
    if _state.stopping or _state.holds:
        _state.pending = _state.pending or signum
    elif _state.stepping and _state.pending is None:
        _state.pending = signum  # at_step_end raises it once every observer has seen the step
    else:  # outside the loop, or a second signal within a step: now
        _stop(signum)


@contextmanager
def stop_signals() -> Iterator[None]:
    """Within: SIGINT and SIGTERM raise :class:`Interrupted` in the main thread: at once outside the episode
    loop, at the end of the step within it (:func:`whole_steps`; a second signal in the same step: at once),
    after :func:`release` while the files are written. Elsewhere than the main thread it does nothing."""
    global _state
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _state = _State()
    before = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, old in before.items():
            signal.signal(s, old)
        _state = _State()


def at_step_end(*_: Any) -> None:
    """An observer, the last of the loop: raises the signal that came during this step."""
    if _state.pending is not None and not _state.holds and not _state.stopping:
        _stop(_state.pending)


@contextmanager
def whole_steps() -> Iterator[None]:
    """Around the episode loop: a signal waits for the end of its step (with :func:`at_step_end` as the last
    observer), so that every observer has seen the same steps. After a normal end, a signal waits for
    :func:`release` (the run's final writes)."""
    _state.stepping = True
    try:
        yield
    except BaseException:
        _state.stepping = False
        raise
    _state.holds += 1
    _state.stepping = False


def hold() -> None:
    """From here on, a signal handled by :func:`stop_signals` waits for :func:`release`."""
    _state.holds += 1


def release() -> None:
    """End a :func:`hold`; a signal that waited is raised now (unless a stop is already on its way, an outer
    hold remains, or the loop raises it at the end of the step)."""
    _state.holds = max(0, _state.holds - 1)
    if _state.pending is not None and not (_state.holds or _state.stopping or _state.stepping):
        _stop(_state.pending)


@contextmanager
def deferred() -> Iterator[None]:
    """Within: a signal handled by :func:`stop_signals` waits until the block is done (:func:`hold`,
    :func:`release`)."""
    hold()
    try:
        yield
    except BaseException:  # already on its way out: a waiting signal adds nothing
        _state.holds = max(0, _state.holds - 1)
        raise
    release()


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all (a temporary name in the same folder, then renamed)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def stop_status(err: BaseException) -> str:
    """``interrupted`` for Ctrl-C or a handled SIGTERM, ``error`` for anything else."""
    return "interrupted" if isinstance(err, KeyboardInterrupt) else "error"


# -- checkpoints ------------------------------------------------------------------------------------
class Checkpoint:
    """An observer that writes the episode so far every ``every`` control steps.

    Args:
        folder: the run's folder.
        arrays: the arrays of ``episode.npz`` so far (:func:`torch_mppi.outputs.episode_so_far`).
        metrics: what ``metrics.json`` holds while the run goes (``status`` is ``running``); each checkpoint
            adds ``steps`` (reached), ``steps_total`` and ``checkpoint_time`` (simulated seconds).
        every: control steps between checkpoints.
        total: the episode's control steps.
        flush: observers to flush first (the recorders), so that the recording is never shorter than the data.
    """

    def __init__(
        self, folder: Path, arrays: Callable[[], dict[str, np.ndarray]], metrics: dict[str, Any], every: int,
        total: int, flush: Sequence[object] = (),
    ) -> None:  # fmt: skip
        if every < 1:
            raise ValueError(f"every={every} is not accepted: it must be an integer >= 1")
        self.folder, self.arrays, self.metrics, self.every, self.total = Path(folder), arrays, metrics, every, total
        self.flush = [f for f in flush if callable(getattr(f, "flush", None))]
        self.written = 0  # steps in the last checkpoint

    def __call__(self, step: int, x: Tensor, u: Tensor, info: Any, controller: Any) -> None:
        if (step + 1) % self.every == 0 and step + 1 < self.total:  # the last step is the run's own write
            self.write()

    def write(self) -> None:
        """Flush the recorders, then write ``episode.npz`` and ``metrics.json`` of the steps so far."""
        for observer in self.flush:
            observer.flush()
        arrays = self.arrays()
        steps = len(arrays["compute_time"])
        with deferred():  # the two files of one checkpoint agree
            # uncompressed: a long run's checkpoint takes milliseconds (compressing 100k steps takes 0.3 s)
            outputs.save_npz(self.folder / "episode.npz", arrays, compressed=False)
            self.metrics.update(steps=steps, steps_total=self.total, checkpoint_time=steps * float(arrays["dt"]))
            outputs.write_json(self.folder / "metrics.json", self.metrics)
        self.written = steps
        release_memory()


_trimmed = [0.0]


def release_memory(every_seconds: float = 2.0) -> bool:
    """Give the heap's free memory back to the system (glibc's ``malloc_trim``), at most every ``every_seconds``
    of wall time; returns whether it did. glibc otherwise keeps freed blocks resident for reuse: in a long
    recorded run, tens of MB of the recorder's and Rerun's temporaries and of the checkpoints' copies of the
    episode (see ``docs/reliability.md``)."""
    now = time.monotonic()
    if now - _trimmed[0] < every_seconds or not sys.platform.startswith("linux"):
        return False
    _trimmed[0] = now
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        return False
    return True


def checkpoint_steps(every_seconds: float | None, dt: float) -> int | None:
    """Control steps between checkpoints for ``sim.checkpoint_every`` seconds (None: no checkpoints)."""
    if every_seconds is None:
        return None
    return max(1, int(round(every_seconds / dt)))


# -- fault injection (a testing aid) ------------------------------------------------------------------
class Fault:
    """An observer that fails the run on purpose at control step ``step``: ``raise`` a RuntimeError, or send
    the process ``kill`` (SIGKILL), ``term`` (SIGTERM) or ``int`` (SIGINT)."""

    def __init__(self, action: str, step: int) -> None:
        self.action, self.step = action, step

    def __call__(self, step: int, *_: Any) -> None:
        if step != self.step:
            return
        if self.action == "raise":
            raise RuntimeError(f"fault injected by {FAULT_ENV}: raise at step {step}")
        sig = {"kill": signal.SIGKILL, "term": signal.SIGTERM, "int": signal.SIGINT}[self.action]
        os.kill(os.getpid(), sig)


def faults(overrides: Sequence[str], spec: str | None = None) -> list[Callable[..., None]]:
    """The faults ``TORCH_MPPI_FAULT`` asks of a run with these overrides (a testing aid; unset: none).

    The variable holds ``;``-separated entries ``ACTION[@STEP][:OVERRIDE]``: ``ACTION`` one of ``raise``,
    ``kill``, ``term``, ``int``; ``STEP`` the control step (default 0); ``OVERRIDE`` an override the run must
    have been given, as typed (``sim.seed=2``), so that one job of a sweep fails. Example:
    ``TORCH_MPPI_FAULT="raise@3:sim.seed=1;kill@3:sim.seed=2"``.
    """
    spec = os.environ.get(FAULT_ENV) if spec is None else spec
    if not spec:
        return []
    found = []
    for entry in filter(None, (e.strip() for e in spec.split(";"))):
        head, _, needs = entry.partition(":")
        action, _, step = head.partition("@")
        if action not in FAULT_ACTIONS or not (step or "0").isdigit():
            raise ValueError(
                f"{FAULT_ENV}={spec!r} is not accepted: entries ACTION[@STEP][:OVERRIDE] separated by ';', "
                f"ACTION one of {', '.join(FAULT_ACTIONS)}, are"
            )
        if not needs or needs in overrides:
            found.append(Fault(action, int(step or 0)))
    return found
