"""What an episode achieved: success and swing-up time (docs/design.md), energy, effort, smoothness, timing;
a vehicle's in :mod:`torch_mppi.vehicle_metrics`.

Two rules say whether a state is up. The strict one, :func:`balanced_mask`, behind ``success`` and
``swingup_time``: every joint angle within ``angle_tol`` of the system's upright (errors wrapped to
``[-pi, pi)``) and every joint's rate within ``velocity_tol``. The tip-height one, :func:`upright_mask`, behind
``success_tip`` and ``swingup_time_tip``: the tip at ``>= 0.95`` of its largest height. Either way an episode
succeeds when the rule holds over the whole last :data:`HOLD_SECONDS`.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from torch_mppi.benchmark import time_of
from torch_mppi.sim import Episode
from torch_mppi.systems.base import ControlAffineSystem

UPRIGHT_FRACTION = 0.95  # upright (tip rule): tip height >= 0.95 of its maximum
HOLD_SECONDS = 1.0  # success: up over the whole last second
ANGLE_TOL = 0.3  # balanced (strict rule): every joint angle within 0.3 rad of the upright (sim.success.angle_tol)
VELOCITY_TOL = 2.0  # and every joint's rate within 2 rad/s (sim.success.velocity_tol)
HF_CUTOFF_HZ = 5.0  # the control's spectrum above this frequency counts as high-frequency (chatter)
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def check_tolerances(angle_tol: float, velocity_tol: float) -> tuple[float, float]:
    """The strict rule's tolerances, checked: ``angle_tol`` in ``(0, pi]`` (rad), ``velocity_tol`` a finite number
    ``> 0`` (rad/s)."""
    def number(x: object) -> bool:
        return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)

    if not number(angle_tol) or not 0 < angle_tol <= math.pi:
        raise ValueError(f"angle_tol={angle_tol!r} is not accepted: it must be a number in (0, pi] (radians)")
    if not number(velocity_tol) or velocity_tol <= 0:
        raise ValueError(f"velocity_tol={velocity_tol!r} is not accepted: it must be a finite number > 0 (rad/s)")
    return float(angle_tol), float(velocity_tol)


def balance_components(system: ControlAffineSystem) -> tuple[list[int], list[int]]:
    """The state components the strict rule checks: ``(angles, rates)``, the joint angles (the generalized
    positions that are angles; every angle of a state without velocities) and their rates.

    Cart-pole ``[x, xdot, theta, thetadot]``: ``([2], [3])``, the cart's position and velocity are free;
    acrobot and two-link arm ``[q1, q1dot, q2, q2dot]``: ``([0, 2], [1, 3])``; pendulum: ``([0], [1])``.
    """
    positions = system.position_index or tuple(i for i in range(system.nx) if i not in system.velocity_index)
    angles = [i for i in positions if system.angle_mask[i]]
    rates = [v for p, v in zip(system.position_index, system.velocity_index) if system.angle_mask[p]]
    return angles, rates


def balanced_mask(system: ControlAffineSystem, states: Tensor, angle_tol: float = ANGLE_TOL,
                  velocity_tol: float = VELOCITY_TOL) -> Tensor:
    """Whether each state is balanced at the top, ``(..., nx)`` -> ``(...)`` bool: every joint angle within
    ``angle_tol`` of ``system.upright()`` (:meth:`~ControlAffineSystem.state_error`, wrapped to ``[-pi, pi)``)
    and every joint's rate within ``velocity_tol`` (:func:`balance_components`)."""
    angle_tol, velocity_tol = check_tolerances(angle_tol, velocity_tol)
    angles, rates = balance_components(system)
    error = system.state_error(states, system.upright().to(states)).abs()
    ok = torch.ones(states.shape[:-1], dtype=torch.bool, device=states.device)
    if angles:
        ok &= (error[..., angles] <= angle_tol).all(-1)
    if rates:
        ok &= (error[..., rates] <= velocity_tol).all(-1)
    return ok & torch.isfinite(states).all(-1)


def upright_mask(system: ControlAffineSystem, states: Tensor) -> Tensor:
    """Whether each state's tip is up, ``h(x) >= 0.95 max h``: ``(..., nx)`` -> ``(...)`` bool."""
    return system.tip_height(states) >= UPRIGHT_FRACTION * system.max_tip_height


