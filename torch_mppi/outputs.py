"""What a run leaves in its folder (``metrics.json``, ``episode.npz``, ``manifest.json``) and what it shows
while it runs (the progress bar) and at its end (the summary line).

Files are written whole or not at all (a temporary file renamed into place), so a run killed midway never
leaves a truncated ``metrics.json``. Non-finite floats are written as ``null`` (strict JSON).
"""

from __future__ import annotations

import json
import math
import os
import platform
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor
from tqdm import tqdm

import torch_mppi
from torch_mppi.sim import Episode, EpisodeStore

PACKAGES = (
    "torch", "numpy", "hydra-core", "omegaconf", "hydra-joblib-launcher", "hydra-submitit-launcher",
    "matplotlib", "tqdm", "rerun-sdk", "pytorch-kinematics",
)  # fmt: skip


def jsonable(value: Any) -> Any:
    """Tensors, arrays and numpy scalars as Python values; NaN and infinities as None."""
    if isinstance(value, Tensor):
        value = value.detach().cpu().tolist()
    elif isinstance(value, np.ndarray | np.generic):
        value = value.tolist()
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as strict JSON, atomically."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# -- manifest ---------------------------------------------------------------------------------------
#: the paths of a checkout that decide what a run computes
CODE = ("torch_mppi", "conf", "experiments", "pyproject.toml")


