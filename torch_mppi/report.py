"""Collect a sweep: ``python -m torch_mppi.report MULTIRUN_DIR [--out DIR]``.

Reads every job folder of a Hydra multirun into one table (:func:`torch_mppi.sweeps.collect`), written as
``report.csv`` and ``report.md``, and plots the success rate and the cost against each swept parameter
(``report_<key>.png``); ``benchmark.md``, the controller x task table with its intervals, and its figures come from
:mod:`torch_mppi.benchmark`, and ``sweep.md`` says how the sweep ran. Failed, incomplete and interrupted jobs are
listed as such; the plots use the finished jobs and say how many did not finish at each value.
"""

from __future__ import annotations

import argparse
import collections
import csv
import datetime
import json
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from torch_mppi import benchmark
from torch_mppi.sweeps import METRICS, collect, sweep_grid

MAX_CATEGORIES = 8  # a numeric key with more distinct values than this is plotted in BINS bins of its values
BINS = 6


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_tables(rows: list[dict[str, Any]], keys: list[str], out: Path) -> tuple[Path, Path]:
    """``report.csv`` (full precision) and ``report.md``; returns their paths."""
    columns = ["job", "status", *keys, *METRICS, "error"]
    csv_path, md_path = out / "report.csv", out / "report.md"
    with csv_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = [_cell(row.get(c)).replace("|", "\\|").replace("\n", " ") for c in columns]
        lines.append("| " + " | ".join(cells) + " |")
    failed = [row for row in rows if row["status"] != "ok"]
    ok = len(rows) - len(failed)
    counts = "".join(f", {n} {status}" for status in ("incomplete", "interrupted", "running")
                     if (n := sum(row["status"] == status for row in rows)))  # fmt: skip
    lines += ["", f"{len(rows)} jobs: {ok} finished, {sum(row['status'] == 'failed' for row in rows)} failed{counts}; "
              + succeeded(rows) + "."]  # fmt: skip
    if failed:
        lines += ["", "Jobs that did not finish:"]
        for row in failed:
            status = "" if row["status"] == "failed" else f" ({row['status']})"
            lines.append(f"- {row['job']}{status}: {row['error']}")
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


def succeeded(rows: list[dict[str, Any]]) -> str:
    """``37/40 episodes of the finished jobs succeeded (tip-height rule: 39/40)``: episodes, not jobs, counted
    over the finished jobs (a job of E episodes counts E); the tip-height rule's count where the jobs have it."""
    done = [row for row in rows if row["status"] == "ok"]
    if not done:
        return "no episode finished"
    k, n = (sum(c) for c in zip(*(benchmark.episode_counts(row) for row in done)))
    text = f"{k}/{n} episodes of the finished jobs succeeded"
    if all(row.get("success_tip") is not None for row in done):
        k_tip = sum(benchmark.episode_counts(row, "_tip")[0] for row in done)
        text += f" (tip-height rule: {k_tip}/{n})"
    return text


def _sorted_values(values: list[str]) -> list[str]:
    try:
        return sorted(values, key=float)
    except ValueError:
        return sorted(values)


def _number(value: Any) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def short(value: str) -> str:
    """A value as an axis label: a number with more than 3 significant digits rounded to 3 (``0.6112011859217914``
    -> ``0.611``; ``1024`` stays), anything else as it is."""
    x = _number(value)
    if x is None or x == int(x) or len(f"{x:.3g}") >= len(str(value)):
        return str(value)
    return f"{x:.3g}"


def bins(values: list[str], count: int = BINS) -> dict[str, str] | None:
    """Each value's bin label (``0.512-0.611``) where ``values`` are more than :data:`MAX_CATEGORIES` distinct
    numbers: ``count`` bins of about as many distinct values each, in order; None otherwise (one category per
    value)."""
    numbers = sorted({x for v in values if (x := _number(v)) is not None})
    if len(numbers) <= MAX_CATEGORIES or any(_number(v) is None for v in values):
        return None
    edges = [numbers[round(i * len(numbers) / count)] for i in range(count)] + [math.inf]
    label = {}
    for v in values:
        i = max(j for j in range(count) if _number(v) >= edges[j])
        inside = [x for x in numbers if edges[i] <= x < edges[i + 1]]
        label[v] = f"{short(repr(inside[0]))}-{short(repr(inside[-1]))}"
    return label


