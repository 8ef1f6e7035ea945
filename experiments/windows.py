"""The compiled command in windows of commands over many minutes, to see through a shared machine's load.

    python experiments/windows.py --minutes 25 --old /tmp/old     # this checkout and an old one, alternating
    python experiments/windows.py --minutes 5 --samples 4096      # this checkout alone

The setting is the benchmark's (acrobot, float32, T = 100 knots of 0.01 s, Euler, 2 threads; the controllers
of ``ab_versions.py``). Each window times ``--window`` commands of every version and K in turn and prints one
line; at the end a Markdown table gives, per version and K, the best window, the median window, how many
windows had their median under the speed target (below), and (with ``--old``) the new / old ratio of each window's
p25. On a machine whose load changes from minute to minute, the best windows say what the code can do and the
per-window ratios what a change did.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ab_versions import load, make  # noqa: E402

TARGETS_MS = {1024: 0.8, 4096: 1.5}  # the speed targets of the compiled command (docs/performance.md)


def quantiles(ts: list[float]) -> tuple[float, float, float]:
    ts = sorted(ts)
    return ts[0], ts[len(ts) // 4], ts[len(ts) // 2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--old", type=Path, help="a directory holding an old torch_mppi/ to time alongside")
    parser.add_argument("--new", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument("--samples", nargs="+", type=int, default=[1024, 4096])
    parser.add_argument("--window", type=int, default=200, help="commands per window and version")
    args = parser.parse_args()
    if args.minutes <= 0 or args.window < 4:
        raise SystemExit("--minutes must be > 0 and --window >= 4")
    torch.set_num_threads(2)
    versions = [("old", args.old)] if args.old else []
    versions.append(("new", args.new))
    commands = {}
    for name, path in versions:
        tm, acrobot = load(path)
        for K in args.samples:
            commands[(name, K)] = make(tm, acrobot, K, "command")  # compiles, then one command done
    windows: dict[tuple[str, int], list[tuple[float, float, float]]] = {key: [] for key in commands}
    end = time.time() + 60 * args.minutes
    while time.time() < end:
        row = [time.strftime("%H:%M:%S")]
        for key, command in commands.items():
            ts = []
            for _ in range(args.window):
                start = time.perf_counter()
                command()
                ts.append((time.perf_counter() - start) * 1e3)
            windows[key].append(quantiles(ts))
            lo, p25, med = windows[key][-1]
            row.append(f"{key[0]} K={key[1]} min {lo:.3f} p25 {p25:.3f} median {med:.3f}")
        print(" | ".join(row), flush=True)

    n = len(next(iter(windows.values())))
    print(f"\n{n} windows of {args.window} commands each, {args.minutes:g} minutes\n")
    print("| version, K | best window: median (p25) | median window: median | windows with median <= target "
          "| new / old p25, median window (quartiles) |")
    print("|---|---|---|---|---|")
    for (name, K), found in windows.items():
        best = min(found, key=lambda q: q[2])
        medians = [q[2] for q in found]
        target = TARGETS_MS.get(K)
        under = f"{sum(m <= target for m in medians)} / {n} (target {target} ms)" if target else "-"
        ratio = "-"
        if name == "new" and ("old", K) in windows:
            r = sorted(q[1] / o[1] for q, o in zip(found, windows[("old", K)]))
            ratio = f"{statistics.median(r):.2f} ({r[len(r) // 4]:.2f}-{r[(3 * len(r)) // 4]:.2f})"
        print(f"| {name}, K = {K} | {best[2]:.3f} ({best[1]:.3f}) | {statistics.median(medians):.3f} | {under} "
              f"| {ratio} |")


if __name__ == "__main__":
    main()
