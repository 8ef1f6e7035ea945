"""The benchmark layout of a sweep (``conf/benchmark/``): ``benchmark.md`` and its figures.

Every sweep gets a controller x task table, its controllers and tasks the swept ones (``controller=``, ``+task=`` or
``system=``) or, where it sweeps one or neither, the jobs' own (:func:`with_own_axes`): each cell ``success k/n
[lo-hi] · swing-up median [lo-hi] s`` (Wilson 95% interval of the success rate, and the bootstrap 95% interval of
the median swing-up time over the successful episodes; a vehicle task's arrival or lap time instead, and its
episodes with a collision or off the track: :data:`VEHICLE_ENTRIES`), one row per controller and per value of any
other swept key; the header names the times its cells hold. Jobs that failed, and grid points without a job folder
(missing), are listed under the table. Where ``controller.num_samples`` is swept: "samples to solve" (the smallest K
whose success rate reaches 95%). Figures: ``benchmark_times.png`` (box plots of each task's times: swing-up, arrival
or lap) always; success against a swept K, mass mismatch, control noise or delay (``sim.latency``: a fixed delay, or
the mean of the delays a job measured) with the Wilson interval as a band (``benchmark_samples.png``,
``benchmark_mismatch.png``, ``benchmark_control_noise.png``, ``benchmark_latency.png``); a lambda x noise std
success heatmap (``benchmark_sensitivity.png``). Used by :func:`torch_mppi.report.report`; the rows are
:func:`torch_mppi.sweeps.collect`'s.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

CONTROLLER_KEY = "controller"
TASK_KEYS = ("task", "system")
SAMPLES_KEY = "controller.num_samples"
SOLVED = 0.95  # "samples to solve": the smallest K whose success rate reaches this


def task_key(keys: list[str]) -> str | None:
    """The key that names the task in a sweep that varies the controller and the task, else None."""
    if CONTROLLER_KEY not in keys:
        return None
    return next((k for k in TASK_KEYS if k in keys), None)


def _interval(lo: Any, hi: Any, digits: int) -> str:
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return ""
    return f" [{lo:.{digits}f}-{hi:.{digits}f}]"


def episode_counts(row: dict[str, Any], rule: str = "") -> tuple[int, int]:
    """``(successes, episodes)`` of a finished job by the rule of ``success<rule>`` (``""``: the strict rule,
    ``"_tip"``: the tip-height rule); a single-episode job counts 1 episode."""
    n, k = row.get("episodes"), row.get("successes" + rule)
    if n is None or k is None:  # a single-episode job
        return int(bool(row.get("success" + rule))), int(n or 1)
    return int(k), int(n)


#: a vehicle's or an arm's task's entries in a cell: its time (median over the successful episodes), and the
#: episodes with a collision (an arm's reach, navigation), off the track (race, costmap track) or that touched a
#: gate's frame (gates): (time, its word, the episodes' count, its words in the cell, what the count is); a job's
#: entry is the first whose count and time it has, else the first whose count it has (:func:`entry_of`)
VEHICLE_ENTRIES = (("reach_time", "reach", "collision_episodes", "collisions in", "the episodes with a collision"),
                   ("arrival_time", "arrival", "collision_episodes", "collisions in", "the episodes with a collision"),
                   ("lap_time", "lap", "violation_episodes", "off the track in", "the episodes that left the track"),
                   ("finish_time", "finish", "frame_episodes", "a frame touched in",
                    "the episodes that touched a gate's frame"))
SWINGUP = ("swingup_time", "swing-up")


def entry_of(row: dict[str, Any]) -> tuple[str, ...] | None:
    """The entry of :data:`VEHICLE_ENTRIES` a finished job's cell follows (None: a swing-up)."""
    counted = [e for e in VEHICLE_ENTRIES if row.get(e[2]) is not None]
    return next((e for e in counted if row.get(e[0]) is not None), counted[0] if counted else None)


def time_of(row: dict[str, Any]) -> tuple[str, str]:
    """The time a finished job's cell holds, ``(metric, word)``: a vehicle's or an arm's task's
    (:func:`entry_of`), else the swing-up time."""
    entry = entry_of(row)
    return SWINGUP if entry is None else (entry[0], entry[1])


