"""Wall time of the default app command, eager and compiled, on a cold and a warm cache: fresh processes.

    python experiments/startup.py [--repeats 3] [--out docs/results/startup.json] [-- extra overrides]

Each repeat runs, one after another in this order (so that the machine's load falls on every case alike):

- ``eager``: ``python -m torch_mppi.run system=acrobot controller.compile=false``;
- ``compiled, cold``: ``controller.compile=true`` with an empty TorchInductor cache (``TORCHINDUCTOR_CACHE_DIR``)
  and an empty compile cache (``TORCH_MPPI_CACHE_DIR``);
- ``compiled, warm``: the same command again, both caches as the cold run left them;
- ``compiled, TorchInductor cache only``: again with ``TORCH_MPPI_CACHE_DIR=off`` (the compile cache off,
  TorchInductor's on-disk caches warm).

Each run gets a fresh run folder, and each repeat its own cache folders, under a temporary directory;
``progress=false`` (the bar's output is not timed). Printed: the median over the repeats of the process's wall
time, the time spent compiling (``compile_seconds`` of ``metrics.json``), the episode's loop (``wall_time``), and
the rest (importing, building, writing the outputs); and every run's numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASE = [sys.executable, "-m", "torch_mppi.run", "system=acrobot", "progress=false"]


def run_once(overrides: list[str], env: dict[str, str], folder: Path) -> dict:
    start = time.perf_counter()
    proc = subprocess.run([*BASE, *overrides, f"hydra.run.dir={folder}"], cwd=ROOT, env=env,
                          capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{overrides} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    metrics = json.loads((folder / "metrics.json").read_text())
    loop = float(metrics["wall_time"])
    compiling = float(metrics.get("compile_seconds") or 0.0)
    return {"wall": wall, "compile": compiling, "loop": loop - compiling, "rest": wall - loop,
            "ms_per_step": metrics.get("compute_ms_p50"), "compiled": metrics.get("compiled"),
            "cache": metrics.get("compile_cache"), "summary": metrics.get("summary")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None, help="also write every run's numbers here (JSON)")
    parser.add_argument("extra", nargs="*", help="more overrides for every run")
    args = parser.parse_args()
    cases = {
        "eager": (["controller.compile=false"], "warm"),
        "compiled, cold": (["controller.compile=true"], "cold"),
        "compiled, warm": (["controller.compile=true"], "warm"),
        "compiled, TorchInductor cache only": (["controller.compile=true"], "inductor"),
    }
    results: dict[str, list[dict]] = {name: [] for name in cases}
    with tempfile.TemporaryDirectory(prefix="startup-") as tmp:
        tmp_path = Path(tmp)
        for r in range(args.repeats):
            caches = tmp_path / f"caches{r}"
            for name, (overrides, state) in cases.items():
                env = dict(os.environ)
                env["TORCHINDUCTOR_CACHE_DIR"] = str(caches / "inductor")
                env["TORCH_MPPI_CACHE_DIR"] = "off" if state == "inductor" else str(caches / "torch_mppi")
                folder = tmp_path / f"run{r}-{len(results[name])}-{name.split(',')[0]}-{state}"
                got = run_once([*overrides, *args.extra], env, folder)
                results[name].append(got)
                print(f"[{r + 1}/{args.repeats}] {name:36s} wall {got['wall']:6.2f} s  "
                      f"compile {got['compile']:6.2f} s  loop {got['loop']:6.2f} s  rest {got['rest']:5.2f} s  "
                      f"cache {got['cache']}", flush=True)
    print()
    print(f"python -m torch_mppi.run system=acrobot progress=false {' '.join(args.extra)}".rstrip())
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch "
          f"{__import__('torch').__version__}; medians of {args.repeats} runs each")
    print()
    print("| case | wall (s) | compiling (s) | episode loop (s) | startup and outputs (s) | ms/step (p50) |")
    print("|---|---|---|---|---|---|")
    for name, runs in results.items():
        med = {k: statistics.median(x[k] for x in runs) for k in ("wall", "compile", "loop", "rest")}
        ms = statistics.median(x["ms_per_step"] for x in runs if x["ms_per_step"] is not None)
        print(f"| {name} | {med['wall']:.1f} | {med['compile']:.2f} | {med['loop']:.1f} | {med['rest']:.1f} "
              f"| {ms:.2f} |")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
