"""The Hydra app: ``python -m torch_mppi.run [group=option ...] [key=value ...]`` (or the ``torch-mppi`` script).

One run composes ``conf/``, checks and builds every object (:func:`torch_mppi.build.build`), runs one closed-loop
episode and leaves in its Hydra output folder the composed config (``.hydra/``, plus the resolved
``config.yaml``), ``metrics.json``, ``episode.npz``, ``manifest.json`` and, unless ``recording.enabled=false``,
the Rerun recording ``recording.rrd``; ``run.log`` holds the run's log. It prints one line at the end, the
summary ending with the run's folder (a sweep's job prefixes its lines with its overrides). A refused value
prints one line naming the key (exit code 2) and leaves no run folder behind; in a sweep the job's folder
keeps ``metrics.json`` with ``status: config_error``, the other jobs go on and the sweep exits with code 1.
What Hydra refuses while composing (an unknown key or group option, a wrong type) is said the same way, in
one line with the closest valid names (:mod:`torch_mppi.refusals`).

The real work is :func:`run`, a plain function of a config and a folder, so that tests and scripts can call
it after ``hydra.compose``.
"""

from __future__ import annotations

import gc
import logging
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from torch_mppi import _process

with _process.without_collections():  # Hydra, OmegaConf and the app's modules load faster (torch_mppi._process)
    import hydra
    import torch
    from hydra.core.hydra_config import HydraConfig
    from hydra.errors import CompactHydraException
    from hydra.types import RunMode
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from torch_mppi import checkpoint, compile_cache, outputs, refusals
    from torch_mppi.build import Built, ConfigError, build
    from torch_mppi.jobs import run_in_child
    from torch_mppi.learned import FitBar, learning_metrics, run_learning, save_learning
    from torch_mppi.metrics import aggregate, evaluate, tuning_objective
    from torch_mppi.sim import EpisodeStore, Observer, simulate
    from torch_mppi.sweeps import parse_overrides, swept_keys
    from torch_mppi.task_metrics import task_metrics


def _conf_dir() -> Path:
    """``conf/`` of the checkout this module runs from, else the copy shipped inside the wheel."""
    here = Path(__file__).resolve().parent
    repo_conf = here.parent / "conf"
    if (repo_conf / "config.yaml").is_file() and (here.parent / "pyproject.toml").is_file():
        return repo_conf
    return here / "conf"


CONF_DIR = _conf_dir()
log = logging.getLogger(__name__)
logging.getLogger("alembic").setLevel(logging.WARNING)  # the Optuna sweeper's database setup: one line per plugin
log.addHandler(logging.NullHandler())  # silent unless the app (or a caller) configures logging


def make_observers(cfg: DictConfig, output_dir: Path, built: Built) -> list[Observer]:
    """Observers that watch the loop for this run: the Rerun recorder (``recording.rrd`` in the run's folder),
    unless ``recording.enabled=false`` (then rerun is not even imported and no stream is created)."""
    if built.recording is None:
        return []
    with _process.without_collections():  # Rerun and pytorch_kinematics load here (torch_mppi._process)
        from torch_mppi.recording import Recorder

        built.controller.keep_states = True  # the recorder draws the sampled rollouts
        target = list(cfg.cost.target) if cfg.cost.name == "reach" else None
        path = Path(output_dir) / "recording.rrd"
        return [Recorder(built.model, path, dt=built.sim["dt"], target=target, world=built.cost, **built.recording)]


def _close(observers: Sequence[Observer]) -> None:
    """Close the observers that hold a stream (a recorder writes its last steps)."""
    for observer in observers:
        close = getattr(observer, "close", None)
        if callable(close):
            close()


def _fail(output_dir: Path, manifest: dict, metrics: dict, status: str, error: str) -> None:
    metrics.update(status=status, error=error, success=False)
    outputs.write_json(output_dir / "metrics.json", metrics)
    manifest.update(end_time=outputs.now(), status=status)
    outputs.write_json(output_dir / "manifest.json", manifest)


