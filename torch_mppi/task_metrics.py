"""What a run measures beyond the swing-up metrics of :func:`torch_mppi.metrics.evaluate`, by its task (the cost's
name): a URDF arm's reach, a vehicle's arrival among obstacles, its lap round a track, the quadrotor's flight through
gates. Each task's metrics are aggregated over a batch of episodes, and the swing-up entries, which such a task
does not have, are None (:data:`SWINGUP_ONLY`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from torch_mppi.arm_metrics import aggregate_arm_reach, evaluate_arm_reach
from torch_mppi.vehicle_metrics import (
    aggregate_gates,
    aggregate_navigation,
    aggregate_race,
    evaluate_gates,
    evaluate_navigation,
    evaluate_race,
)
from torch_mppi.worlds.spheres import Spheres


def task_metrics(node: DictConfig, built: Any, episode: Any) -> dict[str, Any]:
    """The metrics of the task of cost ``node`` (``cfg.cost``) for the run ``built``
    (:class:`torch_mppi.build.Built`) and its ``episode``; ``{}`` for a swing-up or a quadratic cost."""
    cost = built.cost
    if node.name == "reach":  # a URDF arm: success is reaching the target (and no contact), there is no swing-up
        return reach_metrics(built, episode, node)
    if node.name == "navigation":  # a vehicle to a goal among obstacles: arrival and collisions
        found = evaluate_navigation(episode, cost.world, cost.goal, node.tolerance, cost.robot_radius)
        return vehicle_metrics(found, aggregate_navigation, episode)
    if node.name in ("race", "costmap_track"):  # round a track: lap time and exits from it
        return vehicle_metrics(evaluate_race(episode, cost.track, cost.margin), aggregate_race, episode)
    if node.name == "gates":  # the quadrotor through gates: the passages, the time and the frames touched
        return vehicle_metrics(evaluate_gates(episode, cost.gates, cost.robot_radius), aggregate_gates, episode)
    return {}


SWINGUP_ONLY = ("swingup_time", "swingup_time_ci95", "swingup_time_worst", "success_tip", "successes_tip",
                "success_tip_ci95", "swingup_time_tip", "swingup_time_tip_ci95", "swingup_time_tip_worst", "angle_tol",
                "velocity_tol", "time_upright")


def reach_metrics(built: Any, episode: Any, node: DictConfig) -> dict[str, Any]:
    """:func:`~torch_mppi.arm_metrics.evaluate_arm_reach` at the cost's target, among its obstacles (if any),
    aggregated over a batch; the swing-up entries are None (of a batch, all of :data:`SWINGUP_ONLY`)."""
    target = torch.tensor(list(node.target), dtype=episode.states.dtype)
    spheres = Spheres(OmegaConf.to_container(node.obstacles)) if node.get("obstacles") else None
    found = evaluate_arm_reach(built.model, episode, target, node.tolerance, spheres)
    if episode.states.ndim > 2:
        return {**dict.fromkeys(SWINGUP_ONLY), **found, **aggregate_arm_reach(found)}
    return {**dict.fromkeys(("swingup_time", "success_tip", "swingup_time_tip", "angle_tol", "velocity_tol")), **found}


def vehicle_metrics(found: dict[str, Any], aggregate: Callable[[dict], dict], episode: Any) -> dict[str, Any]:
    """A vehicle's episode metrics ``found`` (:mod:`torch_mppi.vehicle_metrics`), with their ``aggregate`` over a
    batch of episodes; the swing-up entries (:data:`SWINGUP_ONLY`) are None."""
    if episode.states.ndim > 2:
        found = {**found, **aggregate(found)}
    return {**dict.fromkeys(SWINGUP_ONLY), **found}
