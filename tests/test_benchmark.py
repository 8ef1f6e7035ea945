"""torch_mppi/benchmark.py through the report: a hand-made benchmark sweep (finished, failed, died and missing
jobs) gives the expected benchmark.md; conf/benchmark/ and conf/task/ compose; the smoke suite end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hydra_util import REPO, compose_cfg, env
from omegaconf import OmegaConf

from torch_mppi.benchmark import cell, legend, samples_to_solve, task_times
from torch_mppi.report import report
from torch_mppi.sweeps import collect, sweep_grid

PARAMS = {"controller": "mppi,cem", "+task": "cartpole,acrobot20", "controller.num_samples": "32,64"}


def ok(k: int, n: int, lo: float, hi: float, t=None, t_ci=(None, None)) -> dict:
    return {"status": "ok", "episodes": n, "successes": k, "success": k / n, "success_ci95": [lo, hi],
            "swingup_time": t, "swingup_time_ci95": list(t_ci), "cost": 1.0}  # fmt: skip


@pytest.fixture
def sweep(tmp_path) -> Path:
    sweep = tmp_path / "multirun"
    sweep.mkdir()
    hydra = {"sweeper": {"params": PARAMS}, "overrides": {"task": ["+benchmark=swingup"]}}
    OmegaConf.save(OmegaConf.create({"hydra": hydra}), sweep / "multirun.yaml")
    jobs = [
        ("mppi", "cartpole", "32", ok(18, 20, 0.699, 0.972, 2.345, (2.1, 2.61))),
        ("mppi", "cartpole", "64", ok(20, 20, 0.839, 1.0, 2.0, (1.9, 2.2))),
        ("mppi", "acrobot20", "32", ok(0, 20, 0.0, 0.161)),
        ("mppi", "acrobot20", "64", ok(19, 20, 0.764, 0.991, 4.5, (4.0, 5.25))),
        ("cem", "cartpole", "32", {"status": "config_error", "error": "config error: x=1 is not accepted"}),
        ("cem", "cartpole", "64", None),  # died before writing metrics.json
        ("cem", "acrobot20", "64", ok(10, 20, 0.299, 0.701, 6.0, (5.0, 7.0))),
    ]  # cem acrobot20 K=32 has no folder: missing
    for num, (controller, task, k, metrics) in enumerate(jobs):
        job = sweep / str(num)
        (job / ".hydra").mkdir(parents=True)
        overrides = [f"controller={controller}", f"+task={task}", f"controller.num_samples={k}", "+benchmark=swingup"]
        OmegaConf.save(OmegaConf.create(overrides), job / ".hydra" / "overrides.yaml")
        if metrics is not None:
            (job / "metrics.json").write_text(json.dumps(metrics))
    return sweep


EXPECTED = """\
# Benchmark

Each cell: success k/n [Wilson 95% interval] · median swing-up time [bootstrap 95% interval over the successful \
episodes] s.

| controller | controller.num_samples | cartpole | acrobot20 |
|---|---|---|---|
| mppi | 32 | success 18/20 [0.70-0.97] · swing-up 2.35 [2.10-2.61] s | success 0/20 [0.00-0.16] · no swing-up |
| mppi | 64 | success 20/20 [0.84-1.00] · swing-up 2.00 [1.90-2.20] s | \
success 19/20 [0.76-0.99] · swing-up 4.50 [4.00-5.25] s |
| cem | 32 | failed | missing |
| cem | 64 | failed | success 10/20 [0.30-0.70] · swing-up 6.00 [5.00-7.00] s |

7 jobs: 5 finished, 2 not finished, 1 missing.

## Samples to solve (smallest K with success >= 95%)

| controller | task | K |
|---|---|---|
| cem | acrobot20 | none |
| cem | cartpole | none |
| mppi | acrobot20 | 64 |
| mppi | cartpole | 64 |

Jobs that did not finish:
- 4 (controller=cem, task=cartpole, controller.num_samples=32): config error: x=1 is not accepted
- 5 (controller=cem, task=cartpole, controller.num_samples=64): no metrics.json (the job died before writing it)