def settled_time(mask: Tensor, time: Tensor) -> Tensor:
    """The earliest time from which ``mask (..., T + 1)`` holds until the end, ``(...)``; NaN where the last state
    is outside."""
    n = mask.shape[-1]  # the first state of the final run: after the last state outside
    idx = torch.arange(n, device=mask.device).expand_as(mask)
    first_in = torch.where(~mask, idx, torch.full_like(idx, -1)).amax(-1) + 1
    t = time.to(mask.device)
    return torch.cat((t, t.new_full((1,), float("nan"))))[first_in]


def held(t_in: Tensor, duration: float) -> Tensor:
    """Success: settled (``t_in`` from :func:`settled_time`) at least :data:`HOLD_SECONDS` before the end."""
    return torch.isfinite(t_in) & (t_in <= duration - HOLD_SECONDS + 1e-9)


def swingup_time(system: ControlAffineSystem, episode: Episode, angle_tol: float = ANGLE_TOL,
                 velocity_tol: float = VELOCITY_TOL) -> Tensor:
    """Earliest time from which the system stays balanced (:func:`balanced_mask`) until the end, ``(...)``; NaN
    if it ends outside."""
    return settled_time(balanced_mask(system, episode.states, angle_tol, velocity_tol), episode.time)


def tip_swingup_time(system: ControlAffineSystem, episode: Episode) -> Tensor:
    """Earliest time from which the tip stays up (:func:`upright_mask`) until the end, ``(...)``; NaN if it ends
    down."""
    return settled_time(upright_mask(system, episode.states), episode.time)


def high_frequency_share(u: Tensor, dt: float, cutoff_hz: float = HF_CUTOFF_HZ) -> Tensor:
    """Share of the power of ``u (..., T, nu)`` (mean removed) above ``cutoff_hz``, summed over channels: ``(...)``.

    The one-sided periodogram ``|rfft(u - mean u)|^2`` over time; 0 where the control is constant.
    """
    centred = u - u.mean(dim=-2, keepdim=True)
    power = torch.fft.rfft(centred.to(torch.float64), dim=-2).abs().square().sum(-1)  # (..., T // 2 + 1)
    freqs = torch.fft.rfftfreq(u.shape[-2], d=dt).to(power.device)
    total = power.sum(-1)
    high = power[..., freqs > cutoff_hz].sum(-1)
    return torch.where(total > 0, high / total.clamp(min=1e-300), torch.zeros_like(total))


def evaluate(system: ControlAffineSystem, episode: Episode, num_samples: int | None = None,
             angle_tol: float = ANGLE_TOL, velocity_tol: float = VELOCITY_TOL) -> dict[str, Tensor | float]:
    """The metrics of an episode (entries have the episode batch shape).

    - ``success``: balanced (:func:`balanced_mask` with ``angle_tol`` rad and ``velocity_tol`` rad/s) over the
      whole last second; ``swingup_time`` (s), the earliest time from which it stays balanced, NaN where it ends
      outside;
    - ``success_tip``, ``swingup_time_tip``: the same by the tip-height rule (:func:`upright_mask`);
      ``angle_tol`` and ``velocity_tol``: the tolerances used;
    - ``time_upright``: total time (s) the state after a step has its tip up, wherever in the episode;
    - ``energy``: ``int |u . qdot_actuated| dt`` (J), with the applied control;
    - ``effort``: ``int |u|^2 dt``; ``smoothness``: std of successive command differences;
    - ``control_rate``: mean ``|du/dt|`` of the commands (units of u per s, mean over time and channels);
    - ``control_hf_share``: share of the commands' power above :data:`HF_CUTOFF_HZ` (:func:`high_frequency_share`);
    - ``peak_u``: largest ``|u|`` the controller commanded;
    - ``ess_share``: mean effective sample size of the updates over ``num_samples`` (K), when K is given and the
      episode has the ``ess`` diagnostic;
    - ``cost``: summed running cost times dt; ``final_state``;
    - ``compute_ms_p50``/``p95`` per command and ``realtime_factor`` (simulated / compute time).

    Raises:
        ValueError: a tolerance that is not accepted (:func:`check_tolerances`), before anything is computed.
    """
    angle_tol, velocity_tol = check_tolerances(angle_tol, velocity_tol)
    dt = episode.dt
    t_up = swingup_time(system, episode, angle_tol, velocity_tol)
    t_tip = tip_swingup_time(system, episode)
    duration = float(episode.time[-1])
    velocities = system.actuated_velocity(episode.states[..., :-1, :])
    power = (episode.applied * velocities).sum(-1).abs()
    diffs = episode.commands.diff(dim=-2)
    ct = episode.compute_time
    commands = episode.commands
    extra: dict[str, Tensor] = {}
    ess = episode.diagnostics.get("ess")
    if num_samples is not None and ess is not None and ess.shape[-1] > 0:
        extra["ess_share"] = ess.to(torch.float64).mean(-1) / num_samples
    return {
        "success": held(t_up, duration),
        "swingup_time": t_up,
        "success_tip": held(t_tip, duration),
        "swingup_time_tip": t_tip,
        "angle_tol": angle_tol,
        "velocity_tol": velocity_tol,
        "time_upright": upright_mask(system, episode.states[..., 1:, :]).sum(-1) * dt,
        "peak_u": commands.abs().amax((-1, -2)) if commands.shape[-2] else torch.zeros(commands.shape[:-2]),
        "control_rate": diffs.abs().mean((-1, -2)) / dt if diffs.shape[-2] else torch.zeros(commands.shape[:-2]),
        "control_hf_share": high_frequency_share(commands, dt),
        **extra,
        "energy": power.sum(-1) * dt,
        "effort": (episode.applied**2).sum((-1, -2)) * dt,
        "smoothness": diffs.std(dim=-2).mean(-1) if diffs.shape[-2] > 1 else torch.zeros(()),
        "cost": episode.costs.sum(-1) * dt,
        "final_state": episode.states[..., -1, :],
        "compute_ms_p50": float(ct.quantile(0.5) * 1e3) if ct.numel() else float("nan"),
        "compute_ms_p95": float(ct.quantile(0.95) * 1e3) if ct.numel() else float("nan"),
        "realtime_factor": duration / float(ct.sum()) if ct.numel() and float(ct.sum()) > 0 else float("inf"),
    }


