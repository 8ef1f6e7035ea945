"""What each piece of machinery earns: the benchmark's command and the default app command with it switched off.

    python experiments/rent.py [--rounds 2] [--pieces fastmath direct_call ...]

For each piece (``TORCH_MPPI_OFF=NAME``, see :mod:`torch_mppi._process`: the private TorchInductor hooks of
``torch_mppi.inductor.TESTED_ON``, the compile cache, and the app's start-up measures ``gc_pause``, ``allocator``
and ``fast_exit``) and for nothing switched off, in alternating order, each round runs in fresh processes:

- **bench**: the benchmark's acrobot command (float32, T = 100, Euler, K = 4096, two threads, as
  ``experiments/ab_versions.py``), compiled, 300 commands timed after the first (``experiments/ab_torch.py``'s
  child); the 25th percentile;
- **app, cold**: ``python -m torch_mppi.run system=acrobot progress=false``'s wall time with empty caches
  (TorchInductor's and the compile cache: a fresh folder for each round and piece), the first run of a
  configuration (``experiments/startup.py``'s measurement);
- **app, warm**: the same command again on the caches the cold run filled.

Printed: per piece, the three times as ratios to nothing switched off (above 1: the piece earns that much).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))
sys.path.insert(0, str(ROOT))

from startup import run_once  # noqa: E402

from torch_mppi.inductor import TESTED_ON  # noqa: E402

PIECES = [*TESTED_ON, "gc_pause", "allocator", "fast_exit"]


def bench(env: dict[str, str], samples: int) -> float:
    command = [sys.executable, str(ROOT / "experiments" / "ab_torch.py"), "--python", sys.executable, "--child",
               "--samples", str(samples), "--commands", "300"]
    proc = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    times = json.loads(proc.stdout.strip().splitlines()[-1])["rows"][str(samples)]["ms"]
    return sorted(times)[len(times) // 4]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--samples", type=int, default=4096)
    parser.add_argument("--pieces", nargs="+", default=PIECES, choices=PIECES)
    args = parser.parse_args()
    cases = ["", *args.pieces]
    kinds = ("bench", "cold", "warm")
    found: dict[str, dict[str, list[float]]] = {c: {k: [] for k in kinds} for c in cases}
    with tempfile.TemporaryDirectory(prefix="rent-") as tmp:
        for r in range(args.rounds):
            for case in cases:
                name = case or "none"
                env = {**os.environ, "TORCH_MPPI_OFF": case, "TORCH_MPPI_CACHE_DIR": str(Path(tmp) / "cache"),
                       "TORCHINDUCTOR_CACHE_DIR": str(Path(tmp) / "inductor")}
                found[case]["bench"].append(bench(env, args.samples))
                fresh = {**env, "TORCH_MPPI_CACHE_DIR": str(Path(tmp) / f"cache-{r}-{name}"),
                         "TORCHINDUCTOR_CACHE_DIR": str(Path(tmp) / f"inductor-{r}-{name}")}
                found[case]["cold"].append(run_once([], fresh, Path(tmp) / f"cold{r}-{name}")["wall"])
                found[case]["warm"].append(run_once([], fresh, Path(tmp) / f"warm{r}-{name}")["wall"])
                print(f"[{r + 1}/{args.rounds}] off={name:40s} bench {found[case]['bench'][-1]:.3f} ms  "
                      f"app cold {found[case]['cold'][-1]:.2f} s  warm {found[case]['warm'][-1]:.2f} s", flush=True)
    base = {k: statistics.median(v) for k, v in found[""].items()}
    print()
    print(f"K = {args.samples}; medians of {args.rounds} rounds; torch {__import__('torch').__version__}")
    print()
    print("| switched off | bench command, ms | ratio | app, cold, s | ratio | app, warm, s | ratio |")
    print("|---|---|---|---|---|---|---|")
    for case in cases:
        m = {k: statistics.median(found[case][k]) for k in kinds}
        print(f"| {case or 'nothing'} | {m['bench']:.3f} | {m['bench'] / base['bench']:.2f} | {m['cold']:.1f} | "
              f"{m['cold'] / base['cold']:.2f} | {m['warm']:.2f} | {m['warm'] / base['warm']:.2f} |")


if __name__ == "__main__":
    main()
