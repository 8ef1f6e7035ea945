"""What a vehicle's episode achieved: a navigation's arrival, collisions and clearance, a race's lap time and
track-limit violations, a flight's passages through gates and touches of their frames; aggregated over a batch
of episodes with the same intervals as the swing-ups' (:func:`torch_mppi.metrics.wilson_interval`,
:func:`~torch_mppi.metrics.bootstrap_interval`)."""

from __future__ import annotations

import torch
from torch import Tensor

from torch_mppi.metrics import held, settled_time, success_and_time, wilson_interval
from torch_mppi.sim import Episode
from torch_mppi.worlds.gates import passages


def evaluate_navigation(episode: Episode, world, goal, tolerance: float, robot_radius: float) -> dict[str, Tensor]:
    """Navigation metrics of a vehicle whose position is the state's ``(x, y)``, among ``world``'s obstacles
    (anything with ``clearance(px, py)``, read exactly, not through the controller's costmap):

    - ``success``: within ``tolerance`` (m) of ``goal`` over the whole last second, and no collision;
    - ``arrival_time``: the earliest time from which it stays within (NaN if it ends outside);
    - ``collisions``: contacts, each entry of the robot's disc (radius ``robot_radius``) into an obstacle;
      ``collided``: whether there was one; ``min_clearance``: the smallest gap between the robot's edge and an
      obstacle (m, negative where it went in);
    - ``final_distance`` (m) to the goal and ``path_length`` (m).
    """
    states = episode.states
    px, py = states[..., 0], states[..., 1]  # (..., T + 1)
    g = torch.as_tensor(goal, dtype=states.dtype, device=states.device)
    distance = torch.hypot(px - g[0], py - g[1])
    gap = world.clearance(px, py) - robot_radius
    inside = gap < 0
    contacts = inside[..., 0].to(torch.int64) + (inside[..., 1:] & ~inside[..., :-1]).sum(-1)
    arrival = settled_time(distance <= tolerance, episode.time)
    steps = torch.hypot(px.diff(dim=-1), py.diff(dim=-1))
    return {
        "success": held(arrival, float(episode.time[-1])) & (contacts == 0),
        "arrival_time": arrival,
        "collisions": contacts,
        "collided": contacts > 0,
        "min_clearance": gap.amin(-1),
        "final_distance": distance[..., -1],
        "path_length": steps.sum(-1),
    }


NAVIGATION_PER_EPISODE = ("success", "arrival_time", "collisions", "min_clearance", "final_distance", "path_length")


def aggregate_navigation(metrics: dict[str, Tensor]) -> dict[str, object]:
    """Summary of a batch of navigation episodes (:func:`evaluate_navigation`): ``successes``, ``success`` and its
    Wilson 95% interval; ``arrival_time``, the median over the successful episodes, with its bootstrap interval;
    ``collision_episodes``, ``collision_rate`` (the share of episodes with a collision) and its Wilson interval;
    ``collisions`` (the mean count), ``min_clearance`` (the smallest), ``path_length`` (the mean) and every
    episode's own values in ``per_episode``."""
    head = success_and_time(metrics, "arrival_time")
    n = head["episodes"]
    hit = int(torch.as_tensor(metrics["collided"]).sum())
    return {
        **head,
        "collision_episodes": hit,
        "collision_rate": hit / n,
        "collision_rate_ci95": list(wilson_interval(hit, n)),
        "collisions": float(torch.as_tensor(metrics["collisions"], dtype=torch.float64).mean()),
        "min_clearance": float(torch.as_tensor(metrics["min_clearance"]).min()),
        "final_distance": float(torch.as_tensor(metrics["final_distance"], dtype=torch.float64).mean()),
        "path_length": float(torch.as_tensor(metrics["path_length"], dtype=torch.float64).mean()),
        "per_episode": {name: metrics[name] for name in NAVIGATION_PER_EPISODE},
    }