def cell(row: dict[str, Any] | None, rule: str = "") -> str:
    """One job's table cell: ``success k/n [lo-hi] · swing-up t [lo-hi] s`` by the rule of ``success<rule>``
    (``""``: the strict rule, ``"_tip"``: the tip-height rule); ``missing``, or the status of a job that did not
    finish (``failed``, ``running``, ``incomplete``, ``interrupted``)."""
    if row is None:
        return "missing"
    if row["status"] != "ok":
        return str(row["status"])
    if rule and row.get("success" + rule) is None and row.get("successes" + rule) is None:
        return "-"  # (a task the rule is not for: an arm's reach has no tip-height rule)
    k, n = episode_counts(row, rule)
    text = f"success {k}/{n}" + _interval(*(row.get(f"success{rule}_ci95") or (None, None)), 2)
    entry = entry_of(row)
    if entry is not None:  # a vehicle's or an arm's task: its time and its collisions or exits
        key, label, hits, what, _ = entry
        t = row.get(key)
        if k and t is not None and math.isfinite(t):
            text += f" · {label} {t:.2f}" + _interval(*(row.get(f"{key}_ci95") or (None, None)), 2) + " s"
        return text + f" · {what} {row[hits]}/{n}"
    t = row.get("swingup_time" + rule)
    if k and t is not None:
        ci = row.get(f"swingup_time{rule}_ci95") or (None, None)
        return text + f" · swing-up {t:.2f}" + _interval(*ci, 2) + " s"
    return text + " · no swing-up"


def _order(values: list[str], preferred: list[str]) -> list[str]:
    """``values`` in the sweep's order, then any others in the order met."""
    return [v for v in preferred if v in values] + [v for v in dict.fromkeys(values) if v not in preferred]


def _label(key: str, value: Any) -> str:
    return f"{key}={value}"


def layout(rows: list[dict[str, Any]], keys: list[str], grid: dict[str, list[str]]) -> dict[str, Any]:
    """The table: ``task`` (the key), ``tasks`` (columns), ``others`` (swept keys besides controller and task),
    ``lines`` (each ``(controller, *others)``), ``cells`` ``{(line, task): row or None}``, ``failed`` and
    ``missing`` (descriptions of the jobs that failed and of the grid points no job folder holds)."""
    tkey = task_key(keys)
    assert tkey is not None
    others = [k for k in keys if k not in (CONTROLLER_KEY, tkey)]
    value = {id(row): tuple(str(row.get(k)) for k in keys) for row in rows}
    tasks = _order([str(r.get(tkey)) for r in rows] + grid.get(tkey, []), grid.get(tkey, []))
    lines_seen = [(str(r.get(CONTROLLER_KEY)), *(str(r.get(k)) for k in others)) for r in rows]
    if all(k in grid for k in keys):
        expected = list(itertools.product(*(grid[k] for k in keys)))
        lines_seen += [
            (p[keys.index(CONTROLLER_KEY)], *(p[keys.index(k)] for k in others)) for p in expected
        ]
    else:
        expected = []
    line_axes = [grid.get(CONTROLLER_KEY, []), *(grid.get(k, []) for k in others)]
    lines = sorted(dict.fromkeys(lines_seen), key=lambda line: tuple(
        (axis.index(v) if v in axis else len(axis), _num(v)) for v, axis in zip(line, line_axes)))
    cells: dict[tuple, dict[str, Any] | None] = {}
    for row in rows:
        line = (str(row.get(CONTROLLER_KEY)), *(str(row.get(k)) for k in others))
        cells.setdefault((line, str(row.get(tkey))), row)  # the first job of a grid point
    present = set(value.values())
    missing = [", ".join(_label(k, v) for k, v in zip(keys, p)) for p in expected if p not in present]
    failed = [f"{row['job']} ({', '.join(_label(k, row.get(k)) for k in keys)})"
              + ("" if row["status"] == "failed" else f" [{row['status']}]") + f": {row['error']}"
              for row in rows if row["status"] != "ok"]  # fmt: skip
    return {"task": tkey, "tasks": tasks, "others": others, "lines": lines, "cells": cells, "failed": failed,
            "missing": missing}  # fmt: skip


def _num(value: str) -> tuple:
    try:
        return (0, float(value), "")
    except ValueError:
        return (1, 0.0, value)


def samples_to_solve(rows: list[dict[str, Any]], keys: list[str]) -> dict[tuple, float | None]:
    """Per (controller, task, other swept keys but K): the smallest K whose finished job reached 95% success;
    None where none did."""
    group_keys = [k for k in keys if k != SAMPLES_KEY]
    found: dict[tuple, float | None] = {}
    for row in rows:
        group = tuple(str(row.get(k)) for k in group_keys)
        found.setdefault(group, None)
        if row["status"] == "ok" and row.get("success") is not None and float(row["success"]) >= SOLVED - 1e-12:
            k = float(row[SAMPLES_KEY])
            found[group] = k if found[group] is None else min(found[group], k)
    return found


