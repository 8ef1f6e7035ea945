"""Size and time cost of a run's Rerun recording (docs/recordings.md quotes them).

Runs the same closed loop twice, alternating, ``--repeats`` times each: without recording (``keep_states=False``,
no recorder) and with it (``keep_states=True`` and a :class:`torch_mppi.recording.Recorder` streaming to
``--out``/recording.rrd). Reports the wall time of both, the time spent inside the recorder's calls, the CPU
time of the process and of its threads besides the main one (rerun encodes and writes in its own threads),
and the size of the file. On a shared machine wall times move with the load: the CPU times and the time
inside the recorder are the steadier measures. The default is the default 10 s acrobot run (1000 steps,
K = 1024, a 10-knot horizon).

    python experiments/recording_overhead.py                       # acrobot, 10 s, K = 1024
    python experiments/recording_overhead.py --duration 2 --repeats 3
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import torch

from torch_mppi import MPPI, GaussianNoise, mismatched, simulate, swingup_cost
from torch_mppi.recording import Recorder
from torch_mppi.systems import Acrobot, CartPole

SETTINGS = {
    "acrobot": dict(make=lambda: Acrobot(u_max=20.0), std=3.0, state=None),
    "cartpole": dict(make=lambda: CartPole(u_max=50.0), std=20.0, state=[1.0, 0.0, 0.0, 0.0]),
}


def one_run(args, record: bool, out: Path) -> dict:
    s = SETTINGS[args.system]
    model = s["make"]()
    ctrl = MPPI(model, swingup_cost(model, state=s["state"]), GaussianNoise(model.nu, std=s["std"]),
                num_samples=args.samples, horizon=10, dt=0.05, control_dt=0.01, lambda_=0.1,
                temperature="relative", information_cost=False, keep_states=record, seed=args.seed)
    plant = mismatched(model, 0.1)
    inside = [0.0]
    observers = []
    recorder = None
    if record:
        recorder = Recorder(model, out / "recording.rrd")

        def timed(*a):
            t = time.perf_counter()
            recorder(*a)
            inside[0] += time.perf_counter() - t

        observers = [timed]
    start, cpu0, main0 = time.perf_counter(), time.process_time(), time.thread_time()
    episode = simulate(ctrl, plant, model.hanging(), args.duration, control_noise_std=1.0, seed=args.seed,
                       observers=observers)
    if recorder is not None:
        t = time.perf_counter()
        recorder.close()
        inside[0] += time.perf_counter() - t
    wall = time.perf_counter() - start
    cpu, main_cpu = time.process_time() - cpu0, time.thread_time() - main0
    result = {"wall_s": wall, "steps": episode.commands.shape[-2], "compute_s": float(episode.compute_time.sum()),
              "cpu_s": cpu, "other_threads_cpu_s": cpu - main_cpu}
    if record:
        result |= {"recorder_s": inside[0], "size_mb": (out / "recording.rrd").stat().st_size / 1e6}
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--system", choices=sorted(SETTINGS), default="acrobot")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--samples", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="folder for recording.rrd (default: a temporary folder)")
    ap.add_argument("--json", default=None, help="write the measurements here")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    out = Path(args.out or tempfile.mkdtemp(prefix="recording_overhead_"))
    plain, recorded = [], []
    for _ in range(args.repeats):
        plain.append(one_run(args, False, out))
        recorded.append(one_run(args, True, out))
    wall0 = statistics.median(r["wall_s"] for r in plain)
    wall1 = statistics.median(r["wall_s"] for r in recorded)
    inside = statistics.median(r["recorder_s"] for r in recorded)
    cpu0 = statistics.median(r["cpu_s"] for r in plain)
    cpu1 = statistics.median(r["cpu_s"] for r in recorded)
    bg0 = statistics.median(r["other_threads_cpu_s"] for r in plain)
    bg1 = statistics.median(r["other_threads_cpu_s"] for r in recorded)
    comp0 = statistics.median(r["compute_s"] for r in plain)
    comp1 = statistics.median(r["compute_s"] for r in recorded)
    steps = plain[0]["steps"]
    print(f"{args.system}, {steps} steps, K={args.samples}, {args.threads} torch thread(s), {args.repeats} repeat(s):")
    print(f"  without recording: {wall0:.1f} s ({1e3 * wall0 / steps:.1f} ms per step)")
    print(f"  with recording:    {wall1:.1f} s ({1e3 * wall1 / steps:.1f} ms per step), "
          f"overhead {100 * (wall1 - wall0) / wall0:+.1f}% of the run")
    print(f"  inside the recorder: {inside:.2f} s ({1e3 * inside / steps:.2f} ms per step), "
          f"{100 * inside / wall1:.1f}% of the recorded run")
    print(f"  controller compute: {comp0:.1f} s without, {comp1:.1f} s with recording (the same work: a change is "
          f"the machine's load)")
    print(f"  process CPU: {cpu0:.1f} s without, {cpu1:.1f} s with recording ({100 * (cpu1 - cpu0) / cpu0:+.1f}%); "
          f"threads besides the main one: {bg0:.2f} s without, {bg1:.2f} s with (rerun's encoder and writer)")
    print(f"  recording.rrd: {recorded[-1]['size_mb']:.1f} MB ({out / 'recording.rrd'})")
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "plain": plain, "recorded": recorded}, indent=1))


if __name__ == "__main__":
    main()
