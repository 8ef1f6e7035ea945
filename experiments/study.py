"""Summarise an Optuna study of a tuning sweep (conf/tune/): ``study.md`` (every trial, best first) and
``study_history.png`` (each trial's objective and the best so far).

    python experiments/study.py multirun/tune/cem_acrobot/DATE_TIME [--out FOLDER]

Reads ``optuna.db`` in the sweep folder (needs the tune extra: ``pip install -e ".[tune]"``) and each trial's
``metrics.json`` for its success count and the task's time (the swing-up's, or a vehicle's arrival, lap or
finish), and the share of the task done where the task counts one (the gates passed).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402

from torch_mppi.benchmark import time_of  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", type=Path, help="the tuning sweep's folder (holds optuna.db)")
    ap.add_argument("--out", type=Path, help="where to write (default: the sweep folder)")
    args = ap.parse_args()
    out = args.out or args.sweep
    out.mkdir(parents=True, exist_ok=True)
    storage = f"sqlite:///{(args.sweep / 'optuna.db').resolve()}"
    name = optuna.get_all_study_summaries(storage=storage)[0].study_name
    study = optuna.load_study(study_name=name, storage=storage)
    trials = [t for t in study.trials if t.value is not None]
    keys = sorted({k for t in trials for k in t.params})
    rows = []
    for t in sorted(trials, key=lambda t: -t.value if study.direction.name == "MAXIMIZE" else t.value):
        try:
            rows.append((t, json.loads((args.sweep / str(t.number) / "metrics.json").read_text())))
        except (OSError, json.JSONDecodeError):
            rows.append((t, {}))
    found = [m for _, m in rows if m]
    time_key, time_word = time_of(found[0]) if found else ("swingup_time", "swing-up")
    with_progress = any("progress" in m for m in found)
    head = ["trial", "objective", "success", f"median {time_word} (s)"]
    head += ["share done"] if with_progress else []
    lines = [f"# Study `{name}`", "", f"{len(study.trials)} trials ({len(trials)} complete), sampler "
             f"{type(study.sampler).__name__}, direction {study.direction.name.lower()}; best trial "
             f"{study.best_trial.number} with objective {study.best_value:.4f}.", "",
             "| " + " | ".join(head + keys) + " |", "|" + "---|" * (len(head) + len(keys))]  # fmt: skip
    for t, m in rows:
        success = f"{m['successes']}/{m['episodes']}" if "successes" in m and "episodes" in m else "?"
        time = m.get(time_key)
        cells = [f"{t.params[k]:.4g}" if isinstance(t.params.get(k), float) else str(t.params.get(k, "")) for k in keys]
        front = [str(t.number), f"{t.value:.4f}", success, "-" if time is None else f"{time:.2f}"]
        front += ([f"{m['progress']:.2f}" if "progress" in m else "?"] if with_progress else [])
        lines.append("| " + " | ".join(front + cells) + " |")
    (out / "study.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(6, 3.4), constrained_layout=True)
    numbers, values = [t.number for t in trials], [t.value for t in trials]
    best = [max(values[: i + 1]) if study.direction.name == "MAXIMIZE" else min(values[: i + 1])
            for i in range(len(values))]  # fmt: skip
    ax.plot(numbers, values, "o", label="trial")
    ax.step(numbers, best, where="post", label="best so far")
    ax.set(xlabel="trial", ylabel="objective (success, then time)", title=name)
    ax.legend()
    fig.savefig(out / "study_history.png", dpi=100)
    print(f"wrote {out / 'study.md'}, {out / 'study_history.png'}")


if __name__ == "__main__":
    main()
