"""torch_mppi/outputs.py: the progress bar's compiling phase and the summary line."""

from __future__ import annotations

import io
import math
import subprocess
import time

import pytest
import torch

from torch_mppi.outputs import (
    COMPILING,
    Progress,
    cache_counts,
    command_times,
    git_commit,
    loaded_from_cache,
    summary,
)


def test_progress_shows_compiling_then_restarts_its_timer():
    out = io.StringIO()
    bar = Progress(10, "acrobot", compiles=True, file=out)
    time.sleep(1.2)  # the first command compiling: the phase's timer keeps ticking meanwhile
    shown = out.getvalue()
    assert f"acrobot: {COMPILING}" in shown and "00:01" in shown
    bar(1, 10)  # the first step is done: the bar starts again, so its ETA counts compiled steps only
    assert bar.bar.n == 1 and bar.bar.format_dict["elapsed"] < 1.0
    assert bar.bar.desc.startswith("acrobot (compiled in 1.")
    for k in range(2, 11):
        bar(k, 10)
    bar.close()
    assert bar.bar.n == 10 and not bar._ticker.is_alive()


def test_progress_without_compiling_or_disabled():
    out = io.StringIO()
    bar = Progress(3, "cartpole", file=out)
    for k in range(1, 4):
        bar(k, 3)
    bar.close()
    assert "compiling" not in out.getvalue() and "3/3" in out.getvalue()
    quiet = io.StringIO()
    silent = Progress(3, "cartpole", enabled=False, compiles=True, file=quiet)
    silent(1, 3)
    silent.close()
    assert quiet.getvalue() == "" and silent._ticker is None


def test_progress_says_when_the_command_came_from_the_compile_cache():
    out = io.StringIO()
    bar = Progress(10, "acrobot", compiles=True, file=out, from_cache=lambda: True)
    bar(1, 10)
    assert bar.bar.desc.startswith("acrobot (loaded from the compile cache)")
    bar.close()
    compiled = Progress(10, "acrobot", compiles=True, file=io.StringIO(), from_cache=lambda: False)
    compiled(1, 10)
    assert compiled.bar.desc.startswith("acrobot (compiled in 0.")
    compiled.close()


def test_summary_lines():
    ok = {"status": "ok", "success": True, "swingup_time": 3.61, "compute_ms_p50": 5.3, "realtime_factor": 1.9}
    assert summary("acrobot", ok) == "acrobot: success, swing-up 3.6 s, 5.3 ms/step median, 1.9x real time"
    slow = dict(ok, compute_ms_p99=7.93, compute_ms_max=131.4)
    assert summary("acrobot", slow) == ("acrobot: success, swing-up 3.6 s, 5.3 ms/step median (p99 7.9 ms, worst "
                                        "131 ms), 1.9x real time")  # fmt: skip
    compiled = dict(slow, compiled=True, compile_seconds=18.24, compute_ms_p50=0.52, compute_ms_p99=0.613,
                    realtime_factor=19.0, compile_cache={"hits": 0, "misses": 3, "stored": 3})  # fmt: skip
    assert summary("acrobot", compiled).endswith("0.5 ms/step median (p99 0.61 ms, worst 131 ms), 19x real time, "
                                                 "compiled in 18.2 s")  # fmt: skip
    cached = dict(compiled, compile_seconds=0.04, compile_cache={"hits": 3, "misses": 0, "stored": 0})
    assert summary("acrobot", cached).endswith("19x real time, loaded from the compile cache")
    assert "0.0 s" not in summary("acrobot", cached)
    partly = dict(compiled, compile_cache={"hits": 2, "misses": 1, "stored": 1})  # one graph compiled
    assert summary("acrobot", partly).endswith("compiled in 18.2 s")
    refused = {"status": "config_error", "error": "config error: x=1"}
    assert summary("acrobot", refused) == "acrobot: config_error: config error: x=1"


