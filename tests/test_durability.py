"""torch_mppi/checkpoint.py and the app around it: a run killed outright at any moment leaves whole files (the
episode up to its last checkpoint, a recording at least as long, JSON and npz that load), the report lists it as
incomplete, and SIGINT and SIGTERM finish every file up to the last step (status interrupted).

Real subprocesses of ``python -m torch_mppi.run``, killed at seeded random steps (through the TORCH_MPPI_FAULT
testing aid, deterministic) and at seeded random moments from outside (whatever the process is doing then)."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hydra_util import compose_cfg, env
from rerun.chunk import RrdReader

from torch_mppi import checkpoint
from torch_mppi.report import report
from torch_mppi.run import run

DT, EVERY = 0.01, 5  # sim.checkpoint_every=0.05: a checkpoint every 5 steps
RUN = [
    "system=cartpole", "controller.num_samples=16", "controller.horizon=5", "sim.duration=4", "progress=false",
    "threads=1", f"sim.checkpoint_every={EVERY * DT}", "recording.send_every=3",
]  # fmt: skip
STEPS = 400


def start(out: Path, *extra: str, fault: str | None = None) -> subprocess.Popen:
    e = env()
    if fault:
        e[checkpoint.FAULT_ENV] = fault
    return subprocess.Popen(
        [sys.executable, "-m", "torch_mppi.run", *RUN, *extra, f"hydra.run.dir={out}"], env=e, cwd=out.parent,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def recorded_steps(path: Path) -> list[int]:
    """The steps of the running cost in a recording (a file without its footer, as a killed run leaves it)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        steps = []
        for chunk in RrdReader(path).stream().to_chunks():
            if not chunk.is_static and chunk.entity_path == "/series/cost/running":
                steps.extend(chunk.to_record_batch().column("step").to_pylist())
    return sorted(steps)


def check_folder(out: Path) -> dict:
    """Every file whole and the three records consistent; returns metrics.json, and the steps of episode.npz
    and of the recording."""
    found = {"metrics": None, "npz_steps": None, "rrd_steps": None}
    for path in out.glob("*.json"):
        json.loads(path.read_text())  # no truncated JSON
    if (out / "metrics.json").is_file():
        found["metrics"] = json.loads((out / "metrics.json").read_text())
    if (out / "episode.npz").is_file():
        with np.load(out / "episode.npz") as ep:  # no truncated npz: every array loads
            arrays = {k: ep[k] for k in ep.files}
        n = arrays["states"].shape[0] - 1
        assert arrays["time"].shape == (n + 1,) and arrays["compute_time"].shape == (n,)
        if n:
            assert arrays["commands"].shape == (n, 1) and arrays["costs"].shape == (n,)
            assert arrays["diag_ess"].shape == (n,) and np.isfinite(arrays["states"]).all()
        found["npz_steps"] = n
    if (out / "recording.rrd").is_file() and (out / "recording.rrd").stat().st_size:
        steps = recorded_steps(out / "recording.rrd")
        assert steps == list(range(len(steps)))  # from step 0, no gap
        found["rrd_steps"] = len(steps)
    metrics = found["metrics"]
    if metrics is not None and metrics["status"] == "running":  # the last checkpoint
        assert found["npz_steps"] is not None and found["npz_steps"] % EVERY == 0
        # episode.npz is written just before metrics.json: it may be one checkpoint ahead
        assert found["npz_steps"] in (metrics["steps"], metrics["steps"] + EVERY)
        assert metrics["steps_total"] == STEPS and metrics["checkpoint_time"] == pytest.approx(metrics["steps"] * DT)
    if found["npz_steps"] is not None and found["rrd_steps"] is not None:
        assert found["rrd_steps"] >= found["npz_steps"]  # recorders are flushed before each checkpoint
    return found


