"""Faults injected into every controller, eager and compiled: a table of non-finite commands (always 0) and of
the faulty samples the diagnostics counted.

    python experiments/faults.py                    # every controller, eager and compiled (compiles each)
    python experiments/faults.py --modes eager      # eager only (a minute)

Cart-pole, float32, K = 256, horizon 10 knots of 0.05 s, RK4, 20 commands from two states (a batch of two
episodes). Faults (:mod:`torch_mppi.faults`): the model's derivative NaN for 1%, 50% or 100% of the samples,
+inf for 50%, a cost that overflows float32 for 50%, and a model that raises (the command must raise, not
return a number).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from torch_mppi import GaussianNoise, swingup_cost  # noqa: E402
from torch_mppi.controllers import CONTROLLERS  # noqa: E402
from torch_mppi.faults import FaultyModel, OverflowingCost  # noqa: E402
from torch_mppi.systems import CartPole  # noqa: E402

VARIANTS = ["mppi", "predictive_sampling", "cem", "smooth_mppi", "log_mppi", "tsallis_mppi"]
K, COMMANDS = 256, 20


def faults(base):
    cost = swingup_cost(base)
    return {
        "NaN 1%": (FaultyModel(base, 0.01, K), cost),
        "NaN 50%": (FaultyModel(base, 0.5, K), cost),
        "NaN 100%": (FaultyModel(base, 1.0, K), cost),
        "inf 50%": (FaultyModel(base, 0.5, K, value=math.inf), cost),
        "overflow 50%": (base, OverflowingCost(cost, 0.5, K)),
        "raises": (FaultyModel(base, 0.0, K, raises=True), cost),
    }


def trial(name, model, cost, compile):
    ctrl = CONTROLLERS[name](model, cost, GaussianNoise(1, std=20.0), num_samples=K, horizon=10, dt=0.05,
                             control_dt=0.01, seed=1, compile=compile)
    x = torch.tensor([[0.0, 0.0, 0.2, 0.0], [0.1, 0.0, 3.0, 0.1]])
    bad_commands, counted, kept = 0, 0, 0
    try:
        for _ in range(COMMANDS):
            u, info = ctrl.command(x)
            bad_commands += int((~torch.isfinite(u)).any(-1).sum())
            counted += int(info.nonfinite.sum())
            kept += int(info.kept_plan.sum())
            x = x + 0.01 * CartPole().dynamics(x, u)
    except RuntimeError as err:
        return f"raised: {str(err)[:28]}"
    ran = "compiled" if ctrl.compiled else "eager"
    return f"{bad_commands} non-finite, {counted // (2 * COMMANDS)}/{K} counted, {kept} kept ({ran})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--modes", nargs="+", default=["eager", "compiled"], choices=["eager", "compiled"])
    ap.add_argument("--controllers", nargs="+", default=VARIANTS, choices=VARIANTS)
    args = ap.parse_args()
    torch.set_num_threads(2)
    base = CartPole()
    cases = faults(base)
    print(f"| controller | mode | {' | '.join(cases)} |")
    print("|---|---|" + "---|" * len(cases))
    start = time.perf_counter()
    for name in args.controllers:
        for mode in args.modes:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cells = [trial(name, model, cost, mode == "compiled") for model, cost in cases.values()]
            print(f"| {name} | {mode} | " + " | ".join(cells) + " |", flush=True)
    print(f"\n({time.perf_counter() - start:.0f} s; per cell: non-finite commands of {2 * COMMANDS}, faulty samples "
          "the diagnostics counted per command, commands that kept the previous plan, and how the command ran)")


if __name__ == "__main__":
    main()
