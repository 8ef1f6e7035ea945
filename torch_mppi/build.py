"""The one place where a configuration becomes objects, checked before any rollout.

:func:`build` constructs the system, the plant, the cost, the noise and the controller, in that order (the closed
loop's part in :mod:`torch_mppi.build_sim`, a learned or randomised model in :mod:`torch_mppi.build_models`, a
vehicle's world in :mod:`torch_mppi.build_world`, the cost in :mod:`torch_mppi.build_costs`, the memory a command
needs in :mod:`torch_mppi.build_memory`); a value the core refuses (each core constructor raises a ``ValueError``
naming its parameter) is re-worded into one line that names the config key:
``config error: controller.lambda_=-1.0 is not accepted: it must be ...``.
"""

from __future__ import annotations

import difflib
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from torch_mppi import _checks
from torch_mppi.config import DEVICES, DTYPES, OBJECTIVES, SYSTEMS
from torch_mppi.controllers import CONTROLLERS, SamplingController
from torch_mppi.costs import Cost
from torch_mppi.latency import as_latency
from torch_mppi.noise import ColoredNoise, GaussianNoise
from torch_mppi.systems import ControlAffineSystem, KinematicArm, RigidBodySystem


# -- errors -----------------------------------------------------------------------------------------
class ConfigError(ValueError):
    """A configuration value that is not accepted; ``str()`` is one line naming the key, the value and what is
    accepted."""


def _error(message: str) -> ConfigError:
    return ConfigError("config error: " + " ".join(message.split()))


@contextmanager
def keyed(prefix: str, keys: Iterable[str], phrases: dict[str, str] | None = None) -> Iterator[None]:
    """Re-word a core ``ValueError`` raised inside as a :class:`ConfigError` naming ``prefix.key``.

    Every ``key=`` of the message (for ``key`` in ``keys``, the group's config keys) becomes ``prefix.key=``;
    ``phrases`` are replaced first (``{"noise sigma": "sigma"}``). A message naming no key gets ``prefix: ``.
    """
    try:
        yield
    except ConfigError:
        raise
    except ValueError as err:
        message = str(err)
        for old, new in (phrases or {}).items():
            message = message.replace(old, new)
        names = sorted(keys, key=len, reverse=True)
        pattern = re.compile(r"(?<![\w.])(" + "|".join(map(re.escape, names)) + r")=") if names else None
        count = 0
        if pattern is not None:
            message, count = pattern.subn(lambda m: f"{prefix}.{m.group(1)}=", message)
        if count == 0:
            message = f"{prefix}: {message}"
        raise _error(message) from err


def _weights(key: str, value: Any, n: int, what: str) -> list[float] | None:
    """A list of ``n`` finite non-negative numbers, or None."""
    if value is None:
        return None
    values = list(value)
    if len(values) != n or not all(math.isfinite(v) and v >= 0 for v in values):
        raise _error(f"{key}={values} is not accepted: a list of {n} finite numbers >= 0 ({what}) is accepted")
    return [float(v) for v in values]


# -- building ---------------------------------------------------------------------------------------
@dataclass
class Built:
    """What a configuration becomes: the controller (with its model, cost and noise) and the plant to run."""

    model: ControlAffineSystem
    plant: Any  # a ControlAffineSystem (plant=model), or a simulator of one (plant=mujoco: MujocoPlant)
    cost: Cost
    noise: GaussianNoise
    controller: SamplingController
    x0: torch.Tensor  # (nx,)
    sim: dict[str, Any]  # keyword arguments of torch_mppi.sim.simulate
    name: str  # the system's name (system=urdf: the robot's, from its file)
    recording: dict[str, Any] | None = None  # keyword arguments of torch_mppi.recording.Recorder; None: off
    success: dict[str, float] = field(default_factory=dict)  # the tolerances of torch_mppi.metrics.evaluate
    learning: Any = None  # model=learned: the network and its fitting (torch_mppi.learned.LearningSetup)


