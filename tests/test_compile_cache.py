"""The persistent compile cache: a later controller (or process) of the same configuration loads the compiled
graphs, another configuration compiles its own, and a damaged entry is compiled again."""

import json
import subprocess
import sys
import warnings

import pytest
import torch

import torch_mppi.compiled as compiled
from torch_mppi import MPPI, GaussianNoise, capture, compile_cache, swingup_cost
from torch_mppi.systems import Acrobot

F32 = torch.float32


def controller(compile=True, energy=1.0, **kwargs):
    model = Acrobot(dtype=F32)
    settings = dict(num_samples=32, horizon=4, dt=0.05, control_dt=0.01, integrator="rk4", seed=7)
    settings.update(kwargs)
    return MPPI(model, swingup_cost(model, energy=energy), GaussianNoise(1, std=3.0, dtype=F32), compile=compile,
                **settings)


def commands(ctrl, n=3):
    x = ctrl.model.hanging() + 0.1
    out = []
    for _ in range(n):
        u, info = ctrl.command(x)
        out.append((u.clone(), ctrl.plan.clone(), ctrl.last_samples.cost.clone(), info.kept_plan.clone()))
        x = x + 0.01 * ctrl.model.dynamics(x, u)
    return out


def same(a, b, **tolerance):
    for xs, ys in zip(a, b):
        for x, y in zip(xs, ys):
            torch.testing.assert_close(x, y, **tolerance)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(compile_cache.CACHE_ENV, str(tmp_path / "cache"))
    for k in compile_cache.stats:
        monkeypatch.setitem(compile_cache.stats, k, 0)
    monkeypatch.setattr(compile_cache, "_memory", type(compile_cache._memory)())  # this process's graphs: none yet
    return tmp_path / "cache"


def entries(root):
    return sorted(p for p in root.glob("compiled-v*/*/*") if p.is_dir())


def test_the_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(compile_cache.CACHE_ENV, str(tmp_path / "mine"))
    assert compile_cache.cache_root() == tmp_path / "mine"
    for off in ("off", "0", ""):
        monkeypatch.setenv(compile_cache.CACHE_ENV, off)
        assert compile_cache.cache_root() is None
    monkeypatch.delenv(compile_cache.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compile_cache.cache_root() == tmp_path / "xdg" / "torch_mppi"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert compile_cache.cache_root() == tmp_path / "home" / ".cache" / "torch_mppi"


def test_the_fingerprint_is_the_value_of_every_setting():
    """Two controllers built alike share the fingerprint; a cost weight, K, the horizon or the model's dtype
    changes it; what a controller remembers while it runs (its plan, a memo of the model) does not."""
    a, b = controller(False), controller(False)
    fp = capture.fingerprint(a)
    assert capture.fingerprint(b) == fp
    assert capture.fingerprint(controller(False, energy=2.0)) != fp
    assert capture.fingerprint(controller(False, num_samples=64)) != fp
    assert capture.fingerprint(controller(False, horizon=5)) != fp
    assert capture.fingerprint(controller(False, keep_states=True)) != fp
    commands(b, 1)  # a plan, a generator drawn from, the model's per-state memo
    assert capture.fingerprint(b) == fp
    b.lambda_ = b.lambda_ * 2
    assert capture.fingerprint(b) != fp
    model64 = Acrobot(dtype=torch.float64)
    other = MPPI(model64, swingup_cost(model64), GaussianNoise(1, std=3.0, dtype=torch.float64), num_samples=32,
                 horizon=4, dt=0.05, control_dt=0.01, seed=7)
    assert capture.fingerprint(other) != fp


def test_the_graph_key_covers_the_inputs_and_the_threads():
    x = torch.zeros(4, 32)
    key = compile_cache.graph_key("fp", "sample", [x])
    assert compile_cache.graph_key("fp", "sample", [x.clone()]) == key
    assert compile_cache.graph_key("fp", "sample", [torch.zeros(4, 33)]) != key
    assert compile_cache.graph_key("fp", "sample", [x.double()]) != key
    assert compile_cache.graph_key("fp", "finish", [x]) != key
    assert compile_cache.graph_key("fp2", "sample", [x]) != key
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1 if threads != 1 else 2)
        assert compile_cache.graph_key("fp", "sample", [x]) != key  # the kernels' OpenMP thread count is code
    finally:
        torch.set_num_threads(threads)


def test_an_unreadable_object_is_not_cached():
    import threading

    with pytest.raises(capture.Unkeyable):
        capture.fingerprint({"lock": threading.Lock()})


def test_functions_are_keyed_by_their_code_and_what_they_hold():
    import numpy as np

    def make(weight, table):
        return lambda x: weight * x + table.sum()

    fp = capture.fingerprint(make(2.0, np.ones(3)))
    assert capture.fingerprint(make(2.0, np.ones(3))) == fp
    assert capture.fingerprint(make(3.0, np.ones(3))) != fp
    assert capture.fingerprint(make(2.0, np.zeros(3))) != fp
    assert capture.fingerprint(lambda x: 2.0 * x) != capture.fingerprint(lambda x: 3.0 * x)


