"""A multirun job's run in a child process, so that one job's death does not take the sweep with it.

Under ``-m`` the app calls :func:`run_in_child` instead of :func:`torch_mppi.run.run`: the run happens in a
process forked from a fork server (one per launcher process, which has imported ``torch_mppi.run`` once), and
the job's process (Hydra's own, a joblib worker or a submitit job) only waits for it. A run that raises is
reported back and fails its job as before; a run whose process dies by a signal (SIGKILL, the kernel's OOM
killer, a crash in compiled code) leaves the data of its last checkpoint, ``metrics.json`` says
``status: killed`` with the signal, and the job fails with that message. Either way Hydra records the job
as failed, the launcher goes on with the others, and the sweep exits non-zero at the end. Without the child,
a joblib worker killed mid-job breaks the worker pool and stops the jobs running beside it.

Each job's child starts with the job's environment, working folder and ``sys.argv``; what it compiled is
not kept in memory for the next job (the on-disk caches are: :mod:`torch_mppi.compile_cache` and
TorchInductor's).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from torch_mppi import checkpoint, outputs


class JobDied(RuntimeError):
    """The run's process died without reporting (by a signal or an exit code)."""


def _watch(job: int, every: float = 1.0) -> None:
    """In the child: SIGTERM to itself once the job's process ``job`` is gone (checked every ``every`` s)."""
    while True:
        time.sleep(every)
        try:
            os.kill(job, 0)
        except ProcessLookupError:
            os.kill(os.getpid(), signal.SIGTERM)
            return
        except PermissionError:
            pass


def _child(send: Any, cfg: DictConfig, hydra: Any, env: dict, cwd: str, argv: list, args: tuple, job: int) -> None:
    """The child's side: the job's environment, then :func:`torch_mppi.run.run`; the outcome goes to ``send``.

    The child has its own process group: a Ctrl-C in the terminal reaches it once, passed on by the job. It
    stops cleanly (SIGTERM to itself) if the job's process dies."""
    os.setpgrp()
    threading.Thread(target=_watch, args=(job,), daemon=True, name="torch_mppi-watch").start()
    os.environ.clear()
    os.environ.update(env)
    os.chdir(cwd)
    sys.argv = argv
    from hydra.core.hydra_config import HydraConfig

    from torch_mppi.build import ConfigError
    from torch_mppi.run import run

    if hydra is not None:  # ${hydra:...} interpolations resolve as in the job
        HydraConfig.instance().cfg = OmegaConf.create(hydra)
    try:
        with checkpoint.stop_signals():
            folder, overrides, swept, override_dirname = args
            result = ("ok", run(cfg, folder, overrides, swept, override_dirname=override_dirname))
    except ConfigError as err:
        result = ("config_error", str(err))
    except checkpoint.Interrupted as err:
        result = ("interrupted", err.signum)
    except KeyboardInterrupt:
        result = ("interrupted", int(signal.SIGINT))
    except BaseException as err:
        traceback.print_exc()  # a bug: its traceback, as a run in the job's own process would show it
        result = ("error", f"{type(err).__name__}: {err}")
    send.send(result)
    send.close()


def _context() -> Any:
    ctx = multiprocessing.get_context("forkserver")
    # a child prepares itself with the start method of this process (a joblib worker's is loky's)
    method = type(multiprocessing.get_context()).__module__
    # (not torch_mppi.run itself: a child runs it afresh as its main module, and one imported before would warn)
    ctx.set_forkserver_preload([method, "torch_mppi.jobs", "torch_mppi.build", "hydra"])
    return ctx


def record_death(folder: Path, why: str) -> str:
    """Mark the run in ``folder`` as killed (``metrics.json``, ``manifest.json``); returns the message."""
    path = folder / "metrics.json"
    try:
        metrics = json.loads(path.read_text()) if path.is_file() else {}
    except json.JSONDecodeError:
        metrics = {}
    steps = metrics.get("steps", 0)
    message = f"the run's process {why}; its data is the last checkpoint's, {steps} steps"
    metrics.update(status="killed", success=False, error=message)
    outputs.write_json(path, metrics)
    manifest_path = folder / "manifest.json"
    try:
        manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    except json.JSONDecodeError:
        manifest = {}
    manifest.update(status="killed", end_time=outputs.now())
    outputs.write_json(manifest_path, manifest)
    return message


def run_in_child(
    cfg: DictConfig,
    output_dir: str | Path,
    overrides: Sequence[str] = (),
    swept: Sequence[str] = (),
    override_dirname: str | None = None,
) -> dict[str, Any]:
    """:func:`torch_mppi.run.run` in a child process; returns its metrics.

    Raises:
        ConfigError: a value is not accepted (as the run itself would).
        checkpoint.Interrupted: the run stopped on SIGINT or SIGTERM (a signal to this process is passed on).
        RuntimeError: the run raised (its traceback is on stderr), or :class:`JobDied`.
    """
    from hydra.core.hydra_config import HydraConfig

    from torch_mppi.build import ConfigError

    folder = Path(output_dir)
    ctx = _context()
    receive, send = ctx.Pipe(duplex=False)
    hydra = None  # Hydra's own config as plain values (its launcher's schema classes do not pickle)
    if HydraConfig.initialized():
        hydra = OmegaConf.to_container(HydraConfig.instance().cfg, resolve=False)
    args = (str(folder), list(overrides), list(swept), override_dirname)
    child = ctx.Process(
        target=_child, args=(send, cfg, hydra, dict(os.environ), os.getcwd(), list(sys.argv), args, os.getpid()),
        name="torch_mppi-run",
    )  # fmt: skip
    child.start()
    send.close()
    result, stopped = None, None
    while True:
        try:
            result = receive.recv()  # the outcome, or EOFError once the child is gone without one
        except EOFError:
            pass
        except KeyboardInterrupt as err:  # Ctrl-C or SIGTERM here: the child stops cleanly too, then so do we
            stopped = err
            signum = getattr(err, "signum", signal.SIGINT)
            if child.is_alive():
                os.kill(child.pid, signum)
            continue
        break
    receive.close()
    child.join()
    if stopped is not None:
        raise stopped
    if result is None:
        code = child.exitcode
        why = f"was killed by {signal.Signals(-code).name}" if code < 0 else f"exited with code {code}"
        raise JobDied(record_death(folder, why))
    kind, value = result
    if kind == "ok":
        return value
    if kind == "config_error":
        raise ConfigError(value)
    if kind == "interrupted":
        raise checkpoint.Interrupted(value)
    raise RuntimeError(f"the run failed: {value}")
