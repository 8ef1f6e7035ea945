"""TorchInductor's private hooks: applied only on the torch releases of their table, undone when compiling
raises, and compiling from two threads at once gives each thread its own numbers."""

import threading
import time

import pytest
import torch
import torch._inductor
import torch._inductor.config as inductor_config
from test_compiled import controller, run
from torch._inductor.dtype_propagation import DtypePropagationOpsHandler
from torch._inductor.output_code import CompiledFxGraph

import torch_mppi.compiled as compiled
import torch_mppi.inductor as inductor
from torch_mppi import CEM, GaussianNoise, swingup_cost
from torch_mppi.systems import Acrobot, CartPole, Pendulum

F64, F32 = torch.float64, torch.float32


def assert_same(a, b, rtol, atol):
    """Equal commands: each command's control, plan and sampled costs."""
    for ra, rb in zip(a, b, strict=True):
        for x, y in zip(ra[:3], rb[:3]):
            torch.testing.assert_close(x, y, rtol=rtol, atol=atol)


def originals():
    """What the hooks patch while compiling, as it is now."""
    return (DtypePropagationOpsHandler.__dict__.get("__init__"), CompiledFxGraph.__dict__.get("__call__"),
            inductor_config.get_config_copy())


def test_the_table_names_the_hooks_and_the_releases_they_apply_on():
    assert inductor.hooks_enabled("2.13") == frozenset(inductor.TESTED_ON)
    assert inductor.hooks_enabled("2.99") == frozenset()
    assert inductor.hooks_enabled() == inductor.hooks_enabled(inductor.TORCH_VERSION)
    assert set(inductor.INDUCTOR_OPTIONS) - set(inductor.TESTED_ON) == {"compile_threads"}
    for bad in ("2", "2.13.0", 2.13):
        with pytest.raises(ValueError, match=r"^version=.* is not accepted: a torch release as major.minor"):
            inductor.hooks_enabled(bad)


@pytest.mark.compile
def test_on_an_untested_release_commands_compile_plainly_and_give_the_eager_numbers(monkeypatch):
    """Pretending torch 2.99: no hook applies (nothing is patched, TorchInductor's own options, torch.sin in the
    graphs), and the command is still compiled, with the eager numbers."""
    monkeypatch.setattr(inductor, "TORCH_VERSION", "2.99")
    monkeypatch.setattr(inductor, "register_lowering", lambda: pytest.fail("the lowerings were registered"))
    monkeypatch.setattr(compiled, "_warned", set())
    init, call, config = originals()
    real = torch._inductor.compile
    seen = []

    def compile_unpatched(graph, inputs):
        assert DtypePropagationOpsHandler.__dict__["__init__"] is init
        now = inductor_config.get_config_copy()
        changed = {k for k in config if now[k] != config[k]}
        assert changed <= {"compile_threads"}, changed  # only the option of long standing
        assert not [n for n in graph.graph.nodes if "torch_mppi" in str(n.target)]  # no fused operators
        seen.append(graph)
        graph_call = real(graph, inputs)

        def unwatched(*args):
            assert CompiledFxGraph.__dict__["__call__"] is call  # direct_call does not watch the first call
            return graph_call(*args)

        return unwatched

    monkeypatch.setattr(torch._inductor, "compile", compile_unpatched)
    settings = dict(integrator="euler", horizon=10, dt=0.02, control_dt=0.02)
    x = torch.tensor([0.2, 0.0, -0.1, 0.3], dtype=F32)
    _, eager = controller(Acrobot, F32, False, **settings)
    _, fast = controller(Acrobot, F32, True, **settings)
    a, b = run(eager, x), run(fast, x)
    assert seen and fast.compiled and not fast.engine.failed and not compiled._warned
    assert not any(hasattr(g, "wrapped") for g in fast.engine._graphs.values())  # AOTAutograd's wrappers kept
    assert_same(a, b, rtol=1e-3, atol=1e-3)
    assert originals()[0] is init


