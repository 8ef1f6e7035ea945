"""Closed-loop swing-up success over many episodes (the results table of README.md).

Starts hanging at rest, control noise std 1 (N or N m), plant masses +10% (link inertias scaled with them),
and counts episodes upright over the whole last second. The E episodes run as one batch (E x K rollouts per
control step); each episode draws its own control and plant noise.

    python experiments/swingup_success.py --system acrobot --u-max 20 --episodes 20
    python experiments/swingup_success.py --system cartpole --u-max 50 --episodes 20
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from torch_mppi import MPPI, GaussianNoise, evaluate, mismatched, simulate, swingup_cost
from torch_mppi.systems import Acrobot, CartPole

SETTINGS = {
    "acrobot": dict(make=lambda u: Acrobot(u_max=u), std=3.0, duration=10.0, state=None),
    "cartpole": dict(make=lambda u: CartPole(u_max=u), std=20.0, duration=5.0, state=[1.0, 0.0, 0.0, 0.0]),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--system", choices=sorted(SETTINGS), default="acrobot")
    ap.add_argument("--u-max", type=float, default=None)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--samples", type=int, default=1024)
    ap.add_argument("--noise-std", type=float, default=None)
    ap.add_argument("--lambda", dest="lam", type=float, default=0.1)
    ap.add_argument("--information-cost", action="store_true")
    ap.add_argument("--mismatch", type=float, default=0.1)
    ap.add_argument("--control-noise", type=float, default=1.0)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", default=None, help="write the per-episode results here")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    s = SETTINGS[args.system]
    model = s["make"](args.u_max) if args.u_max else s["make"](None)
    duration = args.duration or s["duration"]
    cost = swingup_cost(model, state=s["state"])
    noise = GaussianNoise(model.nu, std=args.noise_std or s["std"])
    ctrl = MPPI(model, cost, noise, num_samples=args.samples, horizon=10, dt=0.05, control_dt=0.01,
                lambda_=args.lam, temperature="relative", information_cost=args.information_cost, seed=args.seed)
    plant = mismatched(model, args.mismatch)
    x0 = model.hanging().expand(args.episodes, model.nx)
    start = time.perf_counter()
    episode = simulate(ctrl, plant, x0, duration, control_noise_std=args.control_noise, seed=args.seed)
    wall = time.perf_counter() - start
    m = evaluate(plant, episode)
    times = [float(t) for t in m["swingup_time"]]
    ok = [t for t, s_ in zip(times, m["success"].tolist()) if s_]
    bound = float(model.u_max[0])
    print(f"{args.system} |u| <= {bound:g}: {len(ok)} of {args.episodes} episodes succeed within {duration:g} s "
          f"(K={args.samples}, noise std {noise.sigma.diagonal().sqrt().tolist()}, control noise "
          f"{args.control_noise}, masses +{100 * args.mismatch:g}%)")
    if ok:
        print(f"  swing-up time: median {statistics.median(ok):.2f} s, worst {max(ok):.2f} s")
    print(f"  max |command| {float(episode.commands.abs().max()):.2f}; {wall:.0f} s wall for "
          f"{args.episodes} batched episodes ({1e3 * wall / episode.commands.shape[-2]:.1f} ms per batched step)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"args": vars(args), "swingup_time": times, "success": m["success"].tolist()}, f, indent=1)


if __name__ == "__main__":
    main()
