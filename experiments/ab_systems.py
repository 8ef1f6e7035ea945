"""The built-in systems' commands, eager and compiled, of two versions of torch_mppi timed in one process.

    git archive <commit> torch_mppi | tar -x -C /tmp/old      # the other version's package
    python experiments/ab_systems.py --old /tmp/old --rounds 10

The other version is copied into a temporary directory as the package ``torch_mppi_other`` (its imports and
its operator namespace renamed), so both live in one process without sharing a module or a custom operator,
and are timed in alternating rounds: on a shared machine their ratio is meaningful when absolute times are
not. Each line gives the shortest command of each version (the least disturbed measure). The setting is the
benchmark's: swing-up cost, float32, T = 100 knots of 0.01 s, Euler; eager commands on 1 thread at K = 1024
(intra-op threads only add waiting at this size), compiled ones on 2 threads at K = 1024 and 4096.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def other_version(path: Path, into: Path):
    """The package at ``path`` (a directory holding ``torch_mppi/``) imported as ``torch_mppi_other``."""
    target = into / "torch_mppi_other"
    shutil.copytree(path / "torch_mppi", target)
    for file in target.rglob("*.py"):
        file.write_text(file.read_text().replace("torch_mppi", "torch_mppi_other"))
    sys.path.insert(0, str(into))
    import torch_mppi_other
    import torch_mppi_other.systems

    return torch_mppi_other, torch_mppi_other.systems


def controller(lib, systems, name: str, K: int, compile: bool):
    system, std = {"acrobot": (systems.Acrobot, 3.0), "cartpole": (systems.CartPole, 10.0)}[name]
    model = system(dtype=torch.float32)
    ctrl = lib.MPPI(model, lib.swingup_cost(model), lib.GaussianNoise(1, std=std), num_samples=K, horizon=100,
                    dt=0.01, integrator="euler", lambda_=1.0, temperature="absolute", keep_nominal=False,
                    compile=compile)
    return model, ctrl


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", type=Path, required=True, help="a directory holding the other torch_mppi/")
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--modes", nargs="+", default=["eager", "compiled-1024", "compiled-4096"])
    args = parser.parse_args()
    import torch_mppi
    import torch_mppi.systems

    with tempfile.TemporaryDirectory() as tmp:
        versions = {"old": other_version(args.old, Path(tmp)), "new": (torch_mppi, torch_mppi.systems)}
        for name in ("acrobot", "cartpole"):
            for mode in args.modes:
                compile = mode != "eager"
                K = 1024 if mode == "eager" else int(mode.split("-")[1])
                torch.set_num_threads(2 if compile else 1)
                pair = {label: controller(*lib, name, K, compile) for label, lib in versions.items()}
                best = {}
                for label, (model, ctrl) in pair.items():
                    ctrl.command(model.hanging() + 0.1)  # (compiles)
                    assert ctrl.compiled == compile
                    best[label] = float("inf")
                for _ in range(args.rounds):
                    for label, (model, ctrl) in pair.items():
                        x = model.hanging() + 0.1
                        for _ in range(20 if compile else 2):
                            start = time.perf_counter()
                            ctrl.command(x)
                            best[label] = min(best[label], time.perf_counter() - start)
                print(f"| {name} | {mode} | {best['old'] * 1e3:.3f} | {best['new'] * 1e3:.3f} "
                      f"| {best['new'] / best['old']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
