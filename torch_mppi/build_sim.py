"""The closed loop's configuration (``sim.*`` and ``plant.*``): the plant with its mismatch, the initial state, the
arguments of :func:`torch_mppi.sim.simulate` (latency included) and the success tolerances, checked before any
rollout; a refused value is one line naming its key, as in :mod:`torch_mppi.build`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from torch_mppi import _checks, metrics
from torch_mppi.build import ConfigError, _error, keyed
from torch_mppi.latency import as_latency
from torch_mppi.sim import mismatched
from torch_mppi.systems import ControlAffineSystem


def build_sim(cfg: DictConfig, model: ControlAffineSystem) -> tuple[ControlAffineSystem, torch.Tensor, dict]:
    """The plant (the model with ``sim.mismatch``), the initial state and the arguments of ``simulate``."""
    node = cfg.sim
    with keyed("sim", node.keys()):
        _checks.positive("duration", node.duration)
        _checks.positive("dt", node.dt)
        _checks.nonnegative("control_noise_std", node.control_noise_std)
        _checks.nonnegative("process_noise_std", node.process_noise_std)
        _checks.at_least("substeps", node.substeps, 1)
        _checks.at_least("episodes", node.episodes, 1)
        _checks.nonnegative("initial_state_std", node.initial_state_std)
        if node.get("checkpoint_every") is not None:
            _checks.positive("checkpoint_every", node.checkpoint_every)
        if node.duration < node.dt:
            raise ValueError(f"duration={node.duration} is not accepted: it must be >= sim.dt={node.dt}")
    if node.initial_state is None:
        x0 = model.hanging()
    else:
        values = list(node.initial_state)
        if len(values) != model.nx or not all(math.isfinite(v) for v in values):
            raise _error(
                f"sim.initial_state={values} is not accepted: a list of {model.nx} finite numbers "
                f"({', '.join(model.state_names)}) is accepted"
            )
        x0 = torch.tensor(values, dtype=model.dtype, device=model.device)
    mm = node.mismatch
    names = None if mm.names is None else list(mm.names)
    generator = torch.Generator().manual_seed(node.seed)
    batch = (node.episodes,) if node.episodes > 1 else ()
    with keyed("sim.mismatch", mm.keys(), {"mismatch parameter ": "names="}):
        plant = mismatched(model, mm.relative, names, mm.mode, batch_shape=batch, generator=generator)
    if batch:
        spread = torch.randn(*batch, model.nx, generator=generator, dtype=model.dtype).to(model.device)
        x0 = x0.expand(*batch, model.nx) + node.initial_state_std * spread
    kwargs = {
        "duration": node.duration,
        "dt": node.dt,
        "control_noise_std": node.control_noise_std,
        "process_noise_std": node.process_noise_std,
        "substeps": node.substeps,
        "seed": node.seed,
        **build_latency(node),
    }
    return plant, x0, kwargs


REPLAY = "replay:"  # sim.latency=replay:PATH: the delays of an earlier episode (its episode.npz, or its run folder)


def build_latency(node: DictConfig) -> dict[str, Any]:
    """``sim.latency`` and ``sim.compute_scale`` as :func:`torch_mppi.sim.simulate`'s ``latency`` and
    ``compute_scale``, checked against the episode's length (a replay's file read here)."""
    value, scale = node.get("latency", 0.0), node.get("compute_scale", 1.0)
    steps = int(round(node.duration / node.dt))
    shown = value
    if isinstance(value, bool) or (isinstance(value, str) and value != "measured" and not value.startswith(REPLAY)):
        raise _error(f"sim.latency={value!r} is not accepted: a delay in seconds (>= 0), measured, or replay:PATH "
                     "(an episode.npz or its run folder) is accepted")
    if isinstance(value, str) and value.startswith(REPLAY):
        path = Path(value[len(REPLAY):]).expanduser()
        path = path / "episode.npz" if path.is_dir() else path
        try:
            with np.load(path) as arrays:
                if "delay" not in arrays.files:
                    raise _error(f"sim.latency={value} is not accepted: {path} has no 'delay' array (the episode.npz "
                                 "of a run with sim.latency=measured or a fixed delay is accepted)")
                value = torch.from_numpy(arrays["delay"].astype(np.float64))
        except (OSError, ValueError) as err:
            if isinstance(err, ConfigError):
                raise
            raise _error(f"sim.latency={shown} is not accepted: {path} is not a readable episode.npz ({err})") from err
        if value.numel() != steps:
            raise _error(f"sim.latency={shown} is not accepted: its episode has {value.numel()} control steps, this "
                         f"one {steps} (sim.duration / sim.dt); the delays of an episode of the same length are")
        if not bool(torch.isfinite(value).all() and (value >= 0).all()):
            raise _error(f"sim.latency={shown} is not accepted: its delays must be finite numbers of seconds >= 0")
    with keyed("sim", node.keys()):
        as_latency(value, scale).check(node.duration, steps)
    return {"latency": value, "compute_scale": scale}


def build_success(cfg: DictConfig) -> dict[str, float]:
    """``sim.success``'s tolerances, checked: the keyword arguments of :func:`torch_mppi.metrics.evaluate`."""
    node = cfg.sim.get("success")
    if node is None:
        return {}
    with keyed("sim.success", node.keys()):
        angle_tol, velocity_tol = metrics.check_tolerances(node.angle_tol, node.velocity_tol)
    return {"angle_tol": angle_tol, "velocity_tol": velocity_tol}


PLANTS = ("model", "mujoco")


def build_plant(cfg: DictConfig, plant: ControlAffineSystem, learning: Any = None) -> Any:
    """``plant.name=model``: ``plant`` (the system with ``sim.mismatch``) as it is; ``mujoco``: its MuJoCo twin
    (:class:`torch_mppi.plants.mujoco.MujocoPlant`, one model per episode with the episode's masses)."""
    node = cfg.get("plant")
    if node is None or node.name == "model":
        return plant
    with keyed("plant", ("name",)):
        _checks.one_of("name", node.name, PLANTS)
    with keyed("plant", node.keys()):
        _checks.positive("timestep", node.timestep)
    from torch_mppi.plants import mujoco as twin

    if node.integrator not in twin.INTEGRATORS:
        raise _error(f"plant.integrator={node.integrator!r} is not accepted: {', '.join(twin.INTEGRATORS)} are")
    if not twin.supports(plant):
        raise _error(f"plant=mujoco is not accepted for system={cfg.system.name}: MuJoCo twins exist for cartpole, "
                     "acrobot, two_link_arm, arm7_torque and urdf (a URDF's rigid-body system); plant=model is")
    if learning is not None:
        raise _error("plant=mujoco is not accepted with model=learned: the seed transitions come from the model's "
                     "equations; plant=model is")
    h = cfg.sim.dt / cfg.sim.substeps
    if abs(round(h / node.timestep) * node.timestep - h) > 1e-9 * h or round(h / node.timestep) < 1:
        raise _error(f"plant.timestep={node.timestep} is not accepted: sim.dt / sim.substeps = {h:g} s must be a "
                     "whole number of MuJoCo steps")
    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise _error("plant=mujoco needs the mujoco package, which is not installed: pip install "
                     "'torch_mppi[mujoco]' (or mujoco), or plant=model") from None
    return twin.MujocoPlant(plant, episodes=cfg.sim.episodes, timestep=node.timestep, integrator=node.integrator)
