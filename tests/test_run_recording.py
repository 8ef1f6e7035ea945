"""The recording in the Hydra app: recording.rrd in the run folder by default, no Rerun stream at all with
recording.enabled=false, its options checked before any rollout, and the planar arm reaching its target."""

from __future__ import annotations

import json
import warnings

import pytest
import rerun
import torch
from hydra_util import compose_cfg
from rerun.chunk import RrdReader

from torch_mppi.build import ConfigError, build
from torch_mppi.run import run

TINY = ["controller.num_samples=16", "sim.duration=0.1", "progress=false", "threads=1"]


@pytest.fixture(autouse=True)
def _strict(_seeded):
    rerun.set_strict_mode(True)
    yield
    rerun.set_strict_mode(False)



def rows(path):
    """Steps per temporal entity, and the blueprint's view origins."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = RrdReader(path)
        steps: dict[str, list[int]] = {}
        for chunk in reader.stream().to_chunks():
            if not chunk.is_static:
                steps.setdefault(chunk.entity_path, []).extend(chunk.to_record_batch().column("step").to_pylist())
        views = set()
        for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
            batch = chunk.to_record_batch()
            if "ViewBlueprint:space_origin" in batch.schema.names:
                views.add(batch.column("ViewBlueprint:space_origin").to_pylist()[0][0])
    return steps, views


def test_a_run_records_by_default(tmp_path):
    cfg = compose_cfg("system=cartpole", *TINY)
    assert cfg.recording.enabled is True
    metrics = run(cfg, tmp_path)
    assert metrics["status"] == "ok"
    steps, views = rows(tmp_path / "recording.rrd")
    for entity in ("/world/robot/cart", "/world/robot/pole", "/world/rollouts", "/world/plan", "/world/tip_trail",
                   "/series/state", "/series/control", "/series/sampler/ess", "/series/timing/compute_ms"):
        assert steps[entity] == list(range(10)), entity
    assert {"world", "series/state", "series/control"} <= views


def test_recording_disabled_creates_no_stream(tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a Rerun stream was created with recording.enabled=false")

    monkeypatch.setattr(rerun, "RecordingStream", refuse)
    metrics = run(compose_cfg("recording.enabled=false", *TINY), tmp_path)
    assert metrics["status"] == "ok" and not (tmp_path / "recording.rrd").exists()
    assert build(compose_cfg("recording.enabled=false", *TINY)).recording is None
    with pytest.raises(AssertionError, match="stream was created"):
        run(compose_cfg(*TINY), tmp_path / "on")


def test_an_interrupted_run_keeps_its_recording(tmp_path):
    def interrupt(step, *_):
        if step == 6:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(compose_cfg("recording.send_every=4", *TINY), tmp_path, observers=[interrupt])
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "interrupted"
    steps, _ = rows(tmp_path / "recording.rrd")
    assert steps["/world/rollouts"] == list(range(7)) and steps["/series/cost/running"] == list(range(7))


@pytest.mark.parametrize(
    "override, key",
    [
        ("recording.plan=best", "recording.plan"),
        ("recording.max_points=1", "recording.max_points"),
        ("recording.send_every=0", "recording.send_every"),
        ("recording.best=-1", "recording.best"),
        ("recording.best=0 recording.random=0", "recording.best"),
        ("+recording.colour=red", "recording.colour"),
        ("cost=planar_arm_reach", "cost.name"),
        ("system=planar_arm cost.target=[1.0]", "cost.target"),
        ("system=planar_arm cost.tolerance=0", "cost.tolerance"),
        ("system=planar_arm system.home=[0.0]", "system.home"),
    ],
)
def test_recording_and_reach_values_are_refused_before_any_rollout(override, key):
    with pytest.raises(ConfigError, match=rf"^config error: .*{key}"):
        build(compose_cfg(*override.split(), *TINY))


@pytest.mark.slow
def test_planar_arm_reaches_the_target_of_its_config(tmp_path):
    cfg = compose_cfg("system=planar_arm", "progress=false", "threads=1")
    assert list(cfg.cost.target) == [0.3, 0.8] and cfg.cost.name == "reach"
    metrics = run(cfg, tmp_path)
    assert metrics["success"] is True and metrics["final_distance"] < cfg.cost.tolerance
    assert metrics["swingup_time"] is None and "reached" in metrics["summary"]
    steps, _ = rows(tmp_path / "recording.rrd")
    assert steps["/world/robot/link3"] == list(range(150)) and steps["/world/rollouts"] == list(range(150))
    moved = run(compose_cfg("system=planar_arm", "cost.target=[-0.4,0.6]", "sim.duration=1.5", "progress=false",
                            "threads=1", "recording.enabled=false"), tmp_path / "moved")
    assert moved["min_distance"] < 0.03  # another target from the command line
    assert torch.isfinite(torch.tensor(moved["final_state"])).all()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mppi", "predictive_sampling", "cem", "smooth_mppi", "log_mppi", "tsallis_mppi",
                                  "system_noise_mppi"])
def test_every_controller_runs_records_and_reports_from_the_app(tmp_path, name):
    from torch_mppi.report import main as report_main

    cfg = compose_cfg("system=cartpole", f"controller={name}", "noise=colored", "controller.interpolation=cubic",
                      *TINY)
    metrics = run(cfg, tmp_path / "run")
    assert metrics["status"] == "ok" and metrics["compiled"] is False
    steps, _ = rows(tmp_path / "run" / "recording.rrd")
    assert steps["/world/rollouts"] == list(range(10)) and steps["/series/sampler/ess"] == list(range(10))
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert saved["status"] == "ok" and "diag_ess" in __import__("numpy").load(tmp_path / "run" / "episode.npz")
    assert report_main([str(tmp_path)]) == 0