def evaluate_race(episode: Episode, track, margin: float) -> dict[str, Tensor]:
    """Race metrics of a car whose position is the state's ``(x, y)`` on ``track``
    (:class:`~torch_mppi.worlds.track.Track`), the car's edge ``margin`` (m) from its centre:

    - ``laps``: the progress along the centre line over the episode, in laps (from the unwrapped progress);
    - ``lap_time``: the time the first lap is complete (NaN if none); ``success``: a lap, and no violation;
    - ``violations``: track-limit violations, each time the car's edge leaves the track (``|lateral| >
      width / 2 - margin``); ``max_lateral``: the largest offset from the centre line (m).
    """
    states = episode.states
    s, lateral, _ = track.project(states[..., 0], states[..., 1])  # (..., T + 1)
    half = track.length / 2
    step = torch.remainder(s.diff(dim=-1) + half, track.length) - half  # (a step across the line: small)
    done = torch.cat((torch.zeros_like(s[..., :1]), step.cumsum(-1)), -1)  # (..., T + 1) m since the start
    lapped = done >= track.length
    first = torch.where(lapped.any(-1), lapped.to(torch.int64).argmax(-1), torch.full(s.shape[:-1], -1))
    t = episode.time.to(states.device)
    lap_time = torch.where(first >= 0, t[first.clamp(min=0)], torch.full(s.shape[:-1], float("nan"), dtype=t.dtype))
    out = lateral.abs() > 0.5 * track.width - margin
    violations = out[..., 0].to(torch.int64) + (out[..., 1:] & ~out[..., :-1]).sum(-1)
    return {
        "success": torch.isfinite(lap_time) & (violations == 0),
        "lap_time": lap_time,
        "laps": done[..., -1] / track.length,
        "violations": violations,
        "max_lateral": lateral.abs().amax(-1),
    }


RACE_PER_EPISODE = ("success", "lap_time", "laps", "violations", "max_lateral")


def aggregate_race(metrics: dict[str, Tensor]) -> dict[str, object]:
    """Summary of a batch of race episodes (:func:`evaluate_race`): ``successes``, ``success`` and its Wilson
    interval; ``lap_time``: the median of the successful episodes' with its bootstrap interval; ``violation_episodes``
    and ``violations`` (the mean count); ``laps`` (the mean); every episode's own values in ``per_episode``."""
    head = success_and_time(metrics, "lap_time")
    return {
        **head,
        "violation_episodes": int((torch.as_tensor(metrics["violations"]) > 0).sum()),
        "violations": float(torch.as_tensor(metrics["violations"], dtype=torch.float64).mean()),
        "laps": float(torch.as_tensor(metrics["laps"], dtype=torch.float64).mean()),
        "max_lateral": float(torch.as_tensor(metrics["max_lateral"]).max()),
        "per_episode": {name: metrics[name] for name in RACE_PER_EPISODE},
    }


def evaluate_gates(episode: Episode, gates, robot_radius: float) -> dict[str, Tensor]:
    """Gate metrics of a flight whose position is the state's ``(x, y, z)`` through ``gates``
    (:class:`~torch_mppi.worlds.gates.Gates`), the robot a sphere of radius ``robot_radius``:

    - ``gates_passed``: how many gates were passed in order (:func:`~torch_mppi.worlds.gates.passages`: the plane
      crossed inside the opening, after the gate before); ``finish_time``: when the last one was (NaN if not);
    - ``frame_hits``: touches of a frame, each entry of the sphere into one; ``min_frame_clearance`` (m);
    - ``success``: every gate passed in order and no frame touched; ``progress``: the share of the gates passed.
    """
    states = episode.states
    passed, at = passages(states, episode.time, gates)
    g = gates.to(torch.float64)
    p = states[..., :3].double()
    gap = g.frame_clearance(p[..., 0], p[..., 1], p[..., 2]) - robot_radius  # (..., T + 1)
    inside = gap < 0
    hits = inside[..., 0].to(torch.int64) + (inside[..., 1:] & ~inside[..., :-1]).sum(-1)
    count = passed.sum(-1)
    return {
        "success": (count == gates.count) & (hits == 0),
        "finish_time": at[..., -1],
        "gates_passed": count,
        "progress": count.double() / gates.count,
        "frame_hits": hits,
        "min_frame_clearance": gap.amin(-1),
    }


GATES_PER_EPISODE = ("success", "finish_time", "gates_passed", "frame_hits", "min_frame_clearance")


def aggregate_gates(metrics: dict[str, Tensor]) -> dict[str, object]:
    """Summary of a batch of flights (:func:`evaluate_gates`): ``successes``, ``success`` and its Wilson interval;
    ``finish_time``: the median of the successful episodes' with its bootstrap interval; ``frame_episodes`` (those
    that touched a frame) and ``frame_hits`` (the mean count); ``gates_passed`` and ``progress`` (the share of the
    gates passed), the means; every episode's own values in ``per_episode``."""
    head = success_and_time(metrics, "finish_time")
    return {
        **head,
        "frame_episodes": int((torch.as_tensor(metrics["frame_hits"]) > 0).sum()),
        "frame_hits": float(torch.as_tensor(metrics["frame_hits"], dtype=torch.float64).mean()),
        "gates_passed": float(torch.as_tensor(metrics["gates_passed"], dtype=torch.float64).mean()),
        "progress": float(torch.as_tensor(metrics["progress"], dtype=torch.float64).mean()),
        "min_frame_clearance": float(torch.as_tensor(metrics["min_frame_clearance"]).min()),
        "per_episode": {name: metrics[name] for name in GATES_PER_EPISODE},
    }
