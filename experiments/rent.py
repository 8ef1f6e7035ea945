"""What each piece of machinery earns: the benchmark's command and the default app command with it switched off.

    python experiments/rent.py [--rounds 2] [--pieces fastmath direct_call ...] [--skip-app]
    python experiments/rent.py --compile-only [--rounds 3]   # the command's compile time, each piece off
    python experiments/rent.py --pieces dtype_rules cpp.vec_isa_ok --together   # and both off at once

Each piece (``TORCH_MPPI_OFF=NAME``, see :mod:`torch_mppi._process`: the private TorchInductor hooks of
``torch_mppi.inductor.TESTED_ON``, the compile cache among them, and the app's start-up measures ``gc_pause``
and ``allocator``) is switched off alone, against nothing switched off:

- **command**: the benchmark's acrobot command (float32, T = 100, Euler, K = 4096, two threads, as
  ``experiments/ab_versions.py``), compiled. In one process (the compile cache off), one controller per piece,
  each compiled with its piece switched off, then timed in turns, ``--commands`` commands each per round for
  ``--command-rounds`` rounds; the 25th percentile of each. The allocator is the process's, so its row comes
  from a second process of the same kind with it off, the two processes alternating ``--rounds`` times (their
  ratio of the baseline's times).
- **app, cold**: ``python -m torch_mppi.run system=acrobot progress=false``'s wall time with empty caches
  (TorchInductor's and the compile cache: a fresh folder for each round and piece), the first run of a
  configuration (``experiments/startup.py``'s measurement); fresh processes in alternating order;
- **app, warm**: the same command again on the caches the cold run filled.

Printed: per piece, the three times and their ratios to nothing switched off (above 1: the piece earns that much).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))
sys.path.insert(0, str(ROOT))

from startup import run_once  # noqa: E402

from torch_mppi.inductor import TESTED_ON  # noqa: E402

PIECES = [*TESTED_ON, "gc_pause", "allocator"]
NOT_IN_A_COMMAND = ("gc_pause", "allocator", "compile_cache")  # (the allocator: own processes; the cache: off)


def benchmark_command(samples: int):
    """The benchmark's acrobot MPPI command (:mod:`benchmark_command`), compiled, and its state."""
    from benchmark_command import acrobot_command

    import torch_mppi as tm
    from torch_mppi.systems import Acrobot

    return acrobot_command(tm, Acrobot, samples)


def compile_child(samples: int, threads: int) -> None:
    """The benchmark's command compiled once in this fresh process (with ``TORCH_MPPI_OFF`` as given, its caches
    empty); one JSON line: the compile time (s)."""
    import torch

    torch.set_num_threads(threads)
    ctrl, x = benchmark_command(samples)
    ctrl.command(x)
    print(json.dumps(ctrl.compile_seconds))


def child(cases: list[str], samples: int, commands: int, rounds: int, threads: int) -> None:
    """One controller per case compiled with that piece off, timed in turns; one JSON line of the times (ms)."""
    import torch

    from torch_mppi._process import keep_freed_memory

    keep_freed_memory()  # (as the app and bench.py; nothing unless TORCH_MPPI_OFF has no "allocator")
    torch.set_num_threads(threads)
    base_off = os.environ.get("TORCH_MPPI_OFF", "")
    controllers, x = {}, None
    for case in cases:
        os.environ["TORCH_MPPI_OFF"] = ",".join(p for p in (base_off, case) if p)
        ctrl, x = benchmark_command(samples)
        ctrl.command(x)  # compiled here, with the piece off
        if not ctrl.compiled:
            raise RuntimeError(f"the command with {case or 'nothing'} off did not compile")
        controllers[case] = ctrl
    os.environ["TORCH_MPPI_OFF"] = base_off
    times: dict[str, list[float]] = {case: [] for case in cases}
    for _ in range(rounds):
        for case, ctrl in controllers.items():
            for _ in range(commands):
                start = time.perf_counter()
                ctrl.command(x)
                times[case].append((time.perf_counter() - start) * 1e3)
    print(json.dumps(times))


