"""Tuning through Hydra's Optuna sweeper (conf/tune/): the objective ranks success before time, a study is kept
in SQLite in the sweep folder and resumes there, and each trial's value is its job's objective."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from hydra_util import env

from torch_mppi.metrics import tuning_objective

optuna = pytest.importorskip("optuna", reason="the tune extra: pip install -e '.[tune]'")


def test_one_more_success_outranks_any_swingup_time():
    def job(successes, t, episodes=20):
        return {"success": successes / episodes, "swingup_time": t, "episodes": episodes, "duration": 10.0}

    assert tuning_objective(job(19, 9.9)) > tuning_objective(job(18, 0.1))
    assert tuning_objective(job(19, 2.0)) > tuning_objective(job(19, 3.0))
    assert tuning_objective(job(0, float("nan"))) == pytest.approx(-0.8 / 20)
    assert tuning_objective(job(20, 0.0)) == 1.0
    assert tuning_objective(job(3, 5.0, episodes=40)) > tuning_objective(job(2, 0.0, episodes=40))


def test_a_vehicle_task_is_ranked_by_its_own_time_then_by_its_progress():
    def flight(successes, finish, passed, episodes=10, gates=4):
        return {"success": successes / episodes, "swingup_time": None, "finish_time": finish,  # as a flight's metrics
                "frame_episodes": 0, "progress": passed / gates, "episodes": episodes, "duration": 10.0}

    assert tuning_objective(flight(5, 6.0, 3)) > tuning_objective(flight(5, 8.0, 3))  # the finish time counts
    assert tuning_objective(flight(5, 8.0, 3)) == pytest.approx(0.5 - 0.08 * 0.8 - 0.01 * 0.25)
    assert tuning_objective(flight(0, None, 2)) > tuning_objective(flight(0, None, 1))  # further, none through
    assert tuning_objective(flight(1, 9.9, 0.4)) > tuning_objective(flight(0, None, 3.9))  # a success outranks
    lap = {"success": 1.0, "lap_time": 5.0, "violation_episodes": 0, "episodes": 4, "duration": 10.0}
    assert tuning_objective(lap) == pytest.approx(1.0 - 0.2 * 0.5)


@pytest.mark.slow
@pytest.mark.cli
def test_a_study_lives_in_the_sweep_folder_and_resumes(tmp_path):
    sweep = tmp_path / "study"
    tiny = ["controller.num_samples=16", "controller.compile=false", "sim.duration=0.2", "sim.episodes=2",
            "threads=1", f"hydra.sweep.dir={sweep}"]

    def trials(n):
        proc = subprocess.run([sys.executable, "-m", "torch_mppi.run", "-m", "+tune=mppi_acrobot",
                               f"hydra.sweeper.n_trials={n}", *tiny], capture_output=True, text=True, env=env(),
                              cwd=tmp_path, timeout=600)  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-3000:]
        return optuna.load_study(study_name="mppi_acrobot", storage=f"sqlite:///{sweep}/optuna.db")

    study = trials(2)
    assert [t.state.name for t in study.trials] == ["COMPLETE", "COMPLETE"]
    for t in study.trials:  # the value the sweeper got is the objective of that job's metrics.json
        metrics = json.loads((sweep / str(t.number) / "metrics.json").read_text())
        assert t.value == pytest.approx(tuning_objective(metrics))
        assert {"controller.lambda_", "noise.std", "controller.horizon", "controller.dt"} <= set(t.params)
    assert len(trials(1).trials) == 3  # the same folder: the study goes on