def rule(rows: list[dict[str, Any]]) -> str:
    """The strict success rule in words, with its tolerances where every finished job has the same ones; empty
    where no finished job has them (a sweep of an earlier version)."""
    done = [row for row in rows if row["status"] == "ok" and row.get("angle_tol") is not None]
    if not done:
        return ""
    tols = {(row["angle_tol"], row.get("velocity_tol")) for row in done}
    a, v = next(iter(tols)) if len(tols) == 1 else ("the job's `sim.success.angle_tol`",
                                                    "its `sim.success.velocity_tol`")  # fmt: skip
    if len(tols) == 1:
        a, v = f"{a:g} rad", f"{v:g} rad/s"
    return (f" Success: balanced over the whole last second, every joint angle within {a} of the upright and "
            f"every joint's rate within {v}.")


def legend(rows: list[dict[str, Any]]) -> str:
    """What each cell holds, naming the times of the sweep's tasks (:func:`time_of`: swing-up, arrival, lap) and
    the vehicle tasks' counts of episodes; the strict success rule where the swing-ups have one (:func:`rule`)."""
    done = [row for row in rows if row["status"] == "ok"]
    words = list(dict.fromkeys(time_of(row)[1] for row in done)) or [SWINGUP[1]]
    times = words[0] if len(words) == 1 else ", ".join(words[:-1]) + f" or {words[-1]}"
    whose = " (the task's)" if len(words) > 1 else ""
    text = (f"Each cell: success k/n [Wilson 95% interval] · median {times} time{whose} [bootstrap 95% interval over "
            "the successful episodes] s")
    counts = list(dict.fromkeys(f"{what} k/n: {meaning}" for _, _, hits, what, meaning in VEHICLE_ENTRIES
                                if any(row.get(hits) is not None for row in done)))  # fmt: skip
    reach = (" An arm's reach succeeds within its cost's tolerance of the target over the whole last second, "
             "without a contact." if any(row.get("reach_time") is not None for row in done) else "")
    return text + "".join(f" · {c}" for c in counts) + "." + rule(rows) + reach


def write_markdown(rows: list[dict[str, Any]], keys: list[str], grid: dict[str, list[str]], out: Path) -> Path:
    """``benchmark.md``: the controller x task table, samples to solve (if K is swept), failed and missing jobs."""
    t = layout(rows, keys, grid)
    head = [CONTROLLER_KEY, *t["others"], *t["tasks"]]
    lines = ["# Benchmark", "", legend(rows), ""]

    def table(rule: str) -> list[str]:
        out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for line in t["lines"]:
            out.append("| " + " | ".join([*line, *(cell(t["cells"].get((line, task)), rule) for task in t["tasks"])])
                       + " |")  # fmt: skip
        return out

    lines += table("")
    if any(row.get("success_tip") is not None for row in rows if row["status"] == "ok"):
        lines += ["", "## By the tip height", "", "The same jobs by the tip-height rule: the tip at >= 95% of its "
                  "largest height over the whole last second, whatever the joints' angles and rates.", "",
                  *table("_tip")]  # fmt: skip
    ok = sum(row["status"] == "ok" for row in rows)
    lines += ["", f"{len(rows)} jobs: {ok} finished, {len(t['failed'])} not finished, {len(t['missing'])} missing."]
    if SAMPLES_KEY in keys:
        group_keys = [k for k in keys if k != SAMPLES_KEY]
        lines += ["", f"## Samples to solve (smallest K with success >= {SOLVED:.0%})", "",
                  "| " + " | ".join(group_keys) + " | K |", "|" + "---|" * (len(group_keys) + 1)]  # fmt: skip
        for group, k in sorted(samples_to_solve(rows, keys).items()):
            lines.append("| " + " | ".join(group) + f" | {'none' if k is None else f'{k:g}'} |")
    if t["failed"]:
        lines += ["", "Jobs that did not finish:", *[f"- {item}" for item in t["failed"]]]
    if t["missing"]:
        lines += ["", "Missing jobs (no job folder):", *[f"- {item}" for item in t["missing"]]]
    path = out / "benchmark.md"
    path.write_text("\n".join(lines) + "\n")
    return path


CURVE_KEYS = {  # a swept numeric key drawn as success against it: (figure name, axis label, log axis)
    SAMPLES_KEY: ("samples", "samples K", True),
    "sim.mismatch.relative": ("mismatch", "mass mismatch r (masses x (1 + r))", False),
    "sim.control_noise_std": ("control_noise", "control noise std", False),
    "sim.latency": ("latency", "delay (s)", False),
}
LATENCY_KEY = "sim.latency"