def run(
    cfg: DictConfig,
    output_dir: str | Path,
    overrides: Sequence[str] = (),
    swept: Sequence[str] = (),
    observers: Sequence[Observer] = (),
    override_dirname: str | None = None,
    record_refusal: bool = True,
    progress_name: str | None = None,
) -> dict[str, Any]:
    """Build, run one episode, and write its outputs into ``output_dir``; returns the metrics. The process's
    allocator keeps the memory it frees from here on (:func:`torch_mppi._process.keep_freed_memory`).

    Args:
        cfg: a composed config (``conf/config.yaml`` and its groups).
        output_dir: the run's folder (created if missing).
        overrides: the command-line overrides of this run (``key=value``), recorded in the metrics.
        swept: the keys among them that a multirun sweeps over.
        observers: more observers of the loop, besides those of :func:`make_observers`.
        override_dirname: Hydra's ``hydra.job.override_dirname`` (default: the overrides joined by commas).
        record_refusal: on a refused value, write ``metrics.json`` (``status: config_error``) and the manifest;
            False leaves them out (the app's single run, whose folder is then removed).
        progress_name: the progress bar's label (default: the system's name); with ``progress=true``.

    Raises:
        ConfigError: a value is not accepted (before any rollout; ``metrics.json`` records the error).
    """
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.threads is not None and cfg.threads >= 1:
        torch.set_num_threads(cfg.threads)
    _process.keep_freed_memory()  # no page faults for the commands' buffers (torch_mppi._process)
    log.info("run folder %s, overrides: %s", out, " ".join(overrides) or "none")
    given = parse_overrides(overrides)
    metrics: dict[str, Any] = {
        "status": "running",
        "system": cfg.system.name,
        "controller": cfg.controller.name,
        "overrides": given,
        "swept": {k: v for k, v in given.items() if k in set(swept)},
        "override_dirname": ",".join(overrides) if override_dirname is None else override_dirname,
        "pid": os.getpid(),  # with manifest.json's host: whether a run marked running still is
    }
    manifest = outputs.manifest(cfg.sim.seed, str(cfg.device), str(cfg.dtype))
    try:
        resolved = OmegaConf.to_yaml(cfg, resolve=True)
        built = build(cfg)
    except (ConfigError, OmegaConfBaseException) as err:  # a refused value, or an interpolation that does not resolve
        message = str(err) if isinstance(err, ConfigError) else "config error: " + " ".join(str(err).split())
        log.error("%s", message)
        if record_refusal:
            _fail(out, manifest, metrics, "config_error", message)
        if isinstance(err, ConfigError):
            raise
        raise ConfigError(message) from err
    except BaseException as err:  # a bug, not a bad value (keep the traceback), or Ctrl-C / SIGTERM
        log.exception("building the run failed")
        _fail(out, manifest, metrics, checkpoint.stop_status(err), f"{type(err).__name__}: {err}")
        raise
    checkpoint.write_text(out / "config.yaml", resolved)
    outputs.write_json(out / "manifest.json", manifest)
    manifest["controller_seed"] = cfg.controller.seed
    steps = int(round(built.sim["duration"] / built.sim["dt"]))
    store = EpisodeStore()  # the steps so far, also when the episode stops midway
    so_far = lambda: outputs.episode_so_far(store, built.sim["dt"], built.x0)  # noqa: E731
    recorders = make_observers(cfg, out, built)
    watchers = [*recorders, *observers]
    every = checkpoint.checkpoint_steps(cfg.sim.get("checkpoint_every"), built.sim["dt"])
    if every is not None:  # the episode so far, every sim.checkpoint_every simulated seconds
        watchers.append(checkpoint.Checkpoint(out, so_far, metrics, every, steps, flush=recorders))
    watchers += checkpoint.faults(overrides)  # TORCH_MPPI_FAULT: a testing aid, unset normally
    watchers.append(checkpoint.at_step_end)  # SIGINT / SIGTERM during a step: stop once every observer saw it
    compiles = bool(getattr(built.controller, "compiled", False))
    kind = "compiled" if compiles else "eager"
    log.info("%s: %d steps of %g s, %s command", built.name, steps, built.sim["dt"], kind)
    cache_before = dict(compile_cache.stats)  # this run's graphs loaded from / written to the persistent cache
    from_cache = lambda: outputs.loaded_from_cache(outputs.cache_counts(cache_before, compile_cache.stats))  # noqa: E731
    bar = outputs.Progress(steps, progress_name or built.name, enabled=bool(cfg.progress), compiles=compiles,
                           from_cache=from_cache)  # fmt: skip
    started = time.perf_counter()
    learned = None
    try:
        with checkpoint.whole_steps():  # after it, a signal waits for the files (checkpoint.release below)
            if built.learning is None:
                episode = simulate(
                    built.controller, built.plant, built.x0, **built.sim, observers=watchers,
                    progress=bar, store=store,
                )  # fmt: skip
            else:  # model=learned: seed data, the seed fit, the episode through the model refitted as it runs
                learned = run_learning(built.learning, built.controller, built.plant, built.x0, built.sim,
                                       observers=watchers, progress=bar, store=store,
                                       fit_progress=FitBar(bool(cfg.progress)))
                episode = learned.episode
    except BaseException as err:  # keep what was recorded, even on Ctrl-C or SIGTERM (status interrupted)
        with checkpoint.deferred():  # a second signal waits for the files
            bar.close()
            try:
                _close(watchers)
            except Exception:  # the run's own error is the one to report
                pass
            outputs.save_npz(out / "episode.npz", so_far())
            metrics.update(steps=store.steps, steps_total=steps)
            metrics.pop("checkpoint_time", None)
            _fail(out, manifest, metrics, checkpoint.stop_status(err), f"{type(err).__name__}: {err}")
            log.error("stopped after %d of %d steps: %s", store.steps, steps, metrics["error"])
        raise
    bar.close()
    _close(watchers)
    measured = evaluate(built.model, episode, num_samples=getattr(built.controller, "num_samples", None),
                        **built.success)
    if built.x0.ndim > 1:  # a batch of episodes: the aggregate, and every episode's own metrics
        measured.update(aggregate(measured))
    metrics.update(outputs.jsonable(measured))
    metrics.update(outputs.jsonable(task_metrics(cfg.cost, built, episode)))  # a reach's, a vehicle's task
    metrics.update(
        status="diverged" if episode.diverged else "ok",
        duration=float(episode.time[-1]),
        steps=steps,
        wall_time=time.perf_counter() - started,
        kept_plan_count=episode.kept_plan_count,
        compiled=bool(built.controller.compiled),  # false where compile was asked for and failed (eager instead)
        compile_seconds=episode.compile_seconds,  # left out of compute_ms_* and realtime_factor
        compile_cache=outputs.cache_counts(cache_before, compile_cache.stats),  # this run's graphs loaded, written
        **outputs.command_times(episode.compute_time),  # compute_ms_p99, compute_ms_max: the slow commands
        **outputs.delay_times(episode.delay),  # delay_ms_mean, delay_ms_max: until each command reached the plant
        delay_compensation=bool(getattr(built.controller, "delay_compensation", False)),
        max_tip_height=float(built.model.tip_height(episode.states).max()),
        upright_tip_height=built.model.max_tip_height,
    )
    metrics.pop("checkpoint_time", None)
    if episode.diverged:  # every step up to it is kept in episode.npz
        metrics.update(steps=int(episode.commands.shape[-2]), steps_total=steps, success=False,
                       error=f"the plant's state became non-finite at step {episode.commands.shape[-2]} of {steps}")
    if learned is not None:  # transitions.npz, model.pt, fit_history.json, learning.npz (torch_mppi.learned)
        metrics.update(learning_metrics(learned))
        save_learning(out, built.learning, learned)
    metrics["summary"] = outputs.summary(built.name, metrics)
    if learned is not None:
        metrics["summary"] += (f", {metrics['fits']} fits in {metrics['fit_seconds']:.1f} s ("
                               f"{metrics['seed_transitions']} seed + "
                               f"{metrics['transitions'] - metrics['seed_transitions']} collected transitions), "
                               f"one-step error {metrics['one_step_error']:.3g}")
    outputs.save_npz(out / "episode.npz", outputs.episode_arrays(episode))
    outputs.write_json(out / "metrics.json", metrics)
    manifest.update(end_time=outputs.now(), status=metrics["status"], torch_threads=torch.get_num_threads())
    outputs.write_json(out / "manifest.json", manifest)
    log.info("%s", metrics["summary"])
    checkpoint.release()
    return metrics


