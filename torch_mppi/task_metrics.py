"""What a run measures beyond the swing-up metrics of :func:`torch_mppi.metrics.evaluate`, by its task (the cost's
name): a URDF arm's reach, a vehicle's arrival among obstacles, its lap round a track, the quadrotor's flight through
gates. Each task's metrics are aggregated over a batch of episodes, and the swing-up entries, which such a task
does not have, are None (:data:`SWINGUP_ONLY`).
"""

from __future__ import annotations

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
    if node.name == "reach":  # a URDF arm: success is reaching the target (and no contact), there is no swing-up
        return reach_metrics(built, episode, node)
    if node.name == "navigation":  # a vehicle to a goal among obstacles: arrival and collisions, no swing-up
        return navigation_metrics(built, episode, node.tolerance)
    if node.name in ("race", "costmap_track"):  # round a track: lap time and exits from it
        return race_metrics(built, episode)
    if node.name == "gates":  # the quadrotor through gates: the passages, the time and the frames touched
        return gates_metrics(built, episode)
    return {}


SWINGUP_ONLY = ("swingup_time", "swingup_time_ci95", "swingup_time_worst", "success_tip", "successes_tip",
                "success_tip_ci95", "swingup_time_tip", "swingup_time_tip_ci95", "swingup_time_tip_worst", "angle_tol",
                "velocity_tol", "time_upright")


def reach_metrics(built: Any, episode, node) -> dict[str, Any]:
    """:func:`~torch_mppi.arm_metrics.evaluate_arm_reach` at the cost's target, among its obstacles (if any),
    aggregated over a batch; the swing-up entries are None (of a batch, all of :data:`SWINGUP_ONLY`)."""
    target = torch.tensor(list(node.target), dtype=episode.states.dtype)
    spheres = Spheres(OmegaConf.to_container(node.obstacles)) if node.get("obstacles") else None
    found = evaluate_arm_reach(built.model, episode, target, node.tolerance, spheres)
    if episode.states.ndim > 2:
        return {**dict.fromkeys(SWINGUP_ONLY), **found, **aggregate_arm_reach(found)}
    return {**dict.fromkeys(("swingup_time", "success_tip", "swingup_time_tip", "angle_tol", "velocity_tol")), **found}


def navigation_metrics(built: Any, episode, tolerance: float) -> dict[str, Any]:
    """:func:`~torch_mppi.metrics.evaluate_navigation` of the run's world (its cost's), aggregated over a batch;
    the swing-up entries (:data:`SWINGUP_ONLY`) are None."""
    cost = built.cost
    found = evaluate_navigation(episode, cost.world, cost.goal, tolerance, cost.robot_radius)
    if episode.states.ndim > 2:
        found = {**found, **aggregate_navigation(found)}
    return {**dict.fromkeys(SWINGUP_ONLY), **found}


def race_metrics(built: Any, episode) -> dict[str, Any]:
    """:func:`~torch_mppi.vehicle_metrics.evaluate_race` on the run's track, aggregated over a batch; the swing-up
    entries are None."""
    found = evaluate_race(episode, built.cost.track, built.cost.margin)
    if episode.states.ndim > 2:
        found = {**found, **aggregate_race(found)}
    return {**dict.fromkeys(SWINGUP_ONLY), **found}


def gates_metrics(built: Any, episode) -> dict[str, Any]:
    """:func:`~torch_mppi.vehicle_metrics.evaluate_gates` of the run's gates, aggregated over a batch; the swing-up
    entries are None."""
    found = evaluate_gates(episode, built.cost.gates, built.cost.robot_radius)
    if episode.states.ndim > 2:
        found = {**found, **aggregate_gates(found)}
    return {**dict.fromkeys(SWINGUP_ONLY), **found}
