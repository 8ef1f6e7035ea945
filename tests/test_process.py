"""torch_mppi/_process.py: the package loads without the cyclic collector, which a program that imports it gets
back as it was (nothing frozen); only the app's own process freezes what it loaded; the kept memory is not
faulted in again."""

from __future__ import annotations

import gc
import platform
import subprocess
import sys

import pytest
from hydra_util import REPO, env

from torch_mppi import _process
from torch_mppi._process import app_process, without_collections


def _python(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env(), capture_output=True, text=True,
                          timeout=120, check=True)  # fmt: skip
    return done.stdout.strip()


def test_importing_the_package_leaves_the_collector_as_it_was():
    on = _python("import gc, torch_mppi.run; print(gc.isenabled(), gc.get_freeze_count())")
    assert on == "True 0"  # collecting again, and nothing of the program's frozen
    off = _python("import gc; gc.disable(); import torch_mppi.run; print(gc.isenabled(), gc.get_freeze_count())")
    assert off == "False 0"  # a program that turned it off keeps it off


def test_the_block_pauses_collections_and_restores_them_on_an_error():
    assert gc.isenabled()
    with pytest.raises(RuntimeError), without_collections():
        assert not gc.isenabled()
        raise RuntimeError("an import failed")
    assert gc.isenabled()


@pytest.mark.parametrize(("orig_argv", "argv0", "expected"), [
    (["python", "-m", "torch_mppi.run", "system=acrobot"], "-m", True),
    (["python", "-X", "importtime", "-m", "torch_mppi.run"], "-m", True),
    (["/venv/bin/python", "/venv/bin/torch-mppi", "system=cartpole"], "/venv/bin/torch-mppi", True),
    (["python", "-m", "pytest", "tests"], "-m", False),
    (["python", "-c", "import torch_mppi"], "-c", False),
    (["python", "script.py", "-m", "torch_mppi.runner"], "script.py", False),
])  # fmt: skip
def test_the_app_process_is_recognised_from_the_command_line(monkeypatch, orig_argv, argv0, expected):
    monkeypatch.setattr(sys, "orig_argv", orig_argv, raising=False)
    monkeypatch.setattr(sys, "argv", [argv0])
    assert app_process() is expected


def test_the_app_process_freezes_what_it_loaded(monkeypatch):
    monkeypatch.setattr(_process, "app_process", lambda: True)
    before = gc.get_freeze_count()
    try:
        with without_collections():
            loaded = [[i] for i in range(1000)]  # noqa: F841 - objects the block made
        assert gc.get_freeze_count() >= before + 1000 and gc.isenabled()
    finally:
        gc.unfreeze()


@pytest.mark.cli
def test_a_complete_run_ends_with_every_output_written(tmp_path):
    """A complete run: status 0, the summary line reaches a pipe, run.log has the run's last record, the
    recording has its footer (Rerun warns when reading a file without one) and every step."""
    import json
    import warnings

    from rerun.chunk import RrdReader

    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "torch_mppi.run", "system=cartpole", "controller.num_samples=16", "sim.duration=0.2",
         "progress=false", f"hydra.run.dir={out}"],
        cwd=REPO, env=env(), capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    summary = json.loads((out / "metrics.json").read_text())["summary"]
    assert done.stdout.strip().endswith(f"{summary} -> {out}")
    assert summary in (out / "run.log").read_text()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        chunks = RrdReader(out / "recording.rrd").stream().to_chunks()
    assert not [w for w in caught if "footer" in str(w.message).lower()]
    rows = sum(c.to_record_batch().num_rows for c in chunks if c.entity_path == "/series/state" and not c.is_static)
    assert rows == 20


@pytest.mark.cli
def test_a_refused_value_still_exits_with_its_own_status(tmp_path):
    done = subprocess.run([sys.executable, "-m", "torch_mppi.run", "controller.num_samples=0",
                           f"hydra.run.dir={tmp_path / 'run'}"], cwd=REPO, env=env(), capture_output=True,
                          text=True, timeout=300)  # fmt: skip
    assert done.returncode == 2 and "controller.num_samples=0" in done.stderr


_FAULTS = """
import resource, sys
import torch
from torch_mppi import _process
torch.set_num_threads(1)  # (a parallel fill faults pages of its own, kept or not)
if sys.argv[1] == "kept":
    assert _process.keep_freed_memory()
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(3):  # 64 MiB, a few times before counting (the heap grows to hold it)
    torch.empty(16 << 20).fill_(1.0)
before = faults()
for _ in range(5):
    torch.empty(16 << 20).fill_(1.0)
print(faults() - before)
"""


@pytest.mark.cli
@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's allocator only")
def test_the_kept_memory_is_not_faulted_in_again():
    def faults(mode: str) -> int:
        done = subprocess.run([sys.executable, "-c", _FAULTS, mode], cwd=REPO, env=env(), capture_output=True,
                              text=True, timeout=120, check=True)
        return int(done.stdout.strip())

    assert faults("default") > 5 * 16384 // 2  # glibc maps a buffer that large afresh each time: a fault per page
    assert faults("kept") < 1000  # from the heap, which keeps what was freed
