"""A sweep's jobs read back: each job folder of a Hydra multirun (``.hydra/overrides.yaml``, ``metrics.json``, and
for what an earlier version did not write, ``.hydra/config.yaml``) as one row, and the keys the sweep varied
(``multirun.yaml``'s grid and command line, and any override that differs between jobs). A job without
``metrics.json`` (it died) or with an error recorded in it is failed; one whose ``metrics.json`` still says
``running`` but whose process is gone (killed outright: its data is the last checkpoint's) incomplete, one stopped
by SIGINT or SIGTERM interrupted. A single run's folder is read as a sweep of one job. The report
(:mod:`torch_mppi.report`) and the benchmark layout (:mod:`torch_mppi.benchmark`) write from these rows.
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

METRICS = (
    "success", "swingup_time", "success_tip", "swingup_time_tip", "cost", "energy", "effort", "smoothness",
    "compute_ms_p50", "compute_ms_p95", "realtime_factor", "time_upright", "peak_u", "control_rate",
    "control_hf_share", "ess_share",
)  # fmt: skip
# read for benchmark.md and sweep.md, not tabled
DETAILS = ("episodes", "successes", "success_ci95", "swingup_time_ci95", "successes_tip", "success_tip_ci95",
           "swingup_time_tip_ci95", "angle_tol", "velocity_tol", "per_episode", "compile_seconds",
           "arrival_time", "arrival_time_ci95", "collision_episodes", "lap_time", "lap_time_ci95",
           "violation_episodes", "finish_time", "finish_time_ci95",
           "frame_episodes", "reach_time", "reach_time_ci95",  # (a vehicle's or an arm's: benchmark.VEHICLE_ENTRIES)
           "system")  # (the task of a sweep that sweeps none: benchmark.with_own_axes)


def parse_overrides(overrides: Sequence[str]) -> dict[str, str]:
    """``["a.b=1", "+c=x"]`` -> ``{"a.b": "1", "c": "x"}``."""
    parsed = {}
    for item in overrides:
        key, _, value = item.partition("=")
        parsed[key.lstrip("+~")] = value
    return parsed


def sweep_grid(sweep_dir: Path) -> dict[str, list[str]]:
    """Each swept key and its values in order, read from the sweep's ``multirun.yaml``: the sweeper's ``params``
    (a ``conf/benchmark/`` grid) and the command line's sweeps (``a=1,2``, ``a=range(3)``, ...); a key of the
    grid given one value on the command line keeps that value only."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    path = Path(sweep_dir) / "multirun.yaml"
    if not path.is_file():
        return {}
    hydra_node = OmegaConf.load(path).hydra
    params = OmegaConf.select(hydra_node, "sweeper.params", default=None)
    params = OmegaConf.to_container(params, resolve=False) if isinstance(params, DictConfig) else {}
    parser = OverridesParser.create()
    grid: dict[str, list[str]] = {}
    for o in parser.parse_overrides([f"{k}={v}" for k, v in params.items()]):  # the grid, one value or more
        key = o.get_key_element().lstrip("+~")
        grid[key] = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
    for o in parser.parse_overrides(OmegaConf.to_container(hydra_node.overrides.task, resolve=False)):
        key = o.get_key_element().lstrip("+~")  # the command line's come last and win
        if o.is_sweep_override():
            grid[key] = list(o.sweep_string_iterator())
        elif key in grid:  # a single value given on the command line replaces the grid's values
            grid[key] = [o.get_value_element_as_str()]
    return grid


def swept_keys(sweep_dir: Path) -> list[str]:
    """The keys a multirun sweeps over (:func:`sweep_grid`'s keys)."""
    return list(sweep_grid(sweep_dir))


def _job_order(path: Path) -> tuple:
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in path.parts)


def find_jobs(sweep_dir: Path) -> list[Path]:
    """Job folders under ``sweep_dir``: those holding ``.hydra/overrides.yaml`` or ``metrics.json``."""
    found = {p.parent.parent for p in sweep_dir.rglob(".hydra/overrides.yaml")}
    found |= {p.parent for p in sweep_dir.rglob("metrics.json")}
    found = {p for p in found if ".submitit" not in p.parts}
    if found != {sweep_dir}:  # a sweep's folder holds its jobs; a single run's folder is its own job
        found.discard(sweep_dir)
    return sorted(found, key=lambda p: _job_order(p.relative_to(sweep_dir)))


def _still_running(job: Path, metrics: dict[str, Any]) -> bool:
    """Whether the process of a run marked ``running`` is alive (same host, same pid)."""
    try:
        host = json.loads((job / "manifest.json").read_text()).get("host")
    except (OSError, json.JSONDecodeError):
        return False
    pid = metrics.get("pid")
    if host != socket.gethostname() or not isinstance(pid, int):
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def load_job(sweep_dir: Path, job: Path) -> dict[str, Any]:
    """One row: the job, its status (``ok`` or ``failed``), its overrides, its metrics and any error."""
    row: dict[str, Any] = {"job": str(job.relative_to(sweep_dir)), "status": "failed", "error": None}
    overrides_file = job / ".hydra" / "overrides.yaml"
    overrides = OmegaConf.to_container(OmegaConf.load(overrides_file)) if overrides_file.is_file() else []
    metrics_file = job / "metrics.json"
    metrics: dict[str, Any] = {}
    if metrics_file.is_file():
        try:
            metrics = json.loads(metrics_file.read_text())
        except json.JSONDecodeError as err:
            row["error"] = f"metrics.json unreadable: {err}"
    else:
        row["error"] = "no metrics.json (the job died before writing it)"
    row["overrides"] = parse_overrides(overrides) or metrics.get("overrides", {})
    if metrics:
        status = metrics.get("status")
        if status == "ok" and not metrics.get("error"):
            row["status"] = "ok"
        elif status == "running":
            alive = _still_running(job, metrics)
            row["status"] = "running" if alive else "incomplete"
            steps, total = metrics.get("steps", 0), metrics.get("steps_total")
            where = f"{steps} of {total} steps" if total else "no steps"
            row["error"] = (f"still running ({where} so far)" if alive else
                            f"did not finish (its process was killed); data up to the last checkpoint, {where}")
        else:
            row["status"] = "interrupted" if status == "interrupted" else "failed"
            row["error"] = metrics.get("error") or f"status {status!r}"
    row.update({name: metrics.get(name) for name in (*METRICS, *DETAILS)})
    row["controller_name"] = metrics.get("controller") or _composed(job, "controller.name")  # (its own name)
    row["system"] = row["system"] or _composed(job, "system.name")
    return row


def _composed(job: Path, key: str) -> Any:
    """``key`` of the job's composed config (``.hydra/config.yaml``), or None: what a job of an earlier version
    did not write into its ``metrics.json``."""
    path = job / ".hydra" / "config.yaml"
    try:
        return OmegaConf.select(OmegaConf.load(path), key, default=None) if path.is_file() else None
    except Exception:  # noqa: BLE001 - an unreadable config names nothing
        return None


def collect(sweep_dir: Path) -> tuple[list[dict[str, Any]], list[str]]:
    """Every job's row and the swept keys (from ``multirun.yaml``, plus any override that differs between jobs)."""
    rows = [load_job(sweep_dir, job) for job in find_jobs(sweep_dir)]
    keys = swept_keys(sweep_dir)
    for key in dict.fromkeys(k for row in rows for k in row["overrides"]):
        values = {row["overrides"].get(key) for row in rows}
        if len(values) > 1 and key not in keys:
            keys.append(key)
    for row in rows:
        row.update({key: row["overrides"].get(key) for key in keys})
    return rows, keys
