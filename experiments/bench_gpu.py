"""The GPU tables of ``experiments/bench.py --device cuda``: one command (``gpu``) and batched episodes
(``gpu_episodes``), timed between synchronisations of the device (CUDA events); run through ``bench.py``.

- ``gpu``: this project's command eager, compiled without a CUDA graph and compiled as one CUDA graph
  (``cuda_graph=True``), and pytorch_mppi's eager command on the same GPU, for each system, dtype and K; the
  graph's latency, each variant's peak GPU memory and the targets below.
- ``gpu_episodes``: E x K batched closed-loop episodes, the plant on the same device.
"""

from __future__ import annotations

import math
import os
import statistics
import time

import torch

from experiments.bench import SYSTEMS, first_call, make_ours, make_peer, peer_module
from torch_mppi import MPPI, GaussianNoise, mismatched, simulate, swingup_cost
from torch_mppi.systems import Acrobot


class Device:
    """Timing and memory on ``device``: a CUDA GPU runs its work after the host issued it, so a time is taken
    between two synchronisations (CUDA events) and memory is the caching allocator's; on a CPU plain clocks."""

    def __init__(self, name: str) -> None:
        self.device = torch.device(name)
        self.cuda = self.device.type == "cuda"

    def sync(self) -> None:
        if self.cuda:
            torch.cuda.synchronize(self.device)

    def mean_seconds(self, fn, n: int) -> float:
        """Seconds per call of ``fn``, ``n`` calls issued one after another."""
        self.sync()
        if self.cuda:
            start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
            start.record()
            for _ in range(n):
                fn()
            end.record()
            end.synchronize()
            return start.elapsed_time(end) / 1e3 / n
        start = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - start) / n

    def latency(self, fn, n: int) -> float:
        """The median seconds of one call of ``fn`` that is waited for (``n`` of them)."""
        times = []
        for _ in range(n):
            self.sync()
            start = time.perf_counter()
            fn()
            self.sync()
            times.append(time.perf_counter() - start)
        return statistics.median(times)

    def peak_mb(self, fn) -> float:
        """Megabytes allocated at the peak of ``fn()`` above what was allocated before (NaN on a CPU)."""
        if not self.cuda:
            fn()
            return float("nan")
        self.sync()
        torch.cuda.reset_peak_memory_stats(self.device)
        base = torch.cuda.memory_allocated(self.device)
        fn()
        self.sync()
        return (torch.cuda.max_memory_allocated(self.device) - base) / 1e6

    def describe(self) -> str:
        if not self.cuda:
            return f"CPU ({os.cpu_count()} CPUs, {torch.get_num_threads()} threads)"
        try:
            import triton

            triton_version = f", triton {triton.__version__}"
        except ImportError:
            triton_version = ""
        return f"{torch.cuda.get_device_name(self.device)}, CUDA {torch.version.cuda}{triton_version}"


class Budget:
    """``--budget``: whether a row may still start (rows started after the budget are listed as skipped)."""

    def __init__(self, seconds: float | None) -> None:
        self.seconds, self.start = seconds, time.perf_counter()

    def left(self) -> bool:
        return self.seconds is None or time.perf_counter() - self.start < self.seconds


GPU_TARGETS = ((16384, 0.4), (65536, 1.0))  # acrobot float32 T = 100: graph-captured command (ms) at most
GPU_PEER_TARGET = (16384, 20.0)  # ... and at least this many times faster than pytorch_mppi's command


