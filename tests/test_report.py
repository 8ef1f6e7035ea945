"""torch_mppi/report.py on a hand-made multirun folder: finished, failed-with-error and died-silently jobs."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from torch_mppi.report import bins, by_value, main, report, short, succeeded, success_bars
from torch_mppi.sweeps import collect, swept_keys

SWEEP = ["controller.lambda_=0.1,1", "sim.seed=range(2)", "controller.num_samples=32"]


def make_job(sweep: Path, num: int, overrides: list[str], metrics: dict | None) -> None:
    job = sweep / str(num)
    (job / ".hydra").mkdir(parents=True)
    OmegaConf.save(OmegaConf.create(overrides), job / ".hydra" / "overrides.yaml")
    if metrics is not None:
        (job / "metrics.json").write_text(json.dumps(metrics))


@pytest.fixture
def sweep(tmp_path) -> Path:
    sweep = tmp_path / "multirun"
    sweep.mkdir()
    OmegaConf.save(OmegaConf.create({"hydra": {"overrides": {"task": SWEEP}}}), sweep / "multirun.yaml")
    ok = {"status": "ok", "energy": 1.0, "effort": 2.0, "smoothness": 0.1, "compute_ms_p50": 1.0}
    jobs = [
        ("0.1", "0", dict(ok, success=True, swingup_time=3.0, cost=10.0)),
        ("0.1", "1", dict(ok, success=False, swingup_time=None, cost=20.0)),
        ("1", "0", {"status": "config_error", "error": "config error: x=1 is not accepted", "success": False}),
        ("1", "1", None),  # died before writing metrics.json
    ]
    for num, (lam, seed, metrics) in enumerate(jobs):
        make_job(sweep, num, [f"controller.lambda_={lam}", f"sim.seed={seed}", "controller.num_samples=32"], metrics)
    (sweep / ".submitit" / "123").mkdir(parents=True)  # launcher logs are not jobs
    return sweep


def test_swept_keys_from_multirun_yaml(sweep):
    assert swept_keys(sweep) == ["controller.lambda_", "sim.seed"]
    assert swept_keys(sweep / "0") == []


def test_collect_marks_failed_jobs(sweep):
    rows, keys = collect(sweep)
    assert keys == ["controller.lambda_", "sim.seed"]
    assert [row["job"] for row in rows] == ["0", "1", "2", "3"]
    assert [row["status"] for row in rows] == ["ok", "ok", "failed", "failed"]
    assert rows[2]["error"] == "config error: x=1 is not accepted"
    assert "no metrics.json" in rows[3]["error"]
    assert rows[3]["controller.lambda_"] == "1" and rows[3]["sim.seed"] == "1"


def test_by_value(sweep):
    rows, _ = collect(sweep)
    small, large = by_value(rows, "controller.lambda_")
    assert (small["value"], small["finished"], small["failed"], small["success_rate"]) == ("0.1", 2, 0, 0.5)
    assert small["mean_cost"] == 15.0
    assert (large["finished"], large["failed"]) == (0, 2) and math.isnan(large["success_rate"])
    seed0, _ = by_value(rows, "sim.seed")
    assert (seed0["jobs"], seed0["finished"], seed0["success_rate"]) == (2, 1, 1.0)


def test_success_bars_show_zero_and_all_failed(sweep):
    rows, _ = collect(sweep)
    assert success_bars(by_value(rows, "controller.lambda_")) == [(0.5, "50% (1/2)"), (0.0, "0: all failed")]
    assert success_bars(by_value(rows, "sim.seed")) == [(1.0, "100% (1/1)"), (0.0, "0% (0/1)")]


def test_a_sweep_where_every_job_failed_still_plots(tmp_path):
    sweep = tmp_path / "multirun"
    sweep.mkdir()
    OmegaConf.save(OmegaConf.create({"hydra": {"overrides": {"task": ["sim.seed=0,1"]}}}), sweep / "multirun.yaml")
    refused = {"status": "config_error", "error": "config error: x", "success": False}
    for num in range(2):
        make_job(sweep, num, [f"sim.seed={num}"], refused)
    result = report(sweep)
    assert [p.name for p in result["plots"]] == ["report_sim.seed.png"]
    assert "2 jobs: 0 finished, 2 failed; no episode finished." in result["markdown"].read_text()
    assert success_bars(by_value(result["rows"], "sim.seed")) == [(0.0, "0: all failed")] * 2


def test_report_writes_tables_and_plots(sweep, tmp_path):
    out = tmp_path / "out"
    result = report(sweep, out)
    with (out / "report.csv").open() as f:
        table = list(csv.DictReader(f))
    assert [r["status"] for r in table] == ["ok", "ok", "failed", "failed"]
    assert table[0]["controller.lambda_"] == "0.1" and table[0]["cost"] == "10.0" and table[0]["success"] == "True"
    markdown = (out / "report.md").read_text()
    assert markdown.startswith("| job | status | controller.lambda_ | sim.seed | success |")
    assert "4 jobs: 2 finished, 2 failed; 1/2 episodes of the finished jobs succeeded." in markdown
    assert "- 2: config error: x=1 is not accepted" in markdown and "- 3: no metrics.json" in markdown
    assert sorted(p.name for p in result["plots"]) == ["report_controller.lambda_.png", "report_sim.seed.png"]
    for plot in result["plots"]:
        assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_main(sweep, tmp_path, capsys):
    assert main([str(sweep)]) == 0
    assert "| 0 | ok | 0.1 | 0 | yes | 3 |  |  | 10 |" in capsys.readouterr().out  # no tip-height entries
    assert (sweep / "report.csv").is_file()
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main([str(empty)]) == 1
    assert main([str(tmp_path / "missing")]) == 2


def test_sweep_md_says_how_the_sweep_ran_without_a_machines_paths(tmp_path):
    sweep = tmp_path / "multirun"
    sweep.mkdir()
    task = ["+benchmark=smoke", f"hydra.sweep.dir={tmp_path}/somewhere"]
    OmegaConf.save(OmegaConf.create({"hydra": {"overrides": {"task": task}}}), sweep / "multirun.yaml")
    for num, (commit, dirty, start, end) in enumerate([("a" * 40, False, "07:00:00", "07:02:00"),
                                                        ("b" * 40, True, "07:02:00", "07:05:30")]):  # fmt: skip
        make_job(sweep, num, [f"sim.seed={num}"], {"status": "ok", "success": True, "compile_seconds": 30.0})
        manifest = {"git_commit": commit, "git_dirty": dirty, "cpu": "Some CPU", "cpu_count": 2, "torch_threads": 1,
                    "device": "cpu", "packages": {"torch": "2.13.0", "python": "3.11"},
                    "start_time": f"2026-01-01T{start}+00:00", "end_time": f"2026-01-01T{end}+00:00"}  # fmt: skip
        (sweep / str(num) / "manifest.json").write_text(json.dumps(manifest))
    text = report(sweep)["summary"].read_text()
    assert "python -m torch_mppi.run -m +benchmark=smoke\n" in text and str(tmp_path) not in text
    assert "aaaaaaaaaa (1 jobs)" in text and "bbbbbbbbbb with uncommitted changes (1 jobs)" in text
    assert "Some CPU, 2 CPUs, 1 torch threads, cpu" in text and "torch 2.13.0" in text
    assert "- wall time: 5.5 min" in text and "of which 1.0 min compiling" in text


def batched(k: int, k_tip: int, n: int = 20, cost: float = 1.0) -> dict:
    return {"status": "ok", "episodes": n, "successes": k, "success": k / n, "successes_tip": k_tip,
            "success_tip": k_tip / n, "cost": cost}  # fmt: skip


def test_episodes_are_counted_not_jobs(tmp_path):
    sweep = tmp_path / "multirun"
    sweep.mkdir()
    OmegaConf.save(OmegaConf.create({"hydra": {"overrides": {"task": ["sim.seed=0,1,2"]}}}), sweep / "multirun.yaml")
    for num, metrics in enumerate([batched(18, 20), batched(19, 20), batched(0, 3)]):  # every job has a success
        make_job(sweep, num, [f"sim.seed={num % 2}"], metrics)  # (tip) but the last, by the strict rule
    rows, _ = collect(sweep)
    assert succeeded(rows) == "37/60 episodes of the finished jobs succeeded (tip-height rule: 43/60)"
    assert "3 jobs: 3 finished, 0 failed; 37/60 episodes" in report(sweep)["markdown"].read_text()
    assert success_bars(by_value(rows, "sim.seed")) == [(0.45, "45% (18/40)"), (0.95, "95% (19/20)")]
    single = [{"status": "ok", "success": True}, {"status": "ok", "success": False}, {"status": "failed"}]
    assert succeeded(single) == "1/2 episodes of the finished jobs succeeded"  # single-episode jobs, no tip rule


def test_axis_labels_of_a_tuning_folder_are_short():
    assert short("0.6112011859217914") == "0.611" and short("1.5e-05") == "1.5e-05" and short("0.61") == "0.61"
    assert short("1024") == "1024" and short("32.0") == "32.0" and short("mppi") == "mppi"
    assert short("1234.5678") == "1.23e+03" and short("0.00012345678") == "0.000123"
    values = [str(0.1 + i / 100 + 1e-9 * i) for i in range(12)]  # 12 distinct trials' values: binned
    label = bins(values)
    assert len(set(label.values())) == 6 and label[values[0]] == label[values[1]] == "0.1-0.11"
    assert label[values[-1]] == "0.2-0.21" and bins(values[:8]) is None and bins([*values, "x"]) is None


def test_a_tuning_folder_plots_in_bins(tmp_path):
    sweep = tmp_path / "multirun"
    sweep.mkdir()
    OmegaConf.save(OmegaConf.create({"hydra": {"overrides": {"task": []}}}), sweep / "multirun.yaml")
    rng = np.random.default_rng(0)
    for num, alpha in enumerate(rng.uniform(0.2, 0.9, size=20).tolist()):
        make_job(sweep, num, [f"controller.alpha={alpha!r}"], batched(int(alpha * 20), 20, cost=float(alpha)))
    result = report(sweep)
    groups = by_value(result["rows"], "controller.alpha")
    assert len(groups) == 6 and sum(g["jobs"] for g in groups) == 20
    assert all(len(part) <= 5 for g in groups for part in g["value"].split("-"))  # 3 significant digits
    assert [p.name for p in result["plots"]] == ["report_controller.alpha.png"]
