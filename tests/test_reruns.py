"""Bit-identical reruns: the same config and seed in two fresh processes, at a fixed thread count, give
byte-identical ``episode.npz`` arrays, eager and compiled (``compute_time``, a wall clock, aside)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
from hydra_util import env

WALL_CLOCK = {"compute_time"}

# one process: the same episode eager and compiled, each into its own folder
_DRIVER = """
import json, sys
from hydra import compose, initialize_config_dir
from torch_mppi.run import CONF_DIR, run
out, overrides = sys.argv[1], json.loads(sys.argv[2])
with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
    for mode in ("false", "true"):
        cfg = compose("config", overrides=[*overrides, f"controller.compile={mode}"])
        metrics = run(cfg, f"{out}/compile_{mode}")
        print(json.dumps({"compile": mode, "compiled": metrics["compiled"]}))
"""

RUN = [
    "system=cartpole", "controller.num_samples=64", "sim.duration=0.3", "sim.seed=5", "sim.process_noise_std=0.1",
    "sim.mismatch.mode=uniform", "sim.episodes=2", "threads=1", "progress=false", "recording.enabled=false",
]  # fmt: skip


def test_two_processes_give_byte_identical_episodes(tmp_path):
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _DRIVER, str(tmp_path / name), json.dumps(RUN)], stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, env=env(compile=True),
        )
        for name in ("a", "b")
    ]  # two at once: the compiling of one overlaps the other's
    for proc in procs:
        stdout, stderr = proc.communicate(timeout=400)
        assert proc.returncode == 0, stderr
        ran = [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]
        assert [r["compiled"] for r in ran] == [False, True]  # the compiled run did compile
    for mode in ("false", "true"):
        with np.load(tmp_path / "a" / f"compile_{mode}" / "episode.npz") as a:
            with np.load(tmp_path / "b" / f"compile_{mode}" / "episode.npz") as b:
                assert set(a.files) == set(b.files) and {"states", "commands", "applied", "diag_ess"} <= set(a.files)
                assert a["states"].shape == (2, 31, 4)
                for key in set(a.files) - WALL_CLOCK:
                    assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
                    assert a[key].tobytes() == b[key].tobytes(), (mode, key)
    # and the two modes are different computations (same numbers drawn, float rounding apart)
    with np.load(tmp_path / "a" / "compile_false" / "episode.npz") as e, np.load(
        tmp_path / "a" / "compile_true" / "episode.npz"
    ) as c:
        np.testing.assert_allclose(c["states"], e["states"], rtol=1e-3, atol=1e-3)