def test_vehicle_summary_lines_name_their_task():
    timing = {"status": "ok", "compute_ms_p50": 5.3, "realtime_factor": 1.9}
    batch = dict(timing, episodes=20, successes=19, success_ci95=[0.76, 0.99], swingup_time=None)
    lap = dict(batch, lap_time=21.44, violation_episodes=1)
    assert summary("bicycle", lap).startswith("bicycle: 19/20 episodes lapped within the track (95% CI 76%-99%), "
                                              "median lap 21.4 s, 1/20 off the track, 5.3 ms/step")  # fmt: skip
    flight = dict(batch, finish_time=float("nan"), frame_episodes=0, successes=0, success_ci95=[0.0, 0.16])
    assert summary("quadrotor", flight).startswith("quadrotor: 0/20 episodes through every gate (95% CI 0%-16%), "
                                                   "0/20 touched a frame,")  # fmt: skip
    drive = dict(timing, success=True, arrival_time=27.36)
    assert summary("diff_drive", drive).startswith("diff_drive: success, at the goal from 27.4 s,")
    crash = dict(timing, success=False, arrival_time=None, collided=True)
    assert summary("diff_drive", crash).startswith("diff_drive: failure, a collision,")
    short = dict(timing, success=False, finish_time=None, frame_hits=0, gates_passed=2)
    assert summary("quadrotor", short).startswith("quadrotor: failure, 2 gates passed,")


def test_the_slow_end_of_the_command_times():
    times = torch.full((1000,), 1e-3, dtype=torch.float64)
    times[-20:] = 8e-3  # 2% slow commands: the median hides them, the 99th percentile does not
    times[3] = 0.25
    slow = command_times(times)
    assert slow["compute_ms_p99"] == pytest.approx(8.0) and slow["compute_ms_max"] == pytest.approx(250.0)
    assert all(math.isnan(v) for v in command_times(torch.zeros(0)).values())
    assert cache_counts({"hits": 1, "misses": 2}, {"hits": 4, "misses": 2}) == {"hits": 3, "misses": 0}
    assert loaded_from_cache({"hits": 3, "misses": 0}) and not loaded_from_cache({"hits": 0, "misses": 0})
    assert not loaded_from_cache(None) and not loaded_from_cache({"hits": 2, "misses": 1})
    assert loaded_from_cache({"hits": 0, "shared": 3, "misses": 0})  # this process's graphs of an earlier run


@pytest.mark.slow
@pytest.mark.compile
def test_a_run_served_from_the_compile_cache_says_so(tmp_path, monkeypatch):
    """The second compiled run of one configuration loads its graphs from the cache: its summary says so, not
    ``compiled in 0.0 s``, and its metrics count this run's hits only."""
    from hydra_util import compose_cfg

    from torch_mppi.run import run

    monkeypatch.setenv("TORCH_MPPI_CACHE_DIR", str(tmp_path / "cache"))
    cfg = compose_cfg("system=cartpole", "controller.compile=true", "controller.num_samples=16", "sim.duration=0.1",
                      "progress=false", "threads=1", "recording.enabled=false")  # fmt: skip
    first = run(cfg, tmp_path / "first")
    second = run(cfg, tmp_path / "second")
    assert first["compile_cache"]["hits"] == 0 and first["compile_cache"]["stored"] > 0
    assert "compiled in" in first["summary"] and "compile cache" not in first["summary"]
    reused = second["compile_cache"]["hits"] + second["compile_cache"].get("shared", 0)  # from the files or memory
    assert reused > 0 and second["compile_cache"]["misses"] == 0
    assert second["summary"].endswith("x real time, loaded from the compile cache"), second["summary"]
    for metrics in (first, second):
        assert metrics["compute_ms_p50"] <= metrics["compute_ms_p99"] <= metrics["compute_ms_max"]


def test_a_run_s_own_output_does_not_make_the_checkout_dirty(tmp_path):
    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    (tmp_path / "torch_mppi").mkdir()
    (tmp_path / "torch_mppi" / "__init__.py").write_text("x = 1\n")
    (tmp_path / "pyproject.toml").write_text("[project]\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    here = tmp_path / "torch_mppi"
    assert git_commit(here)["dirty"] is False
    (tmp_path / "multirun_out").mkdir()
    (tmp_path / "multirun_out" / "metrics.json").write_text("{}")  # a sweep's folder in the checkout
    (tmp_path / "notes.txt").write_text("")
    assert git_commit(here)["dirty"] is False
    (here / "new.py").write_text("")  # new code
    assert git_commit(here)["dirty"] is True
    (here / "new.py").unlink()
    (here / "__init__.py").write_text("x = 2\n")  # changed code
    assert git_commit(here)["dirty"] is True