@pytest.mark.parametrize("where", ["compiler", "first call"])
def test_every_patch_is_undone_when_compiling_raises(monkeypatch, where):
    before = originals()
    applied = []

    def broken(graph, inputs):
        applied.append(originals())
        if where == "compiler":
            raise RuntimeError("the compiler broke")

        def fail(*args):
            applied.append(originals())
            raise RuntimeError("the compiled graph broke")

        return fail

    monkeypatch.setattr(torch._inductor, "compile", broken)
    with pytest.raises(RuntimeError, match="broke"):
        inductor.compile_graph(lambda t: (t * 2.0 + 1.0,), [torch.ones(8)])
    after = originals()
    for i, name in enumerate(("DtypePropagationOpsHandler.__init__", "CompiledFxGraph.__call__")):
        assert after[i] is before[i], name
    assert after[2] == before[2]  # the inductor config
    # the patches were in place while compiling (this torch is in the table) ...
    assert applied[0][0] is not before[0] and applied[0][2] != before[2]
    if where == "first call":
        assert applied[1][1] is not before[1]  # ... and direct_call's watch while the graph was first called
    # ... and the lock is free again: another thread can compile
    got = []
    thread = threading.Thread(target=lambda: got.append(inductor._LOCK.acquire(timeout=5) and inductor._LOCK.release()))
    thread.start()
    thread.join()
    assert got == [None]


@pytest.mark.compile
def test_two_threads_compiling_at_once_each_get_the_eager_numbers(monkeypatch):
    """Two controllers (float64 cart-pole MPPI, float32 pendulum CEM with Euler) compile and run in two
    threads while a third runs eager commands: one compile at a time, every thread's numbers its own."""
    monkeypatch.setattr(compiled, "_warned", set())
    real = torch._inductor.compile
    active, most, threads = [0], [0], set()

    def counted(graph, inputs):
        active[0] += 1
        most[0] = max(most[0], active[0])
        threads.add(threading.get_ident())
        time.sleep(0.02)  # a wider window for another thread to come in
        try:
            return real(graph, inputs)
        finally:
            active[0] -= 1

    monkeypatch.setattr(torch._inductor, "compile", counted)

    def cem(compile):
        model = Pendulum(dtype=F32)
        return CEM(model, swingup_cost(model), GaussianNoise(1, std=2.0, dtype=F32), num_samples=32, horizon=6,
                   dt=0.05, control_dt=0.05, integrator="euler", seed=3, iterations=2, compile=compile)

    cases = {
        "mppi": (lambda c: controller(CartPole, F64, c, integrator="euler")[1],
                 torch.tensor([0.1, 0.0, 0.4, 0.2], dtype=F64), 1e-9),
        "cem": (cem, torch.tensor([0.3, -0.2], dtype=F32), 1e-3),
    }
    eager = {name: run(make(False), x) for name, (make, x, _) in cases.items()}
    results, errors, done = {}, [], threading.Event()

    def compiled_run(name):
        try:
            make, x, _ = cases[name]
            ctrl = make(True)
            results[name] = (ctrl, run(ctrl, x))
        except Exception as exc:  # noqa: BLE001 - reported by the main thread
            errors.append(exc)

    def eager_runs():
        try:
            make, x, _ = cases["mppi"]
            while not done.is_set():
                assert_same(run(make(False), x), eager["mppi"], rtol=0, atol=0)
                results["eager runs"] = results.get("eager runs", 0) + 1
                time.sleep(0.1)  # (leaves the two cores mostly to the compiling threads)
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    workers = [threading.Thread(target=compiled_run, args=(name,)) for name in cases]
    side = threading.Thread(target=eager_runs)
    side.start()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    done.set()
    side.join()
    assert not errors, errors
    assert most[0] == 1 and len(threads) == 2  # both threads compiled, never two at once
    assert results["eager runs"] >= 1 and not compiled._warned
    for name, (_, _, tol) in cases.items():
        ctrl, got = results[name]
        assert ctrl.compiled and not ctrl.engine.failed
        assert_same(got, eager[name], rtol=tol, atol=tol)