def commands_in_one_process(cases: list[str], args, env: dict[str, str]) -> dict[str, list[float]]:
    command = [sys.executable, __file__, "--child", "--samples", str(args.samples), "--commands", str(args.commands),
               "--command-rounds", str(args.command_rounds), "--threads", str(args.threads), "--cases",
               *[c or "none" for c in cases]]
    proc = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-3000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def p25(values: list[float]) -> float:
    return sorted(values)[len(values) // 4]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--samples", type=int, default=4096)
    parser.add_argument("--commands", type=int, default=30, help="commands per controller and round")
    parser.add_argument("--command-rounds", type=int, default=20)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--pieces", nargs="+", default=PIECES, choices=PIECES)
    parser.add_argument("--skip-app", action="store_true", help="only the command's column")
    parser.add_argument("--together", action="store_true",
                        help="one more case: every piece of --pieces switched off at once")
    parser.add_argument("--compile-only", action="store_true",
                        help="only the compile time of the command: a fresh process for each piece off and round")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--compile-child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--cases", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child([c if c != "none" else "" for c in args.cases], args.samples, args.commands, args.command_rounds,
              args.threads)
        return
    if args.compile_child:
        compile_child(args.samples, args.threads)
        return
    cases = ["", *args.pieces, *([",".join(args.pieces)] if args.together and len(args.pieces) > 1 else [])]
    if args.compile_only:  # a fresh process for each case and round, its caches empty: every compile is whole
        in_compile = [c for c in cases if c not in ("gc_pause", "allocator")]
        found: dict[str, list[float]] = {c: [] for c in in_compile}
        with tempfile.TemporaryDirectory(prefix="rent-") as tmp:
            for r in range(args.rounds):
                for case in in_compile if r % 2 == 0 else in_compile[::-1]:  # (alternating order)
                    env = {**os.environ, "TORCH_MPPI_CACHE_DIR": "off", "TORCH_MPPI_OFF": case,
                           "TORCHINDUCTOR_CACHE_DIR": str(Path(tmp) / f"inductor-{r}-{case.replace(',', '+')}")}
                    command = [sys.executable, __file__, "--compile-child", "--samples", str(args.samples),
                               "--threads", str(args.threads)]
                    proc = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT)
                    if proc.returncode != 0:
                        raise RuntimeError(proc.stderr[-3000:])
                    found[case].append(json.loads(proc.stdout.strip().splitlines()[-1]))
                    print(f"[{r + 1}/{args.rounds}] off={case or 'none':40s} compile {found[case][-1]:.2f} s",
                          flush=True)
        base = statistics.median(found[""])
        print(f"the command's compile time, s: medians of {args.rounds} fresh processes each, caches empty")
        print()
        print("| switched off | compile, s | ratio | each |")
        print("|---|---|---|---|")
        for case in in_compile:
            m = statistics.median(found[case])
            print(f"| {case or 'nothing'} | {m:.2f} | {m / base:.2f} | {', '.join(f'{t:.1f}' for t in found[case])} |")
        return
    in_command = [c for c in cases if c not in NOT_IN_A_COMMAND]
    with tempfile.TemporaryDirectory(prefix="rent-") as tmp:
        env = {**os.environ, "TORCH_MPPI_CACHE_DIR": "off", "TORCHINDUCTOR_CACHE_DIR": str(Path(tmp) / "inductor")}
        env.pop("TORCH_MPPI_OFF", None)
        found = commands_in_one_process(in_command, args, env)
        command = {case: p25(found[case]) for case in in_command}
        print("command, p25 ms: " + "  ".join(f"{c or 'none'} {t:.3f}" for c, t in command.items()), flush=True)
        if "allocator" in args.pieces:  # the process's allocator: two processes, alternating
            ratios = []
            for _ in range(args.rounds):
                on = p25(commands_in_one_process([""], args, env)[""])
                off = p25(commands_in_one_process([""], args, {**env, "TORCH_MPPI_OFF": "allocator"})[""])
                ratios.append(off / on)
            command["allocator"] = command[""] * statistics.median(ratios)
            print(f"allocator off / on, by process pairs: {', '.join(f'{r:.3f}' for r in ratios)}", flush=True)
        app: dict[str, dict[str, list[float]]] = {c: {"cold": [], "warm": []} for c in cases}
        for r in range(0 if args.skip_app else args.rounds):
            for case in cases:
                name = case.replace(",", "+") or "none"  # (a folder name Hydra takes as one value)
                fresh = {**os.environ, "TORCH_MPPI_OFF": case,
                         "TORCH_MPPI_CACHE_DIR": str(Path(tmp) / f"cache-{r}-{name}"),
                         "TORCHINDUCTOR_CACHE_DIR": str(Path(tmp) / f"inductor-{r}-{name}")}
                app[case]["cold"].append(run_once([], fresh, Path(tmp) / f"cold{r}-{name}")["wall"])
                app[case]["warm"].append(run_once([], fresh, Path(tmp) / f"warm{r}-{name}")["wall"])
                print(f"[{r + 1}/{args.rounds}] off={name:40s} app cold {app[case]['cold'][-1]:.2f} s  "
                      f"warm {app[case]['warm'][-1]:.2f} s", flush=True)
    print()
    print(f"K = {args.samples}, {args.threads} threads; the command: p25 of {args.command_rounds} x {args.commands} "
          f"in one process; the app: medians of {args.rounds} rounds; torch {__import__('torch').__version__}")
    print()
    print("| switched off | command, ms | ratio | app, cold, s | ratio | app, warm, s | ratio |")
    print("|---|---|---|---|---|---|---|")

    def entry(value: float | None, base: float | None, digits: int) -> str:
        return "-" if value is None or base is None else f"{value:.{digits}f} | {value / base:.2f}"

    med = {c: {k: statistics.median(v) if v else None for k, v in app[c].items()} for c in cases}
    for case in cases:
        cells = [entry(command.get(case), command[""], 3), entry(med[case]["cold"], med[""]["cold"], 1),
                 entry(med[case]["warm"], med[""]["warm"], 2)]
        print(f"| {case or 'nothing'} | " + " | ".join(c if c != "-" else "- | -" for c in cells) + " |")


if __name__ == "__main__":
    main()