def refuse_unknown_keys(cfg: DictConfig) -> None:
    """Refuse keys that no schema has (added with ``+key=value``, which bypasses Hydra's check)."""
    nodes = {"": cfg, **{k: cfg[k] for k in ("system", "cost", "noise", "controller", "sim")}}
    nodes["sim.mismatch"] = cfg.sim.mismatch
    if cfg.sim.get("success") is not None:
        nodes["sim.success"] = cfg.sim.success
    nodes["recording"] = cfg.recording
    for group in ("model", "risk"):
        if cfg.get(group) is not None:
            nodes[group] = cfg[group]
    for path, node in nodes.items():
        schema = OmegaConf.get_type(node)
        if not is_dataclass(schema):
            continue
        known = [f.name for f in fields(schema)]
        for key in node.keys():
            if key not in known:
                full = f"{path}.{key}" if path else str(key)
                near = [f"{path}.{n}" if path else n for n in difflib.get_close_matches(str(key), known, cutoff=0.6)]
                hint = f"; did you mean {' or '.join(near)}?" if near else f" (its keys: {', '.join(known)})"
                raise _error(f"{full}={node[key]!r} is not accepted: {schema.__name__} has no key {key!r}{hint}")


def resolve_device(cfg: DictConfig) -> tuple[torch.device, torch.dtype]:
    """``device`` and ``dtype``, checked (``device=cuda`` needs a visible GPU)."""
    try:
        device = _checks.one_of("device", cfg.device, DEVICES)
        dtype = _checks.one_of("dtype", cfg.dtype, tuple(DTYPES))
        if cfg.threads is not None:
            _checks.at_least("threads", cfg.threads, 1)
        _checks.one_of("objective", cfg.get("objective", "cost"), OBJECTIVES)
    except ValueError as err:  # top-level keys: the core's message already names them
        raise _error(str(err)) from err
    if device == "cuda" and not torch.cuda.is_available():
        raise _error(f"device='cuda' is not accepted: no CUDA GPU is visible to torch {torch.__version__}; cpu is")
    return torch.device(device), DTYPES[dtype]


def build_system(cfg: DictConfig, device: torch.device, dtype: torch.dtype) -> ControlAffineSystem:
    """The controller's model, ``system.name`` with ``system.*`` parameters."""
    node = cfg.system
    with keyed("system", ("name",)):
        name = _checks.one_of("name", node.name, tuple(SYSTEMS))
    cls = SYSTEMS[name]
    if issubclass(cls, RigidBodySystem):
        bounds = [list(b) if OmegaConf.is_list(b) else b for b in (node.u_max, node.u_min)]
        own = build_urdf_arguments(node) if cls is RigidBodySystem else {}
        with keyed("system", node.keys()):
            home = None if node.home is None else list(node.home)
            return cls(u_max=bounds[0], u_min=bounds[1], home=home, armature=node.armature,
                       gravity_compensation=node.gravity_compensation, dtype=dtype, device=device, **own)
    if issubclass(cls, KinematicArm):
        with keyed("system", node.keys()):
            home = None if node.home is None else list(node.home)
            return cls(u_max=node.u_max, u_min=node.u_min, home=home, dtype=dtype, device=device)
    params = {p: node[p] for p in cls.defaults}
    bounds = [list(b) if OmegaConf.is_list(b) else b for b in (node.u_max, node.u_min)]  # one per control, or one
    with keyed("system", node.keys(), {f"{cls.__name__} parameter ": ""}):
        return cls(u_max=bounds[0], u_min=bounds[1], dtype=dtype, device=device, **params)


def build_urdf_arguments(node: DictConfig) -> dict[str, Any]:
    """``system=urdf``'s robot as :class:`RigidBodySystem`'s arguments: ``system.urdf`` (a ``.urdf`` file's path,
    or a packaged name: the class reads it), its ``actuated`` joints, ``end_link`` and ``upright`` pose."""
    actuated = None if node.actuated is None else list(node.actuated)
    upright = None if node.upright is None else list(node.upright)
    return {"urdf": str(node.urdf), "actuated": actuated, "end_link": node.end_link, "upright": upright}