def test_checkpoints_as_the_run_goes(tmp_path):
    """In process: at each step the files hold the last checkpoint (every 2 steps; an observer given to run
    sees the step before that step's checkpoint), and the end leaves none of the checkpoint's own keys behind."""
    seen = []

    def look(step, *_):
        with np.load(tmp_path / "episode.npz") as ep:
            n = ep["states"].shape[0] - 1
        metrics = json.loads((tmp_path / "metrics.json").read_text())
        seen.append((step, n, metrics["status"], metrics["steps"]))

    cfg = compose_cfg("system=cartpole", "controller.num_samples=8", "sim.duration=0.1", "sim.checkpoint_every=0.02",
                      "progress=false", "recording.enabled=false")  # fmt: skip
    metrics = run(cfg, tmp_path, observers=[lambda step, *a: look(step, *a) if step >= 2 else None])
    assert seen == [(k, k // 2 * 2, "running", k // 2 * 2) for k in range(2, 10)]
    assert metrics["status"] == "ok" and metrics["steps"] == 10 and "checkpoint_time" not in metrics
    assert not list(tmp_path.glob("*.tmp*"))


def test_checkpoint_every_null_writes_only_at_the_end(tmp_path):
    cfg = compose_cfg("system=cartpole", "controller.num_samples=8", "sim.duration=0.05", "sim.checkpoint_every=null",
                      "progress=false", "recording.enabled=false")  # fmt: skip
    written = []
    run(cfg, tmp_path, observers=[lambda *a: written.append((tmp_path / "episode.npz").exists())])
    assert written == [False] * 5 and (tmp_path / "episode.npz").is_file()


@pytest.mark.parametrize("seed", [1, 2])
def test_killed_at_a_random_step_keeps_the_last_checkpoint(tmp_path, seed):
    step = random.Random(seed).randrange(STEPS - 1)
    out = tmp_path / "run"
    proc = start(out, fault=f"kill@{step}")
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == -signal.SIGKILL, stderr
    found = check_folder(out)
    kept = (step + 1) // EVERY * EVERY
    assert found["metrics"]["status"] == "running" and found["metrics"]["steps"] == kept
    assert found["npz_steps"] == kept and found["rrd_steps"] >= kept
    rows = report(out)["rows"]
    assert [r["status"] for r in rows] == ["incomplete"] and f"{kept} of {STEPS} steps" in rows[0]["error"]
    assert "did not finish" in (out / "report.md").read_text()


@pytest.mark.parametrize("seed", [3, 4])
def test_killed_at_a_random_moment_leaves_whole_files(tmp_path, seed):
    """SIGKILL from outside at a seeded random moment once the episode has started: whatever was being written
    then, every file loads and they agree."""
    out = tmp_path / "run"
    proc = start(out)
    deadline = time.monotonic() + 240
    while not (out / "metrics.json").is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)  # the first checkpoint
    time.sleep(random.Random(seed).uniform(0.0, 1.0))
    proc.kill()
    proc.communicate(timeout=60)
    found = check_folder(out)
    assert found["metrics"] is not None
    status = {"running": "incomplete", "ok": "ok"}[found["metrics"]["status"]]  # ok: it finished first
    assert [r["status"] for r in report(out)["rows"]] == [status]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_sigterm_and_sigint_finish_the_files(tmp_path, sig):
    out = tmp_path / "run"
    proc = start(out)
    deadline = time.monotonic() + 240
    while not (out / "metrics.json").is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.3)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, stderr
    assert stderr.strip().count("\n") == 0 and signal.Signals(sig).name in stderr  # one line, no traceback
    found = check_folder(out)
    metrics = found["metrics"]
    assert metrics["status"] == "interrupted" and metrics["error"] == f"Interrupted: interrupted by {sig.name}"
    assert 0 < metrics["steps"] < STEPS and found["npz_steps"] == metrics["steps"] == found["rrd_steps"]
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    assert [r["status"] for r in report(out)["rows"]] == ["interrupted"]


def test_a_signal_at_a_chosen_step_stops_there(tmp_path):
    """TORCH_MPPI_FAULT=term@STEP: SIGTERM raised inside the loop; every step up to it is kept."""
    out = tmp_path / "run"
    proc = start(out, "sim.duration=0.3", fault="term@17")
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    found = check_folder(out)
    assert found["metrics"]["status"] == "interrupted" and found["metrics"]["steps"] == 18
    assert found["npz_steps"] == 18 == found["rrd_steps"]


def test_faults_parse_and_match():
    assert checkpoint.faults(["sim.seed=1"], "") == []
    (fault,) = checkpoint.faults(["sim.seed=1", "a=b"], "raise@3:sim.seed=1;kill@2:sim.seed=2")
    assert (fault.action, fault.step) == ("raise", 3)
    assert [f.action for f in checkpoint.faults([], "kill;term@4")] == ["kill", "term"]
    with pytest.raises(RuntimeError, match="fault injected by TORCH_MPPI_FAULT: raise at step 3"):
        fault(3)
    fault(2)  # another step: nothing
    for bad in ("explode", "kill@x", "raise@-1"):
        with pytest.raises(ValueError, match="TORCH_MPPI_FAULT=.* is not accepted"):
            checkpoint.faults([], bad)


def test_npz_and_json_are_written_whole(tmp_path):
    """The writers go through a temporary name: a reader never sees a half file (the name appears whole)."""
    from torch_mppi import outputs

    outputs.save_npz(tmp_path / "a.npz", {"x": np.arange(5)})
    outputs.write_json(tmp_path / "a.json", {"x": 1})
    checkpoint.write_text(tmp_path / "a.yaml", "x: 1\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.npz", "a.yaml"]
    assert zipfile.ZipFile(tmp_path / "a.npz").testzip() is None