def git_commit(here: Path | None = None) -> dict[str, Any] | None:
    """The commit of the checkout the package runs from (None for an installed wheel or without git); dirty
    when a file of :data:`CODE` differs from it or is new. ``here``: the package's folder (this one)."""
    here = Path(here or Path(torch_mppi.__file__).parent).resolve()
    try:
        top = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "--show-toplevel"], capture_output=True, text=True, timeout=5
        )
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != here.parent:
            return None
        git = ["git", "-C", str(here.parent)]
        commit = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        # the code that runs: a run's own output folder, untracked in the checkout, does not make it dirty
        status = subprocess.run([*git, "status", "--porcelain", "--", *CODE], capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if commit.returncode != 0:
        return None
    return {"commit": commit.stdout.strip(), "dirty": bool(status.stdout.strip())}


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def versions() -> dict[str, str | None]:
    found: dict[str, str | None] = {"python": platform.python_version(), "torch_mppi": torch_mppi.__version__}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = None
    return found


def manifest(seed: int, device: str, dtype: str) -> dict[str, Any]:
    """Where and with what a run ran; ``end_time`` is filled in by :func:`finish`."""
    git = git_commit()
    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    return {
        "seed": seed,
        "git_commit": git["commit"] if git else None,
        "git_dirty": git["dirty"] if git else None,
        "packages": versions(),
        "torch_threads": torch.get_num_threads(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "gpu": gpu,
        "device": device,
        "dtype": dtype,
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "argv": sys.argv,
        "start_time": now(),
        "end_time": None,
        "status": "running",
    }


# -- episode arrays ---------------------------------------------------------------------------------
def episode_arrays(episode: Episode) -> dict[str, np.ndarray]:
    """The arrays of ``episode.npz``; diagnostics as ``diag_<name>``."""
    arrays = {
        "time": episode.time,
        "states": episode.states,
        "commands": episode.commands,
        "applied": episode.applied,
        "costs": episode.costs,
        "compute_time": episode.compute_time,
        "delay": episode.delay,
        "dt": torch.tensor(episode.dt),
    }
    arrays.update({f"diag_{name}": value for name, value in episode.diagnostics.items()})
    return {k: v.detach().cpu().numpy() for k, v in arrays.items()}


def save_npz(path: Path, arrays: dict[str, np.ndarray], compressed: bool = True) -> None:
    """Write ``arrays`` as an npz, atomically (``compressed=False``: faster, larger; for checkpoints)."""
    tmp = path.with_name(path.name + ".tmp.npz")
    (np.savez_compressed if compressed else np.savez)(tmp, **arrays)
    os.replace(tmp, path)


def episode_so_far(store: EpisodeStore, dt: float, x0: Tensor) -> dict[str, np.ndarray]:
    """The arrays of ``episode.npz`` for the steps in ``store`` (a checkpoint, or a run stopped midway), in the
    layout of :func:`episode_arrays`; only ``time``, ``states`` (``x0``) and ``dt`` before the first step."""
    if store.steps:
        return episode_arrays(store.episode(dt))
    arrays = {
        "time": torch.zeros(1, dtype=torch.float64),
        "states": x0.unsqueeze(-2),
        "compute_time": torch.zeros(0, dtype=torch.float64),
        "delay": torch.zeros(0, dtype=torch.float64),
        "dt": torch.tensor(dt),
    }
    return {k: v.detach().cpu().numpy() for k, v in arrays.items()}


# -- progress ---------------------------------------------------------------------------------------
COMPILING = "compiling (about 15-25 s the first time, cached afterwards)"


class Progress:
    """The progress bar of a run, as ``simulate``'s ``progress(step, total)`` callback.

    When the first command compiles (``compiles=True``), the bar first shows a compiling phase with its own
    timer (refreshed from a thread while the command compiles); once the first step is done the bar starts
    again, so that its rate and ETA are those of the compiled steps, and says how long compiling took, or
    that the command was loaded from the compile cache where ``from_cache()`` says so then. ``enabled=False``
    shows nothing.
    """

    def __init__(self, total: int, name: str, enabled: bool = True, compiles: bool = False, file=None,
                 from_cache: Callable[[], bool] | None = None) -> None:
        self.name, self.total, self.from_cache = name, total, from_cache
        self.compiling = compiles and enabled
        self.bar = tqdm(total=total, desc=f"{name}: {COMPILING}" if self.compiling else name, unit="step",
                        disable=not enabled, file=file or sys.stderr, mininterval=0.5, dynamic_ncols=True)  # fmt: skip
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None
        self._started = time.perf_counter()
        if self.compiling:
            self._ticker = threading.Thread(target=self._tick, name="progress-compiling", daemon=True)
            self._ticker.start()

    def _tick(self) -> None:
        while not self._stop.wait(0.5):
            self.bar.refresh()

    def _end_compiling(self) -> None:
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join()
        self.compiling = False

    def __call__(self, step: int, total: int) -> None:
        if self.compiling:  # the first step compiled: the bar restarts with its own timer and ETA
            self._end_compiling()
            seconds = time.perf_counter() - self._started
            cached = self.from_cache is not None and self.from_cache()
            how = "loaded from the compile cache" if cached else f"compiled in {seconds:.1f} s"
            self.bar.set_description(f"{self.name} ({how})", refresh=False)
            self.bar.reset(total=total)
        self.bar.update(step - self.bar.n)

    def close(self) -> None:
        self._end_compiling()
        self.bar.close()


# -- summary ----------------------------------------------------------------------------------------
def command_times(compute_time: Tensor) -> dict[str, float]:
    """The slow end of the commands' times (``compute_time`` in seconds, compiling excluded), in ms:
    ``compute_ms_p99`` (the 99th percentile) and ``compute_ms_max`` (the slowest); NaN without a command."""
    ct = compute_time.detach().reshape(-1).to(torch.float64)
    if not ct.numel():
        return {"compute_ms_p99": math.nan, "compute_ms_max": math.nan}
    return {"compute_ms_p99": float(ct.quantile(0.99) * 1e3), "compute_ms_max": float(ct.max() * 1e3)}


def delay_times(delay: Tensor) -> dict[str, float]:
    """The commands' delays (``delay`` in seconds, :mod:`torch_mppi.latency`) in ms: ``delay_ms_mean`` and
    ``delay_ms_max`` (0 without a latency; NaN without a command)."""
    d = delay.detach().reshape(-1).to(torch.float64)
    if not d.numel():
        return {"delay_ms_mean": math.nan, "delay_ms_max": math.nan}
    return {"delay_ms_mean": float(d.mean() * 1e3), "delay_ms_max": float(d.max() * 1e3)}


def cache_counts(before: dict[str, int], after: dict[str, int]) -> dict[str, int]:
    """What one run did with the persistent compile cache: ``after - before`` of
    :data:`torch_mppi.compile_cache.stats`, the process's counts (graphs loaded, not found, written, ...)."""
    return {k: int(after.get(k, 0)) - int(before.get(k, 0)) for k in after}


def loaded_from_cache(counts: dict[str, int] | None) -> bool:
    """Whether a compiled command came from the compile cache: graphs loaded from its files (``hits``) or shared
    from this process's earlier runs (``shared``), and none looked up in vain (``counts`` as in
    :func:`cache_counts`)."""
    counts = counts or {}
    return counts.get("hits", 0) + counts.get("shared", 0) > 0 and counts.get("misses", 0) == 0


def _times(x: float) -> str:
    return f"{x:.0f}" if x >= 10 else f"{x:.2g}"


def _ms(x: float) -> str:
    return f"{x:.0f}" if x >= 100 else f"{x:.1f}" if x >= 1 else f"{x:.2f}"


#: the vehicles' summaries: the time's key, what a successful batch episode did, the time's name, the count of
#: bad episodes and what they did, a single episode's success before its time, and why a single episode failed
_VEHICLE_OUTCOMES = (
    ("arrival_time", "reached the goal", "arrival", "collision_episodes", "with a collision", "at the goal from",
     lambda m: "a collision" if m.get("collided") else "not at the goal"),
    ("lap_time", "lapped within the track", "lap", "violation_episodes", "off the track", "a lap in",
     lambda m: "off the track" if m.get("violations") else "no lap"),
    ("finish_time", "through every gate", "finish", "frame_episodes", "touched a frame", "through every gate in",
     lambda m: "a frame touched" if m.get("frame_hits") else f"{int(m.get('gates_passed') or 0)} gates passed"),
)


def summary(name: str, metrics: dict[str, Any]) -> str:
    """One line: ``acrobot: success, swing-up 3.2 s, 0.7 ms/step median (p99 1.3 ms, worst 4.1 ms), 14x real
    time, compiled in 14.2 s`` (or ``loaded from the compile cache``)."""
    if metrics.get("status") not in (None, "ok"):
        return f"{name}: {metrics['status']}: {metrics.get('error')}"
    t_up = metrics.get("swingup_time")
    task = next((v for v in _VEHICLE_OUTCOMES if v[0] in metrics), None)
    if task is not None:  # a vehicle: to a goal among obstacles, round a track, through gates
        key, done, when, bad_key, bad, alone, failed = task
        t, n = metrics.get(key), metrics.get("episodes", 1)
        if n > 1:
            lo, hi = metrics["success_ci95"]
            outcome = f"{metrics['successes']}/{n} episodes {done} (95% CI {lo:.0%}-{hi:.0%})"
            if t is not None and math.isfinite(t):
                outcome += f", median {when} {t:.1f} s"
            outcome += f", {metrics[bad_key]}/{n} {bad}"
        elif metrics.get("success"):
            outcome = f"success, {alone} {t:.1f} s"
        else:
            outcome = "failure, " + failed(metrics)
    elif "reach_time" in metrics and metrics.get("episodes", 1) > 1:  # a batch of an arm's reaches
        n, t_in = metrics["episodes"], metrics.get("reach_time")
        lo, hi = metrics["success_ci95"]
        outcome = f"{metrics['successes']}/{n} episodes reached the target (95% CI {lo:.0%}-{hi:.0%})"
        if t_in is not None and math.isfinite(t_in):
            outcome += f", median reach {t_in:.1f} s"
        outcome += f", final distance {1e3 * metrics['final_distance']:.0f} mm mean"
        if "collision_episodes" in metrics:
            outcome += f", {metrics['collision_episodes']}/{n} with a collision"
    elif "reach_time" in metrics:  # a URDF arm reaching a target
        t_in, d = metrics.get("reach_time"), metrics.get("final_distance")
        outcome = f"success, reached at {t_in:.1f} s" if metrics.get("success") else (
            "failure, a collision" if metrics.get("collided") else "failure, not at the target")
        if d is not None:
            outcome += f", final distance {1e3 * d:.0f} mm"
    elif metrics.get("episodes", 1) > 1:  # a batch of episodes
        lo, hi = metrics["success_ci95"]
        outcome = f"{metrics['successes']}/{metrics['episodes']} episodes succeeded (95% CI {lo:.0%}-{hi:.0%})"
        if t_up is not None:
            outcome += f", median swing-up {t_up:.1f} s"
    elif metrics.get("success"):
        outcome = f"success, swing-up {t_up:.1f} s"
    elif t_up is not None and math.isfinite(t_up):
        outcome = f"failure, upright only from {t_up:.1f} s"
    else:
        outcome = "failure, not upright at the end"
    ms, rtf = metrics.get("compute_ms_p50"), metrics.get("realtime_factor")
    p99, worst = metrics.get("compute_ms_p99"), metrics.get("compute_ms_max")
    parts = [f"{name}: {outcome}"]
    if ms is not None:
        slow = [f"{label} {_ms(v)} ms" for label, v in (("p99", p99), ("worst", worst)) if v is not None]
        parts.append(f"{ms:.1f} ms/step median" + (f" ({', '.join(slow)})" if slow else ""))
    if rtf is not None:
        parts.append(f"{_times(rtf)}x real time")
    if metrics.get("delay_ms_max"):  # a latency (torch_mppi.latency)
        parts.append(f"delay {_ms(metrics['delay_ms_mean'])} ms mean (worst {_ms(metrics['delay_ms_max'])} ms)"
                     + (", compensated" if metrics.get("delay_compensation") else ""))
    if metrics.get("compiled"):
        if loaded_from_cache(metrics.get("compile_cache")):
            parts.append("loaded from the compile cache")
        else:
            parts.append(f"compiled in {metrics.get('compile_seconds') or 0.0:.1f} s")
    return ", ".join(parts)