def curve_x(row: dict[str, Any], xkey: str) -> float:
    """A job's place on the axis of ``xkey``: its value; for ``sim.latency`` the delay in seconds (a fixed one's
    value, the mean of the delays a job measured or replayed: its ``delay_ms_mean``)."""
    if xkey == LATENCY_KEY:
        try:
            return float(row[xkey])
        except (TypeError, ValueError):
            return float(row.get("delay_ms_mean") or math.nan) / 1e3
    return float(row[xkey])
HEATMAP_KEYS = ("controller.lambda_", "noise.std")  # drawn as a success heatmap where both are swept


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finished(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r["status"] == "ok" and r.get("success") is not None]


def _panels(count: int, width: float, height: float) -> tuple[Any, list[Any]]:
    """A figure of ``count`` panels, at most three a row; the panels in order (unused ones hidden)."""
    cols = min(3, max(count, 1))
    rows = -(-max(count, 1) // cols)
    fig, axes = _pyplot().subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False,
                                   constrained_layout=True)  # fmt: skip
    flat = [ax for row in axes for ax in row]
    for ax in flat[count:]:
        ax.set_visible(False)
    return fig, flat[: max(count, 1)]


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=100)
    _pyplot().close(fig)
    return path


def plot_curve(rows: list[dict[str, Any]], keys: list[str], xkey: str, out: Path) -> Path:
    """``benchmark_<name>.png``: success rate against the swept ``xkey`` (:data:`CURVE_KEYS`), one panel per task,
    one line per controller (and other swept setting), the Wilson 95% interval as a band; finished jobs only."""
    name, label, log = CURVE_KEYS[xkey]
    tkey = task_key(keys)
    series_keys = [k for k in keys if k not in (tkey, xkey)]
    done = _finished(rows)
    tasks = list(dict.fromkeys(str(r.get(tkey)) for r in done)) or ["-"]
    fig, axes = _panels(len(tasks), 4.5, 3.6)
    for ax, task in zip(axes, tasks):
        here = [r for r in done if str(r.get(tkey)) == task]
        for series in dict.fromkeys(tuple(str(r.get(k)) for k in series_keys) for r in here):
            pts = sorted((curve_x(r, xkey), float(r["success"]), *(r.get("success_ci95") or (math.nan,) * 2))
                         for r in here if tuple(str(r.get(k)) for k in series_keys) == series)  # fmt: skip
            x, rate, lo, hi = zip(*pts)
            (line,) = ax.plot(x, rate, "o-", label=" ".join(series))
            ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2)
        if xkey == SAMPLES_KEY:
            ax.axhline(SOLVED, color="gray", linestyle=":", linewidth=1)
        xs = sorted({x for x in (curve_x(r, xkey) for r in here) if math.isfinite(x)})
        if log:
            ax.set_xscale("log", base=2)
            ax.minorticks_off()
        if xs and len(xs) <= 8:  # (measured delays: as many values as jobs, the axis's own ticks)
            ax.set_xticks(xs, [f"{x:g}" for x in xs])
        ax.set(title=task, xlabel=label, ylabel="success rate", ylim=(-0.02, 1.02))
        ax.legend(fontsize=8)
    return _save(fig, out / f"benchmark_{name}.png")