Missing jobs (no job folder):
- controller=cem, task=acrobot20, controller.num_samples=32
"""


def test_sweep_grid_reads_the_sweepers_params(sweep):
    assert sweep_grid(sweep) == {"controller": ["mppi", "cem"], "task": ["cartpole", "acrobot20"],
                                 "controller.num_samples": ["32", "64"]}  # fmt: skip


def test_a_value_on_the_command_line_replaces_the_grids(tmp_path):
    hydra = {"sweeper": {"params": PARAMS}, "overrides": {"task": ["+benchmark=samples", "controller=mppi",
                                                                   "controller.num_samples=8,16"]}}  # fmt: skip
    OmegaConf.save(OmegaConf.create({"hydra": hydra}), tmp_path / "multirun.yaml")
    assert sweep_grid(tmp_path) == {"controller": ["mppi"], "task": ["cartpole", "acrobot20"],
                                    "controller.num_samples": ["8", "16"]}  # fmt: skip


def test_report_writes_the_expected_benchmark_md(sweep, tmp_path):
    result = report(sweep, tmp_path / "out")
    assert [p.name for p in result["benchmark"]] == ["benchmark.md", "benchmark_times.png", "benchmark_samples.png"]
    assert (tmp_path / "out" / "benchmark.md").read_text() == EXPECTED
    assert (tmp_path / "out" / "benchmark_samples.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "out" / "report.md").is_file()  # the plain report is still written


def _synthetic_sweep(root: Path, params: dict[str, str], jobs: list[tuple[list[str], dict]]) -> Path:
    root.mkdir()
    OmegaConf.save(OmegaConf.create({"hydra": {"sweeper": {"params": params}, "overrides": {"task": []}}}),
                   root / "multirun.yaml")  # fmt: skip
    for num, (overrides, metrics) in enumerate(jobs):
        (root / str(num) / ".hydra").mkdir(parents=True)
        OmegaConf.save(OmegaConf.create(overrides), root / str(num) / ".hydra" / "overrides.yaml")
        (root / str(num) / "metrics.json").write_text(json.dumps(metrics))
    return root


def _png(path: Path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_robustness_and_sensitivity_sweeps_get_their_figures(tmp_path):
    times = {"per_episode": {"success": [True, True, False, True], "swingup_time": [2.0, 2.5, None, 3.0]}}
    robust = _synthetic_sweep(tmp_path / "robust", {"controller": "mppi,cem", "+task": "cartpole",
                                                    "sim.mismatch.relative": "0.0,0.3"}, [
        ([f"controller={c}", "+task=cartpole", f"sim.mismatch.relative={r}"], {**ok(k, 4, 0.3, 1.0, 2.5), **times})
        for c, r, k in [("mppi", "0.0", 4), ("mppi", "0.3", 3), ("cem", "0.0", 4), ("cem", "0.3", 1)]])  # fmt: skip
    names = [p.name for p in report(robust)["benchmark"]]
    assert names == ["benchmark.md", "benchmark_times.png", "benchmark_mismatch.png"]
    assert all(_png(robust / n) for n in names[1:])
    grid = [(lam, std) for lam in ("0.1", "1.0") for std in ("1.0", "3.0")]
    sens = _synthetic_sweep(tmp_path / "sens", {"controller": "mppi", "+task": "acrobot20",
                                                "controller.lambda_": "0.1,1.0", "noise.std": "1.0,3.0"}, [
        (["controller=mppi", "+task=acrobot20", f"controller.lambda_={lam}", f"noise.std={std}"],
         ok(i, 4, 0.0, 1.0, 3.0)) for i, (lam, std) in enumerate(grid)])  # fmt: skip
    names = [p.name for p in report(sens)["benchmark"]]
    assert names == ["benchmark.md", "benchmark_times.png", "benchmark_sensitivity.png"] and _png(sens / names[-1])


def test_samples_to_solve_is_the_smallest_k_at_95_percent(sweep):
    rows, keys = collect(sweep)
    assert samples_to_solve(rows, keys)[("mppi", "acrobot20")] == 64.0  # 19/20 = 95% counts, 0/20 does not


def test_a_sweep_of_neither_the_controller_nor_the_task_gets_the_jobs_own(tmp_path):
    # a seed sweep of one controller on one task: a row per seed, the task's column named by the jobs' +task=
    params = {"sim.seed": "0,1"}
    jobs = [([f"sim.seed={s}", "+task=acrobot20"], {**ok(k, 20, lo, hi, 3.0, (2.5, 3.5)), "controller": "cem",
                                                  "system": "acrobot"})
            for s, k, lo, hi in [(0, 20, 0.839, 1.0), (1, 19, 0.764, 0.991)]]  # fmt: skip
    sweep = _synthetic_sweep(tmp_path / "seeds", params, jobs)
    result = report(sweep)
    assert [p.name for p in result["benchmark"]] == ["benchmark.md", "benchmark_times.png"]
    text = (sweep / "benchmark.md").read_text()
    assert "| controller | sim.seed | acrobot20 |" in text
    assert "| cem | 0 | success 20/20 [0.84-1.00] · swing-up 3.00 [2.50-3.50] s |" in text
    assert "| cem | 1 | success 19/20 [0.76-0.99] · swing-up 3.00 [2.50-3.50] s |" in text
    assert "2 jobs: 2 finished, 0 not finished, 0 missing." in text
    # without a +task= (and from an earlier version's metrics, without the controller's name): the system, and "-"
    bare = _synthetic_sweep(tmp_path / "bare", params, [([f"sim.seed={s}"], {**ok(1, 1, 0.2, 1.0, 3.0), "system":
                                                                            "cartpole"}) for s in (0, 1)])
    assert "| controller | sim.seed | cartpole |\n" in report(bare)["benchmark"][0].read_text()
    assert "| - | 1 | success 1/1" in (bare / "benchmark.md").read_text()
    # a sweep of the controller on one task: the task's column named by its system
    ctrl = _synthetic_sweep(tmp_path / "ctrl", {"controller": "mppi,cem"}, [
        ([f"controller={c}"], {**ok(1, 1, 0.2, 1.0, 3.0), "system": "pendulum", "controller": c})
        for c in ("mppi", "cem")])
    text = report(ctrl)["benchmark"][0].read_text()
    assert "| controller | pendulum |" in text and "| mppi | success 1/1" in text and "| cem | success 1/1" in text


def test_cell_of_an_arms_reach():
    row = {"status": "ok", "episodes": 20, "successes": 19, "success": 0.95, "success_ci95": [0.76, 0.99],
           "success_tip": None, "successes_tip": None, "reach_time": 1.18, "reach_time_ci95": [1.1, 2.0],
           "collision_episodes": 0}
    assert cell(row) == "success 19/20 [0.76-0.99] · reach 1.18 [1.10-2.00] s · collisions in 0/20"
    assert cell(row, "_tip") == "-"  # the tip-height rule is not an arm's
    assert "An arm's reach succeeds within its cost's tolerance" in legend([row])


def test_cell_of_a_single_episode_job():
    assert cell({"status": "ok", "success": True, "swingup_time": 3.0}) == "success 1/1 · swing-up 3.00 s"


@pytest.mark.parametrize("suite", ["swingup", "samples", "robustness", "robustness_noise", "sensitivity", "smoke",
                                   "navigation", "race", "costmap", "gates", "plants"])
def test_every_suite_and_task_composes(suite):
    params = OmegaConf.load(REPO / "conf" / "benchmark" / f"{suite}.yaml").hydra.sweeper.params
    tasks, controllers = str(params["+task"]).split(","), str(params["controller"]).split(",")
    for i in range(max(len(tasks), len(controllers))):  # every task and every controller once
        task, controller = tasks[i % len(tasks)], controllers[i % len(controllers)]
        cfg = compose_cfg(f"+benchmark={suite}", f"+task={task}", f"controller={controller}")
        assert cfg.sim.seed == 1000 and cfg.recording.enabled is False
        assert cfg.controller.name == controller and cfg.sim.episodes == (4 if suite == "smoke" else 20)


@pytest.mark.parametrize("task, system, u_max, duration", [
    ("cartpole", "cartpole", 50.0, 5.0), ("acrobot20", "acrobot", 20.0, 10.0), ("acrobot10", "acrobot", 10.0, 10.0),
    ("two_link_arm", "two_link_arm", 20.0, 10.0), ("pendulum", "pendulum", 5.0, 5.0),
])  # fmt: skip
def test_tasks_set_system_bounds_and_duration(task, system, u_max, duration):
    cfg = compose_cfg(f"+task={task}", "controller=cem")
    assert (cfg.system.name, cfg.system.u_max, cfg.sim.duration) == (system, u_max, duration)
    assert cfg.cost.name == "swingup"
    if system == "cartpole":  # the per-system defaults and the tuned presets follow the task's system
        assert cfg.noise.std == 20.0 and cfg.controller.min_std == 4.0


@pytest.mark.slow
@pytest.mark.cli
def test_smoke_benchmark_end_to_end_through_the_report(tmp_path):
    sweep = tmp_path / "smoke"
    run = subprocess.run([sys.executable, "-m", "torch_mppi.run", "-m", "+benchmark=smoke", f"hydra.sweep.dir={sweep}"],
                         cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=400)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    rep = subprocess.run([sys.executable, "-m", "torch_mppi.report", str(sweep)], cwd=tmp_path, env=env(),
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert rep.returncode == 0, rep.stderr[-2000:]
    text = (sweep / "benchmark.md").read_text()
    assert "| controller | cartpole | pendulum |" in text and "4 jobs: 4 finished, 0 not finished, 0 missing." in text
    for controller in ("mppi", "cem"):
        line = next(line for line in text.splitlines() if line.startswith(f"| {controller} |"))
        assert line.count("success ") == 2 and line.count("/4 [") == 2
    jobs = [json.loads(p.read_text()) for p in sweep.glob("*/metrics.json")]
    assert sum(job["successes"] for job in jobs) >= 12  # 15 of 16 on these seeds: both swing up in 4 s
    metrics = jobs[0]
    assert metrics["episodes"] == 4 and metrics["duration"] == 4.0
    for name in ("swingup_time_ci95", "time_upright", "peak_u", "control_rate", "control_hf_share", "ess_share"):
        assert name in metrics, name
    assert 0.0 < metrics["ess_share"] <= 1.0 and metrics["peak_u"] > 0.0


def test_benchmark_md_has_the_strict_table_and_the_tip_heights(tmp_path):
    def both(k, k_tip, t, t_tip):
        return {**ok(k, 20, 0.1, 0.9, t, (t, t)), "successes_tip": k_tip, "success_tip": k_tip / 20,
                "success_tip_ci95": [0.2, 1.0], "swingup_time_tip": t_tip, "swingup_time_tip_ci95": [t_tip, t_tip],
                "angle_tol": 0.3, "velocity_tol": 2.0}  # fmt: skip

    sweep = _synthetic_sweep(tmp_path / "s", {"controller": "mppi,cem", "+task": "acrobot20"}, [
        (["controller=mppi", "+task=acrobot20"], both(12, 20, 4.0, 3.0)),
        (["controller=cem", "+task=acrobot20"], both(0, 3, None, 8.0))])  # fmt: skip
    text = report(sweep)["benchmark"][0].read_text()
    strict, tip = text.split("## By the tip height")
    assert ("Success: balanced over the whole last second, every joint angle within 0.3 rad of the upright and "
            "every joint's rate within 2 rad/s.") in strict
    assert "| mppi | success 12/20 [0.10-0.90] · swing-up 4.00 [4.00-4.00] s |" in strict
    assert "| cem | success 0/20 [0.10-0.90] · no swing-up |" in strict
    assert "| mppi | success 20/20 [0.20-1.00] · swing-up 3.00 [3.00-3.00] s |" in tip
    assert "| cem | success 3/20 [0.20-1.00] · swing-up 8.00 [8.00-8.00] s |" in tip
    assert cell({"status": "ok", "success": False, "success_tip": True, "swingup_time_tip": 2.0}, "_tip") == (
        "success 1/1 · swing-up 2.00 s")


def _vehicle(k: int, n: int, time_key: str, times: list[float | None], hits: str, hit: int) -> dict:
    flags = [t is not None for t in times]
    return {**ok(k, n, 0.5, 1.0), "swingup_time": None, time_key: 2.0, f"{time_key}_ci95": [1.5, 2.5], hits: hit,
            "per_episode": {"success": flags, time_key: [t if t is not None else float("nan") for t in times]}}


def test_a_vehicle_suite_names_its_times_and_draws_them(tmp_path):
    nav = _vehicle(2, 3, "arrival_time", [27.0, None, 28.0], "collision_episodes", 1)
    lap = _vehicle(3, 3, "lap_time", [23.0, 23.5, 24.0], "violation_episodes", 0)
    only = _synthetic_sweep(tmp_path / "nav", {"controller": "mppi", "+task": "forest_sparse"},
                            [(["controller=mppi", "+task=forest_sparse"], nav)])
    text = report(only)["benchmark"][0].read_text()
    assert ("Each cell: success k/n [Wilson 95% interval] · median arrival time [bootstrap 95% interval over the "
            "successful episodes] s · collisions in k/n: the episodes with a collision.\n") in text
    assert "swing-up" not in text
    both = _synthetic_sweep(tmp_path / "both", {"controller": "mppi", "+task": "forest_sparse,race"},
                            [(["controller=mppi", "+task=forest_sparse"], nav),
                             (["controller=mppi", "+task=race"], lap)])
    result = report(both)
    text = result["benchmark"][0].read_text()
    assert "median arrival or lap time (the task's) [bootstrap" in text and "off the track in k/n: the episodes" in text
    assert "| mppi | success 2/3 [0.50-1.00] · arrival 2.00 [1.50-2.50] s · collisions in 1/3 | " in text
    rows, keys = collect(both)
    assert task_times(rows, keys) == {"forest_sparse": ("arrival", [("mppi\n2/3", [27.0, 28.0])]),
                                      "race": ("lap", [("mppi\n3/3", [23.0, 23.5, 24.0])])}
    assert _png(both / "benchmark_times.png")


def test_a_mixed_suite_names_every_time():
    rows = [{"status": "ok", "success": 1.0},
            {"status": "ok", "success": 1.0, "lap_time": 3.0, "violation_episodes": 0},
            {"status": "failed", "collision_episodes": 0}]
    assert "median swing-up or lap time (the task's)" in legend(rows)