def by_value(rows: list[dict[str, Any]], key: str) -> list[dict[str, Any]]:
    """Per value of ``key`` (sorted; per bin of values where :func:`bins` bins them): jobs, finished, failed, the
    episodes of the finished jobs and those that succeeded, the success rate over them and the mean cost over
    the finished jobs."""
    values = [str(row[key]) for row in rows]
    binned = bins(values)
    name = (lambda v: binned[v]) if binned else str  # noqa: E731
    groups = []
    for value in dict.fromkeys(name(v) for v in _sorted_values(list(set(values)))):
        group = [row for row in rows if name(str(row[key])) == value]
        done = [row for row in group if row["status"] == "ok"]
        costs = [row["cost"] for row in done if row["cost"] is not None]
        counts = [benchmark.episode_counts(row) for row in done]
        successes, episodes = sum(k for k, _ in counts), sum(n for _, n in counts)
        groups.append({
            "value": value,
            "jobs": len(group),
            "finished": len(done),
            "failed": len(group) - len(done),
            "episodes": episodes,
            "successes": successes,
            "success_rate": successes / episodes if episodes else math.nan,
            "mean_cost": sum(costs) / len(costs) if costs else math.nan,
            "costs": costs,
        })  # fmt: skip
    return groups


def success_bars(groups: list[dict[str, Any]]) -> list[tuple[float, str]]:
    """Height and label of each value's success bar: the rate over the episodes of the finished jobs, with the
    episodes counted (``60% (12/20)``; ``0%`` too, so that a value where nothing succeeded still shows its bar),
    and a 0 bar marked ``all failed`` where no job finished."""
    bars = []
    for g in groups:
        if g["finished"] == 0:
            bars.append((0.0, "0: all failed"))
        else:
            bars.append((g["success_rate"], f"{g['success_rate']:.0%} ({g['successes']}/{g['episodes']})"))
    return bars