FOOTER_MAX_STEPS = 20_000  # recording.footer=auto: a footer for episodes of at most this many control steps


def build_recording(cfg: DictConfig) -> dict[str, Any] | None:
    """The arguments of the run's :class:`torch_mppi.recording.Recorder`, checked; None when it is off.

    ``recording.footer=auto`` writes the file's footer (Rerun's index of every chunk, held in memory until the
    run ends: about 250 bytes a control step with the default settings) for episodes of at most
    ``FOOTER_MAX_STEPS`` steps, and leaves it out of longer ones, whose memory then stays flat."""
    node = cfg.recording
    if not node.enabled:
        return None
    with keyed("recording", node.keys()):
        footer = _checks.one_of("footer", str(node.footer).lower(), ("auto", "true", "false"))
        _checks.at_least("best", node.best, 0)
        _checks.at_least("random", node.random, 0)
        _checks.at_least("max_points", node.max_points, 2)
        _checks.at_least("trail_steps", node.trail_steps, 1)
        _checks.at_least("send_every", node.send_every, 1)
        _checks.one_of("plan", node.plan, ("mean", "rollout"))
        if node.best + node.random < 1:
            raise ValueError(
                f"best={node.best} and random={node.random} draw no rollout: best + random >= 1 is required"
            )
    short = cfg.sim.duration / cfg.sim.dt <= FOOTER_MAX_STEPS + 0.5
    return {**{k: node[k] for k in ("best", "random", "max_points", "trail_steps", "plan", "send_every")},
            "footer": footer == "true" or (footer == "auto" and short)}


def _number_rows(key: str, node: Any) -> list[list[float]]:
    """A matrix given as rows of finite numbers (integers taken as floats: ``[[4]]`` is ``[[4.0]]``)."""
    rows = OmegaConf.to_container(node)
    numbers = all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for row in rows for v in row
    )
    if not rows or not numbers:
        raise _error(f"{key}={rows} is not accepted: rows of finite numbers are accepted")
    return [[float(v) for v in row] for row in rows]


def _covariance(node: DictConfig, model: ControlAffineSystem) -> list[list[float]]:
    """``noise.sigma`` as rows of numbers, checked to be ``nu x nu``."""
    rows = _number_rows("noise.sigma", node.sigma)
    if len(rows) != model.nu or any(len(row) != model.nu for row in rows):
        raise _error(
            f"noise.sigma={rows} is not accepted: a {model.nu} x {model.nu} covariance (a row and a column "
            f"per control {', '.join(model.control_names)}) is accepted"
        )
    return rows


def _noise_std(node: DictConfig, model: ControlAffineSystem) -> float | torch.Tensor:
    """``noise.std``, times ``noise.scale`` (one factor per control) where it is given: ``std_i = std scale_i``."""
    std = _checks.positive("std", node.std)  # the scalar as given (the core's message lists one per control)
    scale = node.get("scale")
    if scale is None:
        return std
    factors = _weights("noise.scale", scale, model.nu, f"one per control {', '.join(model.control_names)}")
    if not all(f > 0 for f in factors):
        raise _error(f"noise.scale={factors} is not accepted: a list of {model.nu} finite numbers > 0 (one per control "
                     f"{', '.join(model.control_names)}) is accepted")
    return std * torch.tensor(factors, dtype=model.dtype)