@pytest.mark.compile
def test_a_second_controller_loads_the_graphs_and_another_setting_compiles(cache, monkeypatch):
    first = commands(controller())
    assert compile_cache.stats["stored"] == 3 and compile_cache.stats["hits"] == 0  # sample, one chunk, finish
    assert len(entries(cache)) == 3
    eager = commands(controller(compile=False))
    same(first, eager, rtol=1e-4, atol=1e-4)

    def no_compiling(*args, **kwargs):
        raise AssertionError("compiled instead of loaded")

    with monkeypatch.context() as m:
        m.setattr(compiled, "compile_graph", no_compiling)
        again = controller()
        second = commands(again)  # this process's graphs, shared
        assert again.compiled and compile_cache.stats["shared"] == 3 and compile_cache.stats["hits"] == 0
        compile_cache._memory.clear()  # as in a new process: from the cache's files
        loaded = controller()
        third = commands(loaded)
        assert loaded.compiled and compile_cache.stats["hits"] == 3
    same(second, first, rtol=0, atol=0)  # the very same kernels
    same(third, first, rtol=0, atol=0)

    calls = []
    real = compiled.compile_graph
    monkeypatch.setattr(compiled, "compile_graph", lambda *a, **k: calls.append(1) or real(*a, **k))
    other = commands(controller(energy=2.0))  # a cost weight is a literal of the generated code
    assert len(calls) == 3 and len(entries(cache)) == 6
    same(other, commands(controller(compile=False, energy=2.0)), rtol=1e-4, atol=1e-4)
    with pytest.raises(AssertionError):
        same(other, first, rtol=1e-4, atol=1e-4)


@pytest.mark.compile
def test_a_damaged_entry_is_removed_with_a_warning_and_compiled_again(cache, monkeypatch):
    first = commands(controller())
    found = entries(cache)
    assert len(found) == 3
    (found[0] / "kernel0.so").unlink()  # (a new file: this process has the old one mapped)
    (found[0] / "kernel0.so").write_bytes(b"not a library")  # damaged
    (found[1] / "meta.json").unlink()  # incomplete
    (found[2] / "wrapper.py").write_text("raise RuntimeError\n")  # another wrapper
    calls = []
    real = compiled.compile_graph
    monkeypatch.setattr(compiled, "compile_graph", lambda *a, **k: calls.append(1) or real(*a, **k))
    compile_cache._memory.clear()  # as in a new process
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = controller()
        second = commands(again)
    messages = [str(w.message) for w in caught if "compile cache entry" in str(w.message)]
    assert len(messages) == 3, messages
    assert again.compiled and len(calls) == 3
    same(second, first, rtol=0, atol=0)
    assert len(entries(cache)) == 3 and all((p / "meta.json").is_file() for p in entries(cache))  # stored again
    meta = json.loads((entries(cache)[0] / "meta.json").read_text())
    assert meta["torch"] == torch.__version__ and meta["files"]


@pytest.mark.compile
@pytest.mark.cli
def test_a_second_process_loads_the_compiled_command_and_another_configuration_compiles(tmp_path):
    """The app twice with the same configuration: the second loads every graph (the command's and the plant
    step's) from the cache, in well under the time compiling takes, and gives the same episode; a cost weight
    changed: compiled again."""
    from hydra_util import env

    e = env(compile=True)
    e["TORCH_MPPI_CACHE_DIR"] = str(tmp_path / "cache")
    base = ["system=cartpole", "controller.num_samples=32", "controller.horizon=5", "sim.duration=0.2",
            "progress=false", "recording.enabled=false", "threads=1"]

    def app(name, *extra):
        command = [sys.executable, "-m", "torch_mppi.run", *base, *extra, f"hydra.run.dir={tmp_path / name}"]
        proc = subprocess.run(command, capture_output=True, text=True, env=e, cwd=tmp_path, timeout=400)
        assert proc.returncode == 0, proc.stderr
        return json.loads((tmp_path / name / "metrics.json").read_text())

    cold, warm = app("cold"), app("warm")
    assert cold["compiled"] and warm["compiled"]
    assert cold["compile_cache"]["stored"] == 4 and cold["compile_cache"]["hits"] == 0
    assert warm["compile_cache"]["hits"] == 4 and warm["compile_cache"]["misses"] == 0
    assert warm["compile_seconds"] < cold["compile_seconds"] / 2  # (loading, not compiling: a ratio in one run)
    assert warm["cost"] == cold["cost"]
    other = app("other", "cost.energy=2.0")
    assert other["compile_cache"]["hits"] == 0 and other["compile_cache"]["stored"] == 4
    assert other["cost"] != cold["cost"]
