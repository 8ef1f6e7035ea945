"""Two versions of torch_mppi in one process: the compiled command (or one stage) timed alternately.

    git worktree add /tmp/old <commit>        # or: git archive <commit> torch_mppi | tar -x -C /tmp/old
    python experiments/ab_versions.py --old /tmp/old --new . --samples 1024 4096
    python experiments/ab_versions.py --old /tmp/old --new . --stage advance

On a shared machine the load changes from minute to minute; timing both versions in the same process, in
alternating rounds, makes their ratio meaningful when the absolute times are not. The setting is the
benchmark's (acrobot, float32, T = 100 knots of 0.01 s, Euler, K samples, 2 threads). ``--stage`` times one
compiled graph alone (``sample``, ``advance``: one chunk of the rollout, ``finish``) instead of the command.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

import torch
from benchmark_command import acrobot_command


def load(path: Path):
    """``torch_mppi`` imported from ``path`` (a previously imported one is forgotten first)."""
    for name in [m for m in sys.modules if m == "torch_mppi" or m.startswith("torch_mppi.")]:
        del sys.modules[name]
    sys.path.insert(0, str(path))
    try:
        return importlib.import_module("torch_mppi"), importlib.import_module("torch_mppi.systems").Acrobot
    finally:
        sys.path.remove(str(path))


def _callable(found):
    """A compiled graph as stored by the engine: ``(graph, bound)`` (the tensors it reads, passed first), or the
    graph alone (older checkouts)."""
    if isinstance(found, tuple):
        graph, bound = found
        return lambda *inputs: graph(*bound, *inputs)
    return found


def make(tm, acrobot, K: int, stage: str):
    ctrl, x = acrobot_command(tm, acrobot, K)
    model = ctrl.model
    ctrl.command(x)
    if stage == "command":
        return lambda: ctrl.command(x)
    graphs = {name: _callable(found) for name, found in ctrl.engine._graphs.items()}
    if stage == "advance":
        graph = next(g for name, g in graphs.items() if isinstance(name, tuple) and name[0] in ("advance", "rollout"))
        state, controls = torch.zeros(model.nx + 1, K), torch.randn(10, 1, K)
        return lambda: graph(state, controls)
    if stage == "sample":
        graph, plan = graphs["sample"], ctrl.plan.clone()
        if hasattr(ctrl, "state"):  # controllers on explicit state: (x, drawn, scale, *state)
            drawn, scale = ctrl.draw(()), torch.tensor(1.0)
            return lambda: graph(x, drawn, scale, plan)
        drawn = ctrl.draw(ctrl.plan)
        return lambda: graph(x, plan, drawn)
    raise SystemExit(f"--stage {stage!r}: command, sample or advance")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", type=Path, required=True, help="a directory holding the old torch_mppi/")
    parser.add_argument("--new", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument("--samples", nargs="+", type=int, default=[1024, 4096])
    parser.add_argument("--stage", default="command")
    parser.add_argument("--rounds", type=int, default=30)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    calls = {}
    for name, path in (("old", args.old), ("new", args.new)):
        tm, acrobot = load(path.resolve())
        for K in args.samples:
            calls[(name, K)] = make(tm, acrobot, K, args.stage)
    times: dict = {key: [] for key in calls}
    for _ in range(args.rounds):
        for key, call in calls.items():
            for _ in range(10):
                start = time.perf_counter()
                call()
                times[key].append((time.perf_counter() - start) * 1e3)
    print(f"| {args.stage}, ms | old min | old p25 | old median | new min | new p25 | new median | new / old (p25) |")
    print("|---|---|---|---|---|---|---|---|")
    for K in args.samples:
        old, new = sorted(times[("old", K)]), sorted(times[("new", K)])
        q = [ts[int(p * (len(ts) - 1))] for ts in (old, new) for p in (0.0, 0.25, 0.5)]
        print(f"| K = {K} | " + " | ".join(f"{v:.3f}" for v in q) + f" | {q[4] / q[1]:.2f} |")


if __name__ == "__main__":
    main()
