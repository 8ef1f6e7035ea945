"""torch_mppi/_imports.py: the package loads without the cyclic collector, which a program that imports it gets
back as it was (nothing frozen); only the app's own process freezes what it loaded."""

from __future__ import annotations

import gc
import subprocess
import sys

import pytest
from hydra_util import REPO, env

from torch_mppi import _imports
from torch_mppi._imports import app_process, without_collections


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
    monkeypatch.setattr(_imports, "app_process", lambda: True)
    before = gc.get_freeze_count()
    try:
        with without_collections():
            loaded = [[i] for i in range(1000)]  # noqa: F841 - objects the block made
        assert gc.get_freeze_count() >= before + 1000 and gc.isenabled()
    finally:
        gc.unfreeze()
