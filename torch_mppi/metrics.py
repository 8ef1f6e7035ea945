"""What an episode achieved: success and swing-up time (docs/design.md), energy, effort, smoothness, timing."""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from torch_mppi.sim import Episode
from torch_mppi.systems.base import ControlAffineSystem

UPRIGHT_FRACTION = 0.95  # upright: tip height >= 0.95 of its maximum
HOLD_SECONDS = 1.0  # success: upright over the whole last second
HF_CUTOFF_HZ = 5.0  # the control's spectrum above this frequency counts as high-frequency (chatter)
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def upright_mask(system: ControlAffineSystem, states: Tensor) -> Tensor:
    """Whether each state is upright, ``h(x) >= 0.95 max h``: ``(..., nx)`` -> ``(...)`` bool."""
    return system.tip_height(states) >= UPRIGHT_FRACTION * system.max_tip_height


def swingup_time(system: ControlAffineSystem, episode: Episode) -> Tensor:
    """Earliest time from which the system stays upright until the end, ``(...)``; NaN if it ends down."""
    up = upright_mask(system, episode.states)  # (..., T + 1)
    # index of the first state of the final upright run: after the last non-upright state
    n = up.shape[-1]
    idx = torch.arange(n, device=up.device).expand_as(up)
    last_down = torch.where(~up, idx, torch.full_like(idx, -1)).amax(-1)
    first_up = last_down + 1
    t = episode.time.to(up.device)
    t_ext = torch.cat((t, t.new_full((1,), float("nan"))))
    return t_ext[first_up]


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


def evaluate(system: ControlAffineSystem, episode: Episode, num_samples: int | None = None
             ) -> dict[str, Tensor | float]:
    """The metrics of an episode (entries have the episode batch shape).

    - ``success``: upright over the whole last second; ``swingup_time`` (s), NaN where not upright at the end;
    - ``time_upright``: total time (s) the state after a step is upright, wherever in the episode;
    - ``energy``: ``int |u . qdot_actuated| dt`` (J), with the applied control;
    - ``effort``: ``int |u|^2 dt``; ``smoothness``: std of successive command differences;
    - ``control_rate``: mean ``|du/dt|`` of the commands (units of u per s, mean over time and channels);
    - ``control_hf_share``: share of the commands' power above :data:`HF_CUTOFF_HZ` (:func:`high_frequency_share`);
    - ``peak_u``: largest ``|u|`` the controller commanded;
    - ``ess_share``: mean effective sample size of the updates over ``num_samples`` (K), when K is given and the
      episode has the ``ess`` diagnostic;
    - ``cost``: summed running cost times dt; ``final_state``;
    - ``compute_ms_p50``/``p95`` per command and ``realtime_factor`` (simulated / compute time).
    """
    dt = episode.dt
    t_up = swingup_time(system, episode)
    duration = float(episode.time[-1])
    success = torch.isfinite(t_up) & (t_up <= duration - HOLD_SECONDS + 1e-9)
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
        "success": success,
        "swingup_time": t_up,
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
    inside = distance <= tolerance
    n = inside.shape[-1]
    idx = torch.arange(n, device=inside.device).expand_as(inside)
    first_in = torch.where(~inside, idx, torch.full_like(idx, -1)).amax(-1) + 1
    t = episode.time.to(inside.device)
    reach_time = torch.cat((t, t.new_full((1,), float("nan"))))[first_in]
    duration = float(episode.time[-1])
    return {
        "success": torch.isfinite(reach_time) & (reach_time <= duration - HOLD_SECONDS + 1e-9),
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


PER_EPISODE = (
    "success", "swingup_time", "time_upright", "energy", "effort", "smoothness", "control_rate", "control_hf_share",
    "peak_u", "ess_share", "cost", "final_state",
)  # fmt: skip
MEANS = ("time_upright", "energy", "effort", "smoothness", "control_rate", "control_hf_share", "ess_share", "cost")


def tuning_objective(metrics: dict) -> float:
    """One number to maximise when tuning (``objective=success`` in the app): the success rate first, then
    the swing-up time. ``success - (0.8 / E) * t / duration`` with ``t`` the median swing-up time of the
    successful episodes (``duration`` when none succeeded) and ``E`` the number of episodes: the time term is
    below one episode's share of the success rate (``1 / E``), so one more success always outranks any time.
    """
    episodes = int(metrics.get("episodes") or 1)
    duration = float(metrics["duration"])
    t = metrics.get("swingup_time")
    t = duration if t is None or not math.isfinite(float(t)) else min(float(t), duration)
    return float(metrics["success"]) - (0.8 / episodes) * t / duration


def aggregate(metrics: dict[str, Tensor | float]) -> dict[str, object]:
    """Summary of a batch of episodes from :func:`evaluate`'s per-episode entries (batch shape ``(E,)``).

    ``success``: the success rate, with its Wilson 95% interval ``success_ci95``; ``swingup_time``: the median
    over the successful episodes, with its bootstrap 95% interval ``swingup_time_ci95``
    (:func:`bootstrap_interval`; ``swingup_time_worst`` their maximum); the entries of :data:`MEANS` that are
    present: means over the episodes; ``peak_u``: the largest over the episodes; ``per_episode``: every entry
    of :data:`PER_EPISODE` per episode.
    """
    success = torch.as_tensor(metrics["success"]).flatten()
    n, k = success.numel(), int(success.sum())
    times = torch.as_tensor(metrics["swingup_time"]).flatten()[success]
    out: dict[str, object] = {
        "episodes": n,
        "successes": k,
        "success": k / n,
        "success_ci95": list(wilson_interval(k, n)),
        "swingup_time": float(np.median(times.double().cpu().numpy())) if k else float("nan"),
        "swingup_time_ci95": list(bootstrap_interval(times.double().cpu().numpy())),
        "swingup_time_worst": float(times.max()) if k else float("nan"),
        "per_episode": {name: metrics[name] for name in PER_EPISODE if name in metrics},
    }
    for name in MEANS:
        if name in metrics:
            out[name] = float(torch.as_tensor(metrics[name], dtype=torch.float64).mean())
    if "peak_u" in metrics:
        out["peak_u"] = float(torch.as_tensor(metrics["peak_u"], dtype=torch.float64).max())
    return out
