"""A soak: one long cart-pole episode through the app's own run (K = 256, compiled), with the recording off,
on (its defaults: ``recording.footer=auto`` leaves the file's footer out of an episode this long) and on with the
footer (``recording.footer=true``: Rerun's index of every chunk, held in memory until the end), each in a fresh
process; resident memory and the recording's size every 10,000 control steps.

    python experiments/soak.py [--steps 100000] [--every 10000] [--samples 256] [--threads 1]
                               [--checkpoint-every 1.0] [--modes off,on,on-footer] [--set KEY=VALUE ...]
                               [--out outputs/soak]

Prints a Markdown table (also written to ``OUT/soak.md``) and two checks: the growth of resident memory after
the first ``every`` steps while the episode runs (the target is below 5%; the last row, taken after the run
returned, also holds the finished episode's arrays), and the recording's bytes per step in each block (linear
in steps when they stay the same). Resident memory is read twice at each point: as it is, and right after
giving the heap's free memory back to the system (glibc's ``malloc_trim``, which the run's checkpoints also
do, at most every 2 s): the difference is memory already freed that the allocator still holds.

The run is the app's, with its checkpoints (``sim.checkpoint_every``, 1 s of simulated time by default). Each
mode first runs 200 steps in a process of its own, so that the compile cache holds its graphs and every measured
process starts the same way, loading them (TorchInductor is then never imported: a smaller base of resident
memory than a process that compiles); ``--cold`` skips that. A line per measurement goes to stdout as it is
made, so a soak cut short still shows what it reached.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def rss_bytes() -> int:
    """Resident memory of this process (psutil when installed, else /proc/self/statm)."""
    try:
        import psutil

        return int(psutil.Process().memory_info().rss)
    except ImportError:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE")


def child(args: argparse.Namespace) -> None:
    """One episode of ``args.steps`` steps in this process; a JSON line per ``args.every`` steps."""
    from hydra import compose, initialize_config_dir

    from torch_mppi.checkpoint import release_memory
    from torch_mppi.run import CONF_DIR, run

    dt = 0.01
    out = Path(args.out) / f"recording_{args.recording.replace('-', '_')}"
    overrides = [
        "system=cartpole", f"controller.num_samples={args.samples}", "controller.compile=true",
        f"sim.duration={args.steps * dt}", f"sim.checkpoint_every={args.checkpoint_every}", "progress=false",
        *MODES[args.recording][1], f"threads={args.threads}", *args.set,
    ]  # fmt: skip
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    started = time.perf_counter()

    def probe(step: int, *_) -> None:
        if step % args.every == 0 and step > 0:  # k steps done
            rrd = out / "recording.rrd"
            row = {"steps": step, "rss": rss_bytes(), "rrd": rrd.stat().st_size if rrd.is_file() else None,
                   "wall": time.perf_counter() - started}  # fmt: skip
            release_memory(every_seconds=0.0)
            row["trimmed"] = rss_bytes()
            print(json.dumps(row), flush=True)

    metrics = run(cfg, out, overrides=overrides, observers=[probe])
    rrd = out / "recording.rrd"
    rss = rss_bytes()
    release_memory(every_seconds=0.0)
    end = {
        "steps": metrics["steps"], "rss": rss, "trimmed": rss_bytes(), "end": True,
        "rrd": rrd.stat().st_size if rrd.is_file() else None, "wall": time.perf_counter() - started,
        "compile_seconds": metrics["compile_seconds"], "compute_ms_p50": metrics["compute_ms_p50"],
        "success": metrics["success"],
    }  # fmt: skip
    print(json.dumps(end), flush=True)


MODES = {  # mode -> (the label in the table, the overrides of the run)
    "off": ("recording off", ["recording.enabled=false"]),
    "on": ("recording on", ["recording.enabled=true"]),
    "on-footer": ("recording on, recording.footer=true", ["recording.enabled=true", "recording.footer=true"]),
}


def table(results: dict[str, list[dict]], every: int) -> str:
    """The Markdown table (RSS as it is and trimmed for each mode, the recording's size) and the checks."""
    mb = 1e6
    modes = [m for m in MODES if m in results]
    steps = sorted({r["steps"] for rows in results.values() for r in rows})
    by = {mode: {r["steps"]: r for r in rows} for mode, rows in results.items()}
    recorded = next((m for m in modes if m != "off"), None)  # the recording's size: of the first mode that records
    header = ["steps"] + [f"{h}, {MODES[m][0]}" for m in modes for h in ("RSS (MB)", "trimmed (MB)")]
    if recorded:
        header += [f"recording.rrd (MB), {MODES[recorded][0]}", "bytes/step in block"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---:|" * len(header)]
    last_rrd, last_step = 0, 0
    for n in steps:
        rows = [by[m].get(n) for m in modes]
        after = any(r and r.get("end") for r in rows)
        cells = [f"{n:,}" + (" (after the run)" if after else "")]
        for r in rows:
            cells += [f"{r['rss'] / mb:.0f}", f"{r['trimmed'] / mb:.0f}"] if r else ["", ""]
        if recorded:
            b = by[recorded].get(n)
            rrd = b["rrd"] if b and b["rrd"] is not None else None
            per = f"{(rrd - last_rrd) / (n - last_step):.0f}" if rrd is not None and n > last_step else ""
            if rrd is not None:
                last_rrd, last_step = rrd, n
            cells += [f"{rrd / mb:.1f}" if rrd is not None else "", per]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    for mode in modes:
        rows = results[mode]
        during = [r for r in rows if not r.get("end") and r["steps"] >= every]
        if len(during) < 2:
            continue
        first, end = during[0], rows[-1]
        growth = {key: (max(r[key] for r in during) - first[key]) / first[key] for key in ("rss", "trimmed")}
        lines.append(f"- {MODES[mode][0]}: resident memory after {first['steps']:,} steps {first['rss'] / mb:.0f} MB "
                     f"({first['trimmed'] / mb:.0f} MB trimmed), highest while running after that: growth "
                     f"{100 * growth['rss']:.1f}% ({100 * growth['trimmed']:.1f}% trimmed); "
                     f"{end['rss'] / mb:.0f} MB after the run; {end['steps']:,} steps "
                     f"in {end['wall']:.0f} s" + (f" (compiling {end['compile_seconds']:.0f} s, "
                     f"median command {end['compute_ms_p50']:.2f} ms)" if end.get("end") else ""))  # fmt: skip
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--every", type=int, default=10_000)
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1: steady on a shared machine)")
    parser.add_argument("--checkpoint-every", type=float, default=1.0, help="sim.checkpoint_every (s)")
    parser.add_argument("--out", default="outputs/soak")
    parser.add_argument("--modes", default="off,on,on-footer",
                        help=f"comma-separated, of {', '.join(MODES)}: the recording off, on (its defaults: no footer "
                        "for so long an episode), on with the footer")
    parser.add_argument("--set", action="append", default=[], help="another override of the run (repeatable)")
    parser.add_argument("--cold", action="store_true",
                        help="no warm-up: the first mode compiles its graphs (and imports TorchInductor) in its run")
    parser.add_argument("--recording", default=None, help=argparse.SUPPRESS)  # the child's mode
    args = parser.parse_args()
    if args.recording is not None:
        child(args)
        return
    results: dict[str, list[dict]] = {}
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    modes = args.modes.split(",")
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        parser.error(f"--modes: {', '.join(unknown)} not accepted; the modes are {', '.join(MODES)}")

    def child_command(mode: str, steps: int, every: int, out: str) -> list[str]:
        return [sys.executable, __file__, "--recording", mode, "--steps", str(steps), "--every", str(every),
                "--samples", str(args.samples), "--threads", str(args.threads), "--checkpoint-every",
                str(args.checkpoint_every), "--out", out, *(f"--set={s}" for s in args.set)]  # fmt: skip

    if not args.cold:  # compile (or load) every mode's graphs first, so that every mode starts the same way
        for mode in modes:
            print(f"{MODES[mode][0]}: warming the compile cache (200 steps)", flush=True)
            subprocess.run(child_command(mode, 200, 1000, str(Path(args.out) / "warmup")), env=env,
                           stdout=subprocess.DEVNULL, check=True)
    for mode in modes:
        rows = results.setdefault(mode, [])
        cmd = child_command(mode, args.steps, args.every, args.out)
        with subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env) as proc:
            for line in proc.stdout:
                if line.startswith("{"):
                    rows.append(json.loads(line))
                    print(f"{MODES[mode][0]}: {line.strip()}", flush=True)
        if proc.returncode != 0:
            print(f"{MODES[mode][0]}: the soak's process exited with {proc.returncode}", flush=True)
    text = table(results, args.every)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "soak.md").write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