def evaluate_reach(system: ControlAffineSystem, episode: Episode, target: Tensor, tolerance: float) -> dict:
    """Reaching metrics of a URDF arm (``system.end_effector``): ``target`` a world ``(3,)`` or plane ``(2,)`` point.

    - ``success``: the end effector within ``tolerance`` of the target over the whole last second;
    - ``reach_time``: the earliest time from which it stays within (NaN if it ends outside);
    - ``final_distance``, ``min_distance`` (m).
    """
    target = torch.as_tensor(target, dtype=episode.states.dtype, device=episode.states.device)
    if target.shape[-1] == 2:
        target = torch.stack((target[..., 0], torch.zeros_like(target[..., 0]), target[..., 1]), dim=-1)
    distance = (system.end_effector(episode.states) - target).norm(dim=-1)  # (..., T + 1)
    reach_time = settled_time(distance <= tolerance, episode.time)
    return {
        "success": held(reach_time, float(episode.time[-1])),
        "reach_time": reach_time,
        "final_distance": distance[..., -1],
        "min_distance": distance.amin(-1),
    }


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95% for ``z = 1.96``); ``(0, 1)`` when ``n = 0``."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_interval(values, level: float = 0.95, resamples: int = BOOTSTRAP_RESAMPLES,
                       seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """Percentile bootstrap interval of the median of ``values`` (a 1-D sample): ``resamples`` draws of
    ``len(values)`` with replacement from ``numpy.random.default_rng(seed)``, the ``(1 - level) / 2`` and
    ``(1 + level) / 2`` percentiles of their medians. ``(nan, nan)`` for an empty sample."""
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size == 0:
        return math.nan, math.nan
    if not 0.0 < level < 1.0:
        raise ValueError(f"level={level} is not accepted: a number in (0, 1) is accepted")
    if resamples < 1:
        raise ValueError(f"resamples={resamples} is not accepted: an integer >= 1 is accepted")
    rng = np.random.default_rng(seed)
    medians = np.median(x[rng.integers(0, x.size, size=(resamples, x.size))], axis=1)
    lo, hi = np.percentile(medians, [50.0 * (1.0 - level), 50.0 * (1.0 + level)])
    return float(lo), float(hi)



def success_and_time(metrics: dict, time: str) -> dict[str, object]:
    """The head of a batch's summary: ``episodes``, ``successes``, ``success`` and its Wilson interval
    (``success_ci95``), and ``metrics[time]``'s median over the successful episodes with its bootstrap interval
    (``{time}``, ``{time}_ci95``; NaN when none succeeded)."""
    success = torch.as_tensor(metrics["success"]).flatten()
    n, k = success.numel(), int(success.sum())
    times = torch.as_tensor(metrics[time]).flatten()[success].double().cpu().numpy()
    return {
        "episodes": n,
        "successes": k,
        "success": k / n,
        "success_ci95": list(wilson_interval(k, n)),
        time: float(np.median(times)) if k else float("nan"),
        f"{time}_ci95": list(bootstrap_interval(times)),
    }

