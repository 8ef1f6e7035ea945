"""Open saved recordings in the Rerun viewer::

    python -m torch_mppi.view outputs/2026-12-12/08-00-00            # a run folder (its recording.rrd)
    python -m torch_mppi.view multirun/2026-12-12/09-00-00           # a sweep: every job's recording.rrd
    python -m torch_mppi.view path/to/recording.rrd --web            # the web viewer instead of the native one

Replaces itself with the ``rerun`` executable bundled with rerun-sdk (``os.execv``: stopping this process
stops the viewer; no rerun import here, ``torch_mppi.recording`` is the only module that imports it). Any
server the viewer starts (its gRPC port, the web viewer's HTTP port) binds to the loopback address only
(``--bind 127.0.0.1``). The native viewer needs a display; without one (``DISPLAY`` and ``WAYLAND_DISPLAY``
unset, e.g. over ssh) it says to use ``--web`` and which ports to forward. The viewer sends anonymous usage
data unless ``rerun analytics disable`` was run once.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shlex
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

RECORDING = "recording.rrd"
LOOPBACK = "127.0.0.1"
WEB_PORT, GRPC_PORT = 9090, 9876  # rerun's defaults: the web viewer's HTTP port and its gRPC port


def resolve(target: str | Path) -> list[Path]:
    """The recordings named by ``target``: an ``.rrd`` file, a run folder holding ``recording.rrd``, or a
    folder below which runs hold one (a sweep), in sorted order."""
    path = Path(target)
    if path.is_file():
        if path.suffix != ".rrd":
            raise ValueError(f"{path} is not an .rrd recording")
        return [path]
    if path.is_dir():
        if (path / RECORDING).is_file():
            return [path / RECORDING]
        found = sorted(path.rglob(RECORDING)) or sorted(path.glob("*.rrd"))
        if found:
            return found
        raise ValueError(f"no {RECORDING} in {path} or below it (was the run made with recording.enabled=false?)")
    raise ValueError(f"{path} does not exist: give a run folder or an .rrd file")


def rerun_executable() -> str:
    """The ``rerun`` binary shipped in rerun-sdk's ``rerun_cli`` package, else ``rerun`` on the PATH."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.submodule_search_locations:
        for folder in spec.submodule_search_locations:
            exe = Path(folder) / ("rerun.exe" if sys.platform.startswith("win") else "rerun")
            if exe.is_file():
                return str(exe)
    found = shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("no rerun executable: install rerun-sdk (pip install 'rerun-sdk>=0.41,<0.42')")
    return found


def viewer_command(recordings: Sequence[Path], web: bool = False, new: bool = False) -> list[str]:
    """The command line that opens ``recordings``, any server on the loopback address only."""
    cmd = [rerun_executable(), *(str(p) for p in recordings), "--bind", LOOPBACK]
    if web:
        cmd.append("--web-viewer")
    if new:
        cmd.append("--new")
    return cmd


def has_display(environ: dict[str, str] | None = None, platform: str | None = None) -> bool:
    """Whether a native window can open: always on Windows and macOS, on Linux with ``DISPLAY`` (X11) or
    ``WAYLAND_DISPLAY`` set."""
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if not platform.startswith("linux"):
        return True
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def web_instructions() -> str:
    """Where the web viewer is, and the ports to forward from a remote machine."""
    return (
        f"view: open http://localhost:{WEB_PORT} in a browser; from another machine, forward both ports first: "
        f"ssh -L {WEB_PORT}:localhost:{WEB_PORT} -L {GRPC_PORT}:localhost:{GRPC_PORT} THIS_HOST "
        f"(the web viewer's HTTP port and its gRPC data port)"
    )


def _replace_process(cmd: list[str]) -> int:
    """Become the viewer (``os.execv``), so that a signal to this process reaches it and nothing is left
    running; where exec does not replace the process (Windows), wait for it instead."""
    sys.stdout.flush()
    sys.stderr.flush()
    if os.name == "posix":
        os.execv(cmd[0], cmd)
    try:
        return subprocess.call(cmd)
    except KeyboardInterrupt:
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m torch_mppi.view", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("targets", nargs="+", help="run folders, sweep folders or .rrd files")
    ap.add_argument("--web", action="store_true", help="serve the web viewer (on 127.0.0.1) instead")
    ap.add_argument("--new", action="store_true", help="always start a new viewer (a free port)")
    ap.add_argument("--dry-run", action="store_true", help="print the viewer's command line and exit")
    args = ap.parse_args(argv)
    try:
        recordings = [p for target in args.targets for p in resolve(target)]
    except ValueError as err:
        ap.error(str(err))
    cmd = viewer_command(recordings, web=args.web, new=args.new)
    if args.dry_run:
        print(shlex.join(cmd))
        return 0
    if not args.web and not has_display():
        print("view: no display here (DISPLAY and WAYLAND_DISPLAY are unset): run it with --web", file=sys.stderr)
        print(web_instructions(), file=sys.stderr)
        return 2
    if args.web:
        print(web_instructions(), file=sys.stderr)
    return _replace_process(cmd)


if __name__ == "__main__":
    sys.exit(main())