def build_noise(cfg: DictConfig, model: ControlAffineSystem) -> GaussianNoise:
    """``N(0, std^2 I)`` or ``N(0, sigma)`` over the model's ``nu`` controls; ``noise.scale`` gives each control
    its own std, ``std * scale_i``; ``sigma`` or ``factor`` replace both. ``noise.gain`` multiplies whichever
    form is given (``std`` and ``factor`` by ``gain``, ``sigma`` by ``gain^2``): one number a sweep can tune
    when a task's noise is a matrix."""
    node = cfg.noise
    with keyed("noise", ("name", "gain")):
        name = _checks.one_of("name", node.name, ("gaussian", "colored"))
        gain = _checks.positive("gain", node.get("gain", 1.0))
    if name == "colored":
        with keyed("noise", node.keys(), {"noise sigma": "sigma", "noise std": "std"}):
            sigma = None if node.sigma is None else torch.tensor(_covariance(node, model), dtype=model.dtype)
            std = None if sigma is not None else _noise_std(node, model) * gain  # echoed as given, not per control
            sigma = None if sigma is None else sigma * gain**2
            return ColoredNoise(model.nu, std=std, sigma=sigma, beta=node.beta, dtype=model.dtype, device=model.device)
    with keyed("noise", node.keys(), {"noise sigma": "sigma", "noise std": "std"}):
        if node.sigma is not None:
            sigma = torch.tensor(_covariance(node, model), dtype=model.dtype) * gain**2
            return GaussianNoise(model.nu, sigma=sigma, dtype=model.dtype, device=model.device)
        if node.get("factor") is not None:
            rows = _number_rows("noise.factor", node.factor)
            if len(rows) != model.nu or len({len(row) for row in rows}) != 1:
                raise _error(
                    f"noise.factor={rows} is not accepted: a {model.nu} x m matrix (a row per control "
                    f"{', '.join(model.control_names)}) is accepted"
                )
            factor = torch.tensor(rows, dtype=model.dtype) * gain
            return GaussianNoise(model.nu, factor=factor, dtype=model.dtype, device=model.device)
        return GaussianNoise(model.nu, std=_noise_std(node, model) * gain, dtype=model.dtype, device=model.device)


def build_controller(cfg: DictConfig, model: ControlAffineSystem, cost: Cost, noise: GaussianNoise,
                     members: int = 1, risk: Any = None) -> SamplingController:
    """``controller.name`` (a class of :data:`~torch_mppi.controllers.CONTROLLERS`) from ``controller.*``; the
    plan is shifted by the loop's period ``sim.dt`` after each command; ``members`` and ``risk`` are the model
    group's and the risk group's (:mod:`torch_mppi.build_models`)."""
    node = cfg.controller
    with keyed("controller", ("name",)):
        cls = CONTROLLERS[_checks.one_of("name", node.name, tuple(CONTROLLERS))]
    args = {k: node[k] for k in node.keys() if k != "name"}
    with keyed("controller", node.keys()):
        return cls(model, cost, noise, keep_states=False, control_dt=cfg.sim.dt, members=members, risk=risk, **args)


def build(cfg: DictConfig) -> Built:
    """Check every value and construct the objects of one run, before any rollout.

    Raises:
        ConfigError: the first value that is not accepted, as one line naming its key.
    """
    from torch_mppi.build_costs import build_cost  # (these modules are built on this one's keyed and errors)
    from torch_mppi.build_memory import check_memory
    from torch_mppi.build_models import build_model, build_risk
    from torch_mppi.build_sim import build_plant, build_sim, build_success

    refuse_unknown_keys(cfg)
    device, dtype = resolve_device(cfg)
    model = build_system(cfg, device, dtype)
    cost = build_cost(cfg, model)
    noise = build_noise(cfg, model)
    plant, x0, sim = build_sim(cfg, model)
    success = build_success(cfg)
    check_memory(cfg, model)
    planning, members, learning = build_model(cfg, model) if cfg.get("model") is not None else (model, 1, None)
    risk = build_risk(cfg) if cfg.get("risk") is not None else None
    controller = build_controller(cfg, planning, cost, noise, members, risk)
    if learning is not None and not as_latency(sim["latency"], sim["compute_scale"]).zero:
        raise _error(f"sim.latency={cfg.sim.latency} is not accepted with model=learned: a step's transition would run "
                     "under two controls; sim.latency=0 is")
    plant = build_plant(cfg, plant, learning)
    recording = build_recording(cfg)
    name = cfg.system.name
    if name == "urdf":  # the robot's own name, as its file gives it
        name = f"{ET.fromstring(model.urdf).get('name') or 'robot'} (urdf)"
    return Built(model, plant, cost, noise, controller, x0, sim, name, recording, success, learning)
