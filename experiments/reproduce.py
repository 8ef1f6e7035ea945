"""Regenerate the figures of the report "Path Integral Stochastic Optimal Control for Dynamic System:
Swing-up Task" and compare its settings with ours, through the Hydra app.

Runs each preset with ``python -m torch_mppi.run experiment=NAME`` into ``OUT/runs/NAME``, then writes PNG
figures and ``report.md`` into ``OUT`` (default ``docs/results``):

    python experiments/reproduce.py                     # all presets, full settings (a few minutes)
    python experiments/reproduce.py --out /tmp/report --quick   # short episodes, few samples (a smoke test)
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

sys.path.insert(0, str(Path(__file__).resolve().parent))
import figures as figs  # noqa: E402

from torch_mppi.build import build  # noqa: E402

OURS = ("cartpole_swingup", "acrobot_swingup")
THEIRS = ("seed_cartpole", "seed_acrobot", "seed_two_link_arm")  # the report's own settings
FIGURE_NUMBERS = {"cartpole_swingup": (4, 5, 6), "acrobot_swingup": (8, 9, 10)}
UNIT = {"cartpole": "N", "acrobot": "N m", "two_link_arm": "N m"}


def run_preset(name: str, out: Path, extra: list[str]) -> Path:
    folder = out / "runs" / name
    cmd = [sys.executable, "-m", "torch_mppi.run", f"experiment={name}", f"hydra.run.dir={folder}",
           "progress=false", "controller.compile=false", *extra]  # the documented results are eager runs
    print("$", " ".join(cmd), flush=True)
    done = subprocess.run(cmd, capture_output=True, text=True)
    said = (done.stdout + done.stderr).strip().splitlines()
    print(said[-1] if said else "", flush=True)
    return folder


def load(folder: Path) -> tuple[dict, dict, object]:
    metrics = json.loads((folder / "metrics.json").read_text())
    episode = dict(np.load(folder / "episode.npz"))
    built = build(OmegaConf.load(folder / "config.yaml"))
    return metrics, episode, built


def fmt(value, digits=2, unit="") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, list):
        value = value[0] if len(value) == 1 else value
    return f"{value:.{digits}f}{unit}" if isinstance(value, (int, float)) else str(value)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("docs/results"))
    ap.add_argument("--quick", action="store_true", help="1 s episodes with 64 samples: checks the pipeline only")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--skip-runs", action="store_true", help="reuse the runs already in OUT/runs")
    args = ap.parse_args()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    extra = [f"threads={args.threads}"]
    if args.quick:
        extra += ["controller.num_samples=64", "sim.duration=1.0"]
    runs = {}
    for name in OURS + THEIRS:
        folder = out / "runs" / name
        if not args.skip_runs:
            run_preset(name, out, extra)
        runs[name] = load(folder)

    captions: list[tuple[str, str]] = []
    # Figure 2: the perturbation acting on the plant's control input in our acrobot run (eq. 3.1)
    metrics, ep, built = runs["acrobot_swingup"]
    perturbation = ep["applied"] - ep["commands"]
    std = float(OmegaConf.load(out / "runs" / "acrobot_swingup" / "config.yaml").sim.control_noise_std)
    captions.append(("fig02_perturbation_pdf.png", figs.perturbation_pdf(
        perturbation, std, out / "fig02_perturbation_pdf.png", "N m")))
    for name, (n_snap, n_states, n_control) in FIGURE_NUMBERS.items():
        metrics, ep, built = runs[name]
        system = built.model
        t_up = metrics.get("swingup_time")
        t_mid = 0.5 * t_up if isinstance(t_up, (int, float)) and not math.isnan(t_up) else None
        tag = name.split("_")[0]
        files = (f"fig{n_snap:02d}_{tag}_snapshots.png", f"fig{n_states:02d}_{tag}_states.png",
                 f"fig{n_control:02d}_{tag}_control.png")
        captions.append((files[0], figs.snapshots(system, ep["time"], ep["states"], out / files[0], t_mid)))
        captions.append((files[1], figs.states_over_time(ep["time"], ep["states"], system.state_names,
                                                         out / files[1])))
        captions.append((files[2], figs.control_over_time(ep["time"], ep["commands"], ep["applied"],
                                                          system.control_names, UNIT[tag], out / files[2])))
    # the report's own settings: snapshots of what they did
    for name in THEIRS:
        metrics, ep, built = runs[name]
        file = f"{name}_snapshots.png"
        captions.append((file, f"{name}: " + figs.snapshots(built.model, ep["time"], ep["states"], out / file)))
    captions.append(("wiener_law.png", figs.wiener_law(out / "wiener_law.png")))

    lines = ["# Reproducing the report's results", "",
             f"Generated by `python experiments/reproduce.py{' --quick' if args.quick else ''}`; every run "
             "is a Hydra run folder under `runs/` (config, metrics.json, episode.npz, manifest.json; not committed). "
             "Our presets run against the perturbed plant (control noise std 1, masses +10%); the report's "
             "presets (`seed_*`) against the nominal plant, as its MATLAB code does.", "",
             "| preset | system | plant | success | swing-up time | max tip height | energy [J] | effort | "
             "smoothness | compute per step |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name in OURS + THEIRS:
        m, ep, built = runs[name]
        cfg = OmegaConf.load(out / "runs" / name / "config.yaml")
        plant = (f"noise {cfg.sim.control_noise_std:g}, masses +{100 * cfg.sim.mismatch.relative:g}%"
                 if cfg.sim.control_noise_std or cfg.sim.mismatch.relative else "nominal")
        states = torch.as_tensor(ep["states"], dtype=torch.float64)
        h = float(built.model.to(dtype=torch.float64).tip_height(states).max())
        lines.append(
            f"| `{name}` | {m.get('system')} | {plant} | {'yes' if m.get('success') else 'no'} | "
            f"{fmt(m.get('swingup_time'), 2, ' s')} | {h:.2f} of {built.model.max_tip_height:.0f} m | "
            f"{fmt(m.get('energy'), 1)} | {fmt(m.get('effort'), 1)} | {fmt(m.get('smoothness'), 3)} | "
            f"{fmt(m.get('compute_ms_p50'), 1, ' ms')} |")
    lines += ["", "## Figures", ""]
    for file, caption in captions:
        lines += [f"![{file}]({file})", "", f"*{caption}*", ""]
    (out / "report.md").write_text("\n".join(lines))
    print(f"wrote {out / 'report.md'} and {len(captions)} figures")


if __name__ == "__main__":
    main()