def plot_heatmap(rows: list[dict[str, Any]], keys: list[str], out: Path) -> Path:
    """``benchmark_sensitivity.png``: success rate over the two :data:`HEATMAP_KEYS` (lambda x noise std), a
    panel per controller and task (and other swept setting), each cell's k/n written in it; finished jobs only."""
    plt = _pyplot()
    ykey, xkey = HEATMAP_KEYS
    panel_keys = [k for k in keys if k not in HEATMAP_KEYS]
    done = _finished(rows)
    panels = list(dict.fromkeys(tuple(str(r.get(k)) for k in panel_keys) for r in done)) or [()]
    xs = sorted({float(r[xkey]) for r in done})
    ys = sorted({float(r[ykey]) for r in done})
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False, constrained_layout=True)
    image = None
    for ax, panel in zip(axes[0], panels):
        grid = [[math.nan] * len(xs) for _ in ys]
        for r in done:
            if tuple(str(r.get(k)) for k in panel_keys) == panel:
                i, j = ys.index(float(r[ykey])), xs.index(float(r[xkey]))
                grid[i][j] = float(r["success"])
                n, k = r.get("episodes") or 1, r.get("successes", round(float(r["success"])))
                ax.text(j, i, f"{k}/{n}", ha="center", va="center", fontsize=7)
        image = ax.imshow(grid, origin="lower", vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        ax.set(title=" ".join(panel), xlabel=xkey, ylabel=ykey)
    if image is not None:
        fig.colorbar(image, ax=list(axes[0]), label="success rate", shrink=0.9)
    return _save(fig, out / "benchmark_sensitivity.png")


def task_times(rows: list[dict[str, Any]], keys: list[str]) -> dict[str, tuple[str, list[tuple[str, list[float]]]]]:
    """The times :func:`plot_times` draws: per task, its time's word (:func:`time_of`) and per finished job a label
    (the controller and other swept values, its successes k/n) and the successful episodes' times (s)."""
    tkey = task_key(keys)
    line_keys = [k for k in keys if k != tkey]
    done = _finished(rows)
    found: dict[str, tuple[str, list[tuple[str, list[float]]]]] = {}
    for task in dict.fromkeys(str(r.get(tkey)) for r in done):
        here = [r for r in done if str(r.get(tkey)) == task]
        boxes = []
        for r in here:
            key = time_of(r)[0]
            per = r.get("per_episode") or {}
            flags = per.get("success") or [bool(r.get("success"))]
            times = per.get(key) or [r.get(key)]
            kept = [float(t) for t, ok in zip(times, flags) if ok and t is not None and math.isfinite(t)]
            boxes.append((" ".join(str(r.get(k)) for k in line_keys) + f"\n{len(kept)}/{len(flags)}", kept))
        found[task] = (time_of(here[0])[1], boxes)
    return found


def plot_times(rows: list[dict[str, Any]], keys: list[str], out: Path) -> Path:
    """``benchmark_times.png``: box plots of the times of the successful episodes, each task's own (:func:`time_of`:
    swing-up, arrival or lap time), one panel per task, one box per controller (and other swept setting), the
    success count under each box; finished jobs only (:func:`task_times`)."""
    found = task_times(rows, keys) or {"-": (SWINGUP[1], [])}
    fig, axes = _panels(len(found), 4.2, 3.4)
    for ax, (task, (word, boxes)) in zip(axes, found.items()):
        if boxes:
            labels, data = zip(*boxes)
            try:
                ax.boxplot(data, orientation="horizontal", widths=0.6)
            except TypeError:  # matplotlib before 3.10
                ax.boxplot(data, vert=False, widths=0.6)
            ax.set_yticks(range(1, len(labels) + 1), labels, fontsize=7)
        ax.set(title=task, xlabel=f"{word} time of the successful episodes (s)")
    return _save(fig, out / "benchmark_times.png")


def with_own_axes(rows: list[dict[str, Any]], keys: list[str], grid: dict[str, list[str]]
                  ) -> tuple[list[dict[str, Any]], list[str], dict[str, list[str]]]:
    """A sweep's rows, keys and grid with the controller key and a task key added where it does not sweep them: each
    job's own (:data:`CONTROLLER_KEY` from its overrides, else its ``metrics.json``'s or composed config's name;
    ``task`` from its ``+task=`` override, else its system's name), so that every sweep gets the controller x task
    table. Copies; the rows of a sweep that varies both are returned as they are."""
    add = ([] if CONTROLLER_KEY in keys else [CONTROLLER_KEY]) + ([] if task_key([CONTROLLER_KEY, *keys]) else ["task"])
    if not add:
        return rows, keys, grid

    def own(row: dict[str, Any], key: str) -> str:
        given = row["overrides"]
        if key == CONTROLLER_KEY:
            return str(given.get(CONTROLLER_KEY) or row.get("controller_name") or "-")
        return str(given.get("task") or given.get("system") or row.get("system") or "-")

    rows = [{**row, **{key: own(row, key) for key in add}} for row in rows]
    grid = {**grid, **{key: list(dict.fromkeys(row[key] for row in rows)) for key in add}}
    return rows, [*keys, *add], grid


def write(rows: list[dict[str, Any]], keys: list[str], grid: dict[str, list[str]], out: Path) -> list[Path]:
    """The benchmark's files of a sweep: its controllers x its tasks, each the swept one or the jobs' own
    (:func:`with_own_axes`)."""
    if not rows:
        return []
    rows, keys, grid = with_own_axes(rows, keys, grid)
    written = [write_markdown(rows, keys, grid, out), plot_times(rows, keys, out)]
    written += [plot_curve(rows, keys, key, out) for key in CURVE_KEYS if key in keys]
    if all(key in keys for key in HEATMAP_KEYS):
        written.append(plot_heatmap(rows, keys, out))
    return written