class JobRefused(CompactHydraException):
    """A sweep's job refused a value: the sweep ends with this one line (no traceback, :mod:`torch_mppi.refusals`)
    and exits with 1."""


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it, else absolute."""
    path = Path(path).resolve()
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _log_to_run_log() -> None:
    """This module's records go to the run's ``run.log`` only: Hydra's job logging writes the root logger's
    records to the console and to ``run.log``, and the console gets the run's lines by ``print``."""
    files = [h for h in logging.getLogger().handlers if isinstance(h, logging.FileHandler)]
    log.handlers = [logging.NullHandler(), *files]
    log.propagate = False
    log.setLevel(logging.INFO)


HYDRA_FILES = (".hydra/config.yaml", ".hydra/hydra.yaml", ".hydra/overrides.yaml", "run.log")


def _remove_run_folder(folder: Path) -> None:
    """Remove the folder of a refused run (nothing ran): what Hydra put there, the folder, and its parents up to
    the working directory where they are empty. A folder that holds anything else is left as it is."""
    folder = Path(folder).resolve()
    cwd = Path.cwd().resolve()
    present = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if not p.is_dir()}
    if folder == cwd or not present <= set(HYDRA_FILES):
        return
    root = logging.getLogger()
    for handler in list(root.handlers) + list(log.handlers):  # run.log is open: close it first
        if isinstance(handler, logging.FileHandler) and Path(handler.baseFilename).parent == folder:
            root.removeHandler(handler)
            log.removeHandler(handler)
            handler.close()
    for name in present:
        (folder / name).unlink(missing_ok=True)
    below_cwd = [p for p in folder.parents if cwd in p.parents]  # outputs/DATE, outputs (never the cwd)
    for path in (folder / ".hydra", folder, *below_cwd):
        try:
            path.rmdir()  # only an empty folder
        except OSError:
            break


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> float | None:
    """The entry point: one run into Hydra's output folder; returns what ``objective`` names, for sweepers: the
    episodes' cost, or :func:`~torch_mppi.metrics.tuning_objective` (success first, then swing-up time)."""
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    out = Path(hc.runtime.output_dir)
    swept = swept_keys(Path(hc.sweep.dir)) if multirun else []
    overrides = OmegaConf.to_container(hc.overrides.task, resolve=False)  # "a=${b}" stays as typed
    given = parse_overrides(overrides)
    varied = [f"{k}={v}" for k, v in given.items() if k in set(swept)]  # what tells this job from the others
    job = (" ".join(varied) or hc.job.override_dirname or f"job {hc.job.num}") if multirun else ""
    prefix = f"[{job}] " if multirun else ""
    # jobs of a parallel launcher share the terminal: no bars there, each job's one line at its end
    parallel = multirun and "BasicLauncher" not in str(OmegaConf.select(hc, "launcher._target_", default=""))
    if parallel:
        cfg.progress = False
    _log_to_run_log()
    try:
        with checkpoint.stop_signals():
            if multirun:  # a job runs in a child process: a job killed by a signal fails alone (torch_mppi.jobs)
                metrics = run_in_child(cfg, out, overrides, swept, override_dirname=hc.job.override_dirname)
            else:
                metrics = run(cfg, out, overrides, swept, override_dirname=hc.job.override_dirname,
                              record_refusal=False, progress_name=cfg.system.name)
    except ConfigError as err:
        print(f"{prefix}{err}", file=sys.stderr)
        if multirun:  # the job's metrics.json says config_error; the other jobs go on
            raise JobRefused(
                f"sweep: job [{job}] refused a value (its metrics.json has the error; "
                f"python -m torch_mppi.report {_shown(Path(hc.sweep.dir))} lists every job)"
            ) from None
        _remove_run_folder(out)
        sys.exit(2)
    except KeyboardInterrupt as err:  # SIGINT or SIGTERM: the files are finished (status interrupted)
        signum = int(getattr(err, "signum", signal.SIGINT))
        print(f"{prefix}{signal.Signals(signum).name}: stopped; the run's files in {_shown(out)} are complete "
              "up to the last step (status interrupted)", file=sys.stderr)  # fmt: skip
        if multirun:
            raise  # the sweep stops
        sys.exit(128 + signum)
    print(f"{prefix}{metrics['summary']} -> {_shown(out)}")
    if cfg.get("objective", "cost") == "success":  # maximised by a tuning sweep (conf/tune/)
        return tuning_objective(metrics)
    return metrics.get("cost")


def cli() -> None:
    """The command line (``python -m torch_mppi.run``, the ``torch-mppi`` script): :func:`main`; what Hydra
    refuses while composing is reported in one line (:func:`torch_mppi.refusals.reported`).

    ``gc.freeze()`` before the run keeps the run's own collections off the modules imported so far (torch, Hydra,
    Rerun), and after it keeps the interpreter's final collection off them.
    """
    gc.freeze()
    with refusals.reported(CONF_DIR):  # Hydra's refusals in one line, as the app's own
        main()
    gc.freeze()


if __name__ == "__main__":
    # call the module's cli under its importable name, so that launchers pickle main by reference
    from torch_mppi.run import cli as _cli

    _cli()