PER_EPISODE = (
    "success", "swingup_time", "success_tip", "swingup_time_tip", "time_upright", "energy", "effort", "smoothness",
    "control_rate", "control_hf_share", "peak_u", "ess_share", "cost", "final_state",
)  # fmt: skip
MEANS = ("time_upright", "energy", "effort", "smoothness", "control_rate", "control_hf_share", "ess_share", "cost")


def tuning_objective(metrics: dict) -> float:
    """One number to maximise when tuning (``objective=success`` in the app): the (strict) success rate first,
    then the task's time. ``success - (0.8 / E) * t / duration - (0.1 / E) * (1 - progress)`` with ``t`` the
    median time of the successful episodes (the swing-up's, or a vehicle's arrival, lap or finish, an arm's
    reach: :func:`torch_mppi.benchmark.time_of`; ``duration`` when none succeeded), ``E`` the number of
    episodes and ``progress`` the mean share of the task done where the task counts one (the gates passed; 1
    otherwise): the two terms together stay below one episode's share of the success rate (``1 / E``), so one
    more success always outranks any time or progress, and between equal rates the faster (then the further)
    preset wins.
    """
    episodes = int(metrics.get("episodes") or 1)
    duration = float(metrics["duration"])
    t = metrics.get(time_of(metrics)[0])
    t = duration if t is None or not math.isfinite(float(t)) else min(float(t), duration)
    progress = min(max(float(metrics.get("progress", 1.0)), 0.0), 1.0)
    return float(metrics["success"]) - (0.8 / episodes) * t / duration - (0.1 / episodes) * (1.0 - progress)


def _rate(metrics: dict[str, Tensor | float], suffix: str) -> dict[str, object]:
    """``successes``, ``success``, ``success_ci95`` and the swing-up time's median, interval and worst over the
    successful episodes, by the rule of ``success<suffix>`` / ``swingup_time<suffix>``."""
    success = torch.as_tensor(metrics["success" + suffix]).flatten()
    n, k = success.numel(), int(success.sum())
    times = torch.as_tensor(metrics["swingup_time" + suffix]).flatten()[success].double().cpu().numpy()
    return {
        "successes" + suffix: k,
        "success" + suffix: k / n,
        "success" + suffix + "_ci95": list(wilson_interval(k, n)),
        "swingup_time" + suffix: float(np.median(times)) if k else float("nan"),
        "swingup_time" + suffix + "_ci95": list(bootstrap_interval(times)),
        "swingup_time" + suffix + "_worst": float(times.max()) if k else float("nan"),
    }


def aggregate(metrics: dict[str, Tensor | float]) -> dict[str, object]:
    """Summary of a batch of episodes from :func:`evaluate`'s per-episode entries (batch shape ``(E,)``).

    ``success``: the success rate, with its Wilson 95% interval ``success_ci95``; ``swingup_time``: the median
    over the successful episodes, with its bootstrap 95% interval ``swingup_time_ci95``
    (:func:`bootstrap_interval`; ``swingup_time_worst`` their maximum); the same with the suffix ``_tip``
    (``successes_tip``, ``success_tip``, ``success_tip_ci95``, ``swingup_time_tip``, ...) where the tip-height
    rule's entries are present; the entries of :data:`MEANS` that are present: means over the episodes;
    ``peak_u``: the largest over the episodes; ``per_episode``: every entry of :data:`PER_EPISODE` per episode.
    """
    n = torch.as_tensor(metrics["success"]).numel()
    out: dict[str, object] = {"episodes": n, **_rate(metrics, "")}
    if "success_tip" in metrics and "swingup_time_tip" in metrics:
        out.update(_rate(metrics, "_tip"))
    out["per_episode"] = {name: metrics[name] for name in PER_EPISODE if name in metrics}
    for name in MEANS:
        if name in metrics:
            out[name] = float(torch.as_tensor(metrics[name], dtype=torch.float64).mean())
    if "peak_u" in metrics:
        out["peak_u"] = float(torch.as_tensor(metrics["peak_u"], dtype=torch.float64).max())
    return out
