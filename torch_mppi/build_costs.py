"""``cost.*``: the controller's cost built from its config and checked before any rollout (the swing-up, a
quadratic, an arm's reach, one's own functions by import path, a vehicle's world and cost through
:mod:`torch_mppi.build_world`); a refused value is one line naming its key, as in :mod:`torch_mppi.build`.
"""

from __future__ import annotations

import math

import torch
from omegaconf import DictConfig, OmegaConf

from torch_mppi import _checks
from torch_mppi.build import _error, _weights, keyed
from torch_mppi.build_world import NavigationError, build_costmap_track, build_gates, build_navigation, build_race
from torch_mppi.config import SYSTEMS
from torch_mppi.costs import ControlQuadratic, Cost, FunctionCost, QuadraticState, reach_cost, swingup_cost
from torch_mppi.systems import ControlAffineSystem, KinematicArm, RigidBodySystem
from torch_mppi.worlds.spheres import ArmCollisionCost, Spheres

#: a vehicle's (or the quadrotor's) cost.name and the function that builds its world and cost (torch_mppi.build_world)
VEHICLE_COSTS = {"navigation": build_navigation, "race": build_race, "costmap_track": build_costmap_track,
                 "gates": build_gates}


def build_cost(cfg: DictConfig, model: ControlAffineSystem) -> Cost:
    """``cost.name``: ``swingup`` (:func:`swingup_cost`) or ``quadratic``."""
    node = cfg.cost
    nx, states = model.nx, ", ".join(model.state_names)
    with keyed("cost", ("name",)):
        name = _checks.one_of("name", node.name, ("swingup", "quadratic", "reach", "function", *VEHICLE_COSTS))
    if name in VEHICLE_COSTS:  # a vehicle among obstacles or on a track (torch_mppi.build_world)
        try:
            return VEHICLE_COSTS[name](cfg, model)
        except NavigationError as err:
            raise _error(str(err)) from err
    if name == "reach":
        return build_reach_cost(node, model, cfg.system.name)
    if name == "function":
        return build_function_cost(node, model)
    with keyed("cost", node.keys()):
        for key in ("energy", "tip", "control"):
            if key in node:
                _checks.nonnegative(key, node[key])
        if name == "swingup":
            lqr_q = _weights("cost.lqr_q", node.lqr_q, nx, f"one per state {states}")
            state = _weights("cost.state", node.state, nx, f"one per state {states}")
            _checks.positive("lqr_r", node.lqr_r)
            _checks.positive("cap", node.cap)
            return swingup_cost(model, node.energy, node.tip, node.control, lqr_q, node.lqr_r, node.cap, state)
        default = [1.0 if i in model.velocity_index else 10.0 for i in range(nx)]
        state = _weights("cost.state", node.state, nx, f"one per state {states}") or default
        terminal = _weights("cost.terminal", node.terminal, nx, f"one per state {states}")
        wrap = node.get("wrap", True)
        cost = QuadraticState(model, state, wrap=wrap)
        if node.control > 0:
            cost = cost + ControlQuadratic(model.nu, 2.0 * node.control, model.dtype, model.device)
        return cost + QuadraticState(model, terminal, stage="terminal", wrap=wrap) if terminal is not None else cost


def build_function_cost(node: DictConfig, model: ControlAffineSystem) -> Cost:
    """``cost.name=function``: :class:`FunctionCost` of the functions named by ``cost.running`` and ``cost.terminal``
    (import paths, through Hydra's ``get_method``), each called once at the model's start state before any
    rollout, so that a function that cannot be imported, or returns another shape, is refused in one line."""
    from hydra.utils import get_method

    found = {}
    for key in ("running", "terminal"):
        path = node.get(key)
        if path is None:
            continue
        try:
            found[key] = get_method(str(path))
        except Exception as err:  # noqa: BLE001 - Hydra's ImportError or ValueError, said in one line
            raise _error(f"cost.{key}={path} is not accepted: {err}; the import path of a function "
                         "(package.module.function) that the app can import is") from err
    if not found:
        raise _error("cost.running=None is not accepted with cost=function: the import path of q(x, u) -> (...) "
                     "(package.module.function) is required (or cost.terminal, phi(x) -> (...))")
    cost = FunctionCost(running=found.get("running"), terminal=found.get("terminal"))
    x = model.hanging().expand(2, model.nx)
    u = torch.zeros(2, model.nu, dtype=model.dtype, device=model.device)
    for key, call in (("running", lambda: cost.running(x, u)), ("terminal", lambda: cost.terminal(x))):
        if key not in found:
            continue
        try:
            call()
        except Exception as err:  # noqa: BLE001 - whatever it raises, before any rollout
            raise _error(f"cost.{key}={node[key]} is not accepted: at the start state {type(err).__name__}: "
                         f"{err}") from err
    return cost


def build_reach_cost(node: DictConfig, model: ControlAffineSystem, system: str) -> Cost:
    """``cost.name=reach``: :func:`reach_cost` of a URDF arm; a torque-controlled arm's among spherical
    ``obstacles`` with ``collision`` times the links' soft contact cost (:class:`ArmCollisionCost`)."""
    if not isinstance(model, (KinematicArm, RigidBodySystem)):
        arms = ", ".join(n for n, c in SYSTEMS.items() if issubclass(c, (KinematicArm, RigidBodySystem)))
        raise _error(f"cost.name='reach' is not accepted with system={system}: a URDF arm ({arms}) is")
    target = list(node.target)
    if len(target) not in (2, 3) or not all(math.isfinite(v) for v in target):
        raise _error(f"cost.target={target} is not accepted: 2 (plane x, y) or 3 (world x, y, z) finite numbers are")
    with keyed("cost", node.keys()):
        for key in ("terminal", "control", "limits"):
            _checks.nonnegative(key, node[key])
        _checks.positive("tolerance", node.tolerance)
        _checks.nonnegative("velocity", node.velocity)
        _checks.nonnegative("running", node.running)
        cost = reach_cost(model, target, node.terminal, node.control, node.limits, node.velocity, node.running,
                          node.distance)
    if not node.obstacles:
        return cost
    if not isinstance(model, RigidBodySystem):
        torque = ", ".join(n for n, c in SYSTEMS.items() if issubclass(c, RigidBodySystem))
        raise _error(f"cost.obstacles={OmegaConf.to_container(node.obstacles)} is not accepted with system={system}: "
                     f"an arm with the collision shapes of its URDF ({torque}) is")
    with keyed("cost", node.keys()):
        _checks.nonnegative("collision", node.collision)
        _checks.positive("margin", node.margin)
        spheres = Spheres(OmegaConf.to_container(node.obstacles))
    return cost + node.collision * ArmCollisionCost(model, spheres, margin=node.margin)