def gpu_table(args) -> str:
    """One command on ``--device``: this project's eager, compiled (no CUDA graph) and graph-captured command and
    pytorch_mppi's eager command, for each system, dtype and K of ``--gpu-samples``."""
    dev, pm, budget = Device(args.device), peer_module(), args.budget_clock
    header = ("| system | dtype | K | eager (ms) | compiled (ms) | graph (ms) | peer eager (ms) | graph vs compiled "
              "| graph vs eager | graph vs peer | graph latency (ms) | peak MB eager / compiled / graph / peer "
              "| first command s (compiled / graph) |")
    rows = [header, "|" + "---|" * (header.count("|") - 1)]
    measured = {}
    for name in args.systems:
        system, std = SYSTEMS[name]
        for dtype in args.gpu_dtypes:
            for K in args.gpu_samples:
                label = f"| {name} | {str(dtype).removeprefix('torch.')} | {K} |"
                if not budget.left():
                    rows.append(label + " skipped: over the time budget |")
                    print(rows[-1], flush=True)
                    continue
                model, eager = make_ours(system, std, K, args.horizon, dtype, args.integrator, False, dev.device)
                _, plain = make_ours(system, std, K, args.horizon, dtype, args.integrator, True, dev.device, False)
                _, graphed = make_ours(system, std, K, args.horizon, dtype, args.integrator, True, dev.device, True)
                x = model.hanging() + 0.1
                fns = {"eager": lambda c=eager, x=x: c.command(x), "compiled": lambda c=plain, x=x: c.command(x),
                       "graph": lambda c=graphed, x=x: c.command(x)}
                peer = None
                if pm is not None:
                    try:
                        peer = make_peer(pm, model, std, K, args.horizon, args.integrator, False)
                        peer.command(x)
                        fns["peer"] = lambda c=peer, x=x: c.command(x)
                    except Exception as exc:  # noqa: BLE001 - the row without the peer, and why
                        print(f"pytorch_mppi on {dev.device} failed: {type(exc).__name__}: {exc}", flush=True)
                first, peak, estimate = {}, {}, {}
                for v, fn in fns.items():
                    first[v] = first_call(lambda fn=fn: (fn(), dev.sync()))
                    peak[v] = dev.peak_mb(lambda fn=fn: [fn() for _ in range(2)])
                    estimate[v] = dev.mean_seconds(fn, 3)
                notes = [] if plain.compiled and graphed.compiled else ["not compiled: eager"]
                if dev.cuda and (graphed.engine.graphed is None or graphed.engine.graphed.failed):
                    notes.append("graph not captured: compiled without it")
                times: dict[str, list[float]] = {v: [] for v in fns}
                for _ in range(args.rounds):
                    for v, fn in fns.items():
                        n = max(3, min(500, int(args.gpu_seconds / max(estimate[v], 1e-6))))
                        times[v].append(dev.mean_seconds(fn, n))
                t = {v: statistics.median(ts) * 1e3 for v, ts in times.items()}
                lat = dev.latency(fns["graph"], 30) * 1e3
                pe = t.get("peer", float("nan"))
                if not notes:
                    measured[(name, str(dtype), K)] = (t["graph"], pe)
                mem = " / ".join(f"{peak.get(v, float('nan')):.0f}" for v in ("eager", "compiled", "graph", "peer"))
                note = f" ({'; '.join(notes)})" if notes else ""
                rows.append(f"{label} {t['eager']:.3f} | {t['compiled']:.3f} | {t['graph']:.3f}{note} | {pe:.3f} "
                            f"| {t['compiled'] / t['graph']:.2f}x | {t['eager'] / t['graph']:.1f}x "
                            f"| {pe / t['graph']:.1f}x | {lat:.3f} | {mem} "
                            f"| {first['compiled']:.1f} / {first['graph']:.1f} |")
                print(rows[-1], flush=True)
                del eager, plain, graphed, fns, peer
    text = "\n".join(rows)
    targets = ["| target | measured | met |", "|---|---|---|"]
    for K, ms in GPU_TARGETS:
        got = measured.get(("acrobot", "torch.float32", K))
        if got is not None:
            targets.append(f"| acrobot float32 K={K} graph-captured command <= {ms} ms | {got[0]:.3f} ms "
                           f"| {'yes' if got[0] <= ms else 'no'} |")
    K, factor = GPU_PEER_TARGET
    got = measured.get(("acrobot", "torch.float32", K))
    if got is not None and math.isfinite(got[1]):
        ratio = got[1] / got[0]
        targets.append(f"| acrobot float32 K={K} >= {factor:g}x pytorch_mppi's command | {ratio:.1f}x "
                       f"| {'yes' if ratio >= factor else 'no'} |")
    if len(targets) > 2 and dev.cuda:
        text += "\n\nTargets:\n\n" + "\n".join(targets)
    return text


def gpu_episodes_table(args) -> str:
    """E x K batched closed-loop episodes on ``--device``: the README's acrobot controller (float32) with
    ``--gpu-episode-samples`` samples for each of ``--gpu-episodes`` episodes, the plant (its masses drawn per
    episode) on the same device, compiled with and without the CUDA graph."""
    dev, budget = Device(args.device), args.budget_clock
    E, K, duration = args.gpu_episodes, args.gpu_episode_samples, args.batch_duration
    rows = ["| E x K episodes | command | simulated s per wall s | samples x model steps per s | command p50 (ms) "
            "| peak MB |", "|---|---|---|---|---|---|"]
    for graph in (True, False):
        label = f"| {E} x {K} | {'graph' if graph else 'compiled'} |"
        if not budget.left():
            rows.append(label + " skipped: over the time budget |")
            continue
        model = Acrobot(u_max=20.0, device=dev.device)
        ctrl = MPPI(model, swingup_cost(model), GaussianNoise(1, std=3.0, device=dev.device), num_samples=K,
                    horizon=10, dt=0.05, control_dt=0.01, lambda_=0.1, temperature="relative", compile=True,
                    cuda_graph=graph)
        plant = mismatched(model, 0.1, mode="uniform", batch_shape=(E,), generator=torch.Generator().manual_seed(0))
        x0 = model.hanging().expand(E, model.nx).contiguous()
        simulate(ctrl, plant, x0, duration=0.03)  # compiles (and captures) outside the timing
        holder = {}

        def episode(ctrl=ctrl, plant=plant, x0=x0, holder=holder):
            start = time.perf_counter()
            holder["episode"] = simulate(ctrl, plant, x0, duration=duration, control_noise_std=1.0)
            holder["wall"] = time.perf_counter() - start

        peak = dev.peak_mb(episode)
        wall, ep = holder["wall"], holder["episode"]
        steps = ep.commands.shape[-2]
        rate = E * K * steps * ctrl.horizon / wall  # samples x knots (one model step each) per second
        rows.append(f"{label} {E * duration / wall:.1f} | {rate:.3g} | {float(ep.compute_time.median()) * 1e3:.3f} "
                    f"| {peak:.0f} |")
        print(rows[-1], flush=True)
    return (f"Batched episodes on {dev.describe()} ({duration} s each, acrobot, float32, horizon 10, RK4):\n\n"
            + "\n".join(rows))
