"""The compiled command under two Python environments (two torch releases), timed in alternating processes.

    python -m venv /tmp/next && /tmp/next/bin/pip install "torch==2.14.1" && /tmp/next/bin/pip install -e .
    python experiments/ab_torch.py --python .venv/bin/python --python /tmp/next/bin/python --samples 1024 4096

Two torch releases cannot share a process, so each round starts one process per environment, one after the
other: it builds the benchmark's command (acrobot, float32, T = 100 knots of 0.01 s, Euler, K samples, two
threads, as ``experiments/ab_versions.py``), compiles it (the time is printed apart), and times ``--commands``
commands. The table gives, per environment, the 25th percentile and the median over every round, and the ratio
of the 25th percentiles to the first environment's. The persistent compile cache is off in the children
(``TORCH_MPPI_CACHE_DIR=off``): both environments compile, with the hooks their release is tested with.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def child(samples: list[int], commands: int, threads: int) -> None:
    """Build, compile and time the command for each K; print one JSON line."""
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "experiments"))
    import torch
    from benchmark_command import acrobot_command

    import torch_mppi as tm
    from torch_mppi.inductor import TESTED_ON, hooks_enabled
    from torch_mppi.systems import Acrobot

    torch.set_num_threads(threads)
    out = {"torch": torch.__version__, "hooks": f"{len(hooks_enabled())} of {len(TESTED_ON)}", "rows": {}}
    for K in samples:
        ctrl, x = acrobot_command(tm, Acrobot, K)
        start = time.perf_counter()
        ctrl.command(x)
        first = time.perf_counter() - start
        times = []
        for _ in range(commands):
            start = time.perf_counter()
            ctrl.command(x)
            times.append((time.perf_counter() - start) * 1e3)
        out["rows"][K] = {"first_s": first, "ms": times, "compiled": ctrl.compiled}
    print(json.dumps(out))


def quantile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[int(q * (len(ordered) - 1))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--python", action="append", required=True, help="an environment's python (give two)")
    parser.add_argument("--samples", nargs="+", type=int, default=[1024, 4096])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--commands", type=int, default=300)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.samples, args.commands, args.threads)
        return
    env = {**os.environ, "TORCH_MPPI_CACHE_DIR": "off"}
    results: dict[str, list[dict]] = {p: [] for p in args.python}
    for _ in range(args.rounds):
        for python in args.python:
            command = [python, __file__, "--child", "--python", python, "--samples", *map(str, args.samples),
                       "--commands", str(args.commands), "--threads", str(args.threads)]
            proc = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT)
            if proc.returncode != 0:
                raise SystemExit(f"{python}: {proc.stderr[-2000:]}")
            results[python].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    print("| torch | hooks | K | compiled | first command, s | p25, ms | median, ms | p25 / first env's |")
    print("|---|---|---|---|---|---|---|---|")
    base: dict[int, float] = {}
    for runs in results.values():
        for K in args.samples:
            rows = [r["rows"][str(K)] for r in runs]
            times = [t for r in rows for t in r["ms"]]
            p25, median = quantile(times, 0.25), quantile(times, 0.5)
            base.setdefault(K, p25)
            first = min(r["first_s"] for r in rows)
            hooks = runs[0]["hooks"]
            print(f"| {runs[0]['torch']} | {hooks} | {K} | {all(r['compiled'] for r in rows)} | {first:.1f} | "
                  f"{p25:.3f} | {median:.3f} | {p25 / base[K]:.2f} |")


if __name__ == "__main__":
    main()