def plot(rows: list[dict[str, Any]], key: str, out: Path) -> Path:
    """Success rate and cost against the values of ``key`` (each value a category on the x axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = by_value(rows, key)
    x = list(range(len(groups)))
    labels = [f"{short(g['value'])}\n({g['finished']} finished" + (f", {g['failed']} failed)" if g["failed"] else ")")
              for g in groups]  # fmt: skip
    bars = success_bars(groups)
    fig, (ax_rate, ax_cost) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    failed = [g["finished"] == 0 for g in groups]
    ax_rate.bar(x, [h for h, _ in bars], color="tab:green", edgecolor=["tab:red" if f else "tab:green" for f in failed],
                linewidth=2)  # fmt: skip
    ax_rate.axhline(0.0, color="black", linewidth=0.8)
    for i, ((height, label), f) in enumerate(zip(bars, failed)):
        ax_rate.text(i, height + 0.02, label, ha="center", va="bottom", color="tab:red" if f else "black",
                     fontsize=8 if len(x) > 4 else None)
    ax_rate.set(ylim=(0, 1.15), ylabel="success rate (episodes of the finished jobs)", title=f"success vs {key}")
    ax_cost.plot(x, [g["mean_cost"] for g in groups], "o-", color="tab:blue", label="mean")
    points = [(i, c) for i, g in enumerate(groups) for c in g["costs"]]
    if points:
        ax_cost.scatter(*zip(*points), s=12, color="tab:gray", alpha=0.7, label="runs")
    ax_cost.set(ylabel="episode cost", title=f"cost vs {key}")
    ax_cost.legend()
    for ax in (ax_rate, ax_cost):
        ax.set_xticks(x, labels, fontsize=8 if len(x) > 4 else None, rotation=30 if len(x) > 4 else 0,
                      ha="right" if len(x) > 4 else "center")
        ax.set_xlabel(key)
    path = out / f"report_{re.sub(r'[^A-Za-z0-9_.-]+', '_', key)}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _when(stamp: Any) -> datetime.datetime | None:
    try:
        return datetime.datetime.fromisoformat(str(stamp))
    except ValueError:
        return None


def write_summary(sweep_dir: Path, rows: list[dict[str, Any]], out: Path) -> Path:
    """``sweep.md``: how the sweep was run, from its ``multirun.yaml``, the jobs' rows (:func:`collect`) and their
    ``manifest.json``: the command
    (without ``hydra.sweep.dir``), the code versions and packages, the CPU and threads, the first start and last
    end, and the time spent compiling; no machine's paths."""
    hydra_node = OmegaConf.load(sweep_dir / "multirun.yaml").hydra if (sweep_dir / "multirun.yaml").is_file() else None
    given = OmegaConf.to_container(hydra_node.overrides.task, resolve=False) if hydra_node is not None else []
    compile_s = sum(float(row.get("compile_seconds") or 0.0) for row in rows)
    manifests = []
    for row in rows:
        try:
            manifests.append(json.loads((sweep_dir / row["job"] / "manifest.json").read_text()))
        except (OSError, json.JSONDecodeError):
            continue
    dirty = " with uncommitted changes"
    argv = next((m["argv"][1:] for m in manifests if isinstance(m.get("argv"), list) and m["argv"]), None)
    args = argv if argv is not None else ["-m", *given]  # the command as typed (a sweeper's jobs keep it in argv)
    command = " ".join(["python -m torch_mppi.run", *(a for a in args if not a.startswith("hydra.sweep.dir="))])
    commits = collections.Counter(str(m.get("git_commit", "?"))[:10] + (dirty if m.get("git_dirty") else "")
                                  for m in manifests)  # fmt: skip
    packages = manifests[0].get("packages", {}) if manifests else {}
    if isinstance(packages, str):
        packages = {}
    starts = [t for t in (_when(m.get("start_time")) for m in manifests) if t]
    ends = [t for t in (_when(m.get("end_time")) for m in manifests) if t]
    lines = ["# Sweep", "", "```bash", command, "```", "",
             f"- jobs: {len(rows)} ({len(manifests)} with a manifest)",
             "- code: " + ", ".join(f"{c} ({n} jobs)" for c, n in commits.most_common()),
             "- packages: " + ", ".join(f"{k} {v}" for k, v in packages.items() if k in
                                        ("python", "torch", "numpy", "hydra-core", "rerun-sdk")),  # fmt: skip
             "- machine: " + ", ".join(sorted({f"{m.get('cpu')}, {m.get('cpu_count')} CPUs, {m.get('torch_threads')} "
                                               f"torch threads, {m.get('device')}" for m in manifests})),  # fmt: skip
             ]  # fmt: skip
    if starts and ends:
        wall = (max(ends) - min(starts)).total_seconds()
        lines.append(f"- wall time: {wall / 60:.1f} min from the first job's start to the last job's end "
                     f"({min(starts):%Y-%m-%d %H:%M} to {max(ends):%H:%M} UTC), of which {compile_s / 60:.1f} min "
                     "compiling")
    path = out / "sweep.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def report(sweep_dir: str | Path, out: str | Path | None = None) -> dict[str, Any]:
    """Write the tables and plots of a sweep into ``out`` (default: the sweep folder); returns what was written."""
    sweep_dir = Path(sweep_dir)
    out = sweep_dir if out is None else Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, keys = collect(sweep_dir)
    csv_path, md_path = write_tables(rows, keys, out)
    plots = [plot(rows, key, out) for key in keys] if rows else []
    bench = benchmark.write(rows, keys, sweep_grid(sweep_dir), out)
    summary = write_summary(sweep_dir, rows, out) if rows else None
    return {"rows": rows, "swept": keys, "csv": csv_path, "markdown": md_path, "plots": plots, "benchmark": bench,
            "summary": summary}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m torch_mppi.report", description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path, help="a Hydra multirun folder (multirun/DATE/TIME)")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: the sweep folder)")
    args = parser.parse_args(argv)
    if not args.sweep_dir.is_dir():
        print(f"report: {args.sweep_dir} is not a folder", file=sys.stderr)
        return 2
    result = report(args.sweep_dir, args.out)
    if not result["rows"]:
        print(f"report: no job folders under {args.sweep_dir}", file=sys.stderr)
        return 1
    print(result["markdown"].read_text(), end="")
    written = [*result["plots"], *result["benchmark"], result["summary"]]
    print(f"wrote {result['csv']}, {result['markdown']}" + "".join(f", {p}" for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
