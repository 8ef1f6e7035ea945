"""The report's figures, drawn from episode arrays with matplotlib (used by ``reproduce.py``).

Every function takes plain arrays (numpy) plus the system for geometry, writes one PNG and returns its
caption line for the report.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from scipy.stats import gaussian_kde  # noqa: E402

from torch_mppi.noise import WienerProcess  # noqa: E402
from torch_mppi.systems import Acrobot, CartPole  # noqa: E402

UNITS = {"x": "m", "xdot": "m/s", "theta": "rad", "thetadot": "rad/s", "q1": "rad", "q1dot": "rad/s",
         "q2": "rad", "q2dot": "rad/s"}


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def perturbation_pdf(perturbation: np.ndarray, std: float, path: Path, unit: str) -> str:
    """Figure 2: histogram of the applied control perturbations, a kernel density estimate, the analytic pdf."""
    p = np.asarray(perturbation).ravel()
    grid = np.linspace(-4 * std, 4 * std, 400)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.hist(p, bins=60, density=True, alpha=0.45, color="tab:blue", label=f"histogram ({p.size} samples)")
    ax.plot(grid, gaussian_kde(p)(grid), color="tab:red", label="kernel density estimate")
    ax.plot(grid, np.exp(-(grid**2) / (2 * std**2)) / np.sqrt(2 * np.pi * std**2), color="gold", lw=2.5,
            ls="--", label=f"N(0, {std:g}$^2$) pdf")
    ax.set_xlabel(f"control perturbation $\\gamma$ [{unit}]")
    ax.set_ylabel(f"probability density [1/{unit}]")
    ax.legend(fontsize=8)
    _save(fig, path)
    return (f"Probability density of the control perturbation (the report's Fig. 2): sample mean {p.mean():.3f}, "
            f"std {p.std():.3f} {unit} against the nominal {std:g} {unit}.")


def _links(system, x: torch.Tensor) -> np.ndarray:
    """Polyline of the mechanism in the plane: ``(points, 2)``."""
    if isinstance(system, CartPole):
        cart = torch.stack((x[0], torch.zeros((), dtype=x.dtype)))
        return torch.stack((cart, system.tip(x))).numpy()
    if isinstance(system, Acrobot):
        return torch.stack((torch.zeros(2, dtype=x.dtype), system.elbow(x), system.tip(x))).numpy()
    return torch.stack((torch.zeros(2, dtype=x.dtype), system.tip(x))).numpy()


def snapshots(system, time: np.ndarray, states: np.ndarray, path: Path, t_mid: float | None = None) -> str:
    """Figures 4 and 8: start, intermediate and final pose, each with the tip's path so far."""
    xs = torch.as_tensor(states, dtype=torch.float64)
    system = system.to(dtype=torch.float64)
    tips = system.tip(xs).numpy()
    n = len(time)
    mid = int(np.searchsorted(time, t_mid)) if t_mid is not None else n // 3
    picks = [0, min(max(mid, 1), n - 2), n - 1]
    reach = float(system.max_tip_height) * 1.15
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.6), sharey=True)
    for ax, i in zip(axes, picks):
        ax.plot(tips[: i + 1, 0], tips[: i + 1, 1], color="tab:gray", lw=0.8, label="tip path")
        pts = _links(system, xs[i])
        ax.plot(pts[:, 0], pts[:, 1], "-o", color="tab:blue", lw=3, ms=5)
        if isinstance(system, CartPole):
            ax.add_patch(plt.Rectangle((pts[0, 0] - 0.25, -0.12), 0.5, 0.24, color="tab:orange", alpha=0.8))
            ax.axhline(0.0, color="k", lw=0.5)
        ax.set_title(f"t = {time[i]:.2f} s")
        ax.set_aspect("equal")
        cx = pts[0, 0] if isinstance(system, CartPole) else 0.0
        ax.set_xlim(cx - reach, cx + reach)
        ax.set_ylim(-reach, reach)
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    axes[0].legend(fontsize=8, loc="lower left")
    _save(fig, path)
    return (f"Snapshots of the swing-up at t = {time[picks[0]]:.2f}, {time[picks[1]]:.2f} and {time[picks[2]]:.2f} s "
            "with the path of the tip (the report's Figs. 4 and 8).")


def states_over_time(time: np.ndarray, states: np.ndarray, names: tuple[str, ...], path: Path) -> str:
    """Figures 5 and 9: each state component over time."""
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 1.6 * len(names)), sharex=True)
    for ax, k, name in zip(axes, range(len(names)), names):
        ax.plot(time, states[:, k], lw=1.2)
        ax.set_ylabel(f"{name} [{UNITS.get(name, '-')}]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    _save(fig, path)
    return "The states over time (the report's Figs. 5 and 9)."


def control_over_time(time: np.ndarray, commands: np.ndarray, applied: np.ndarray, names: tuple[str, ...],
                      unit: str, path: Path) -> str:
    """Figures 6 and 10: the commanded and the applied (perturbed) control over time."""
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.2 * len(names)), sharex=True, squeeze=False)
    for j, name in enumerate(names):
        ax = axes[j, 0]
        ax.plot(time[:-1], applied[:, j], lw=0.6, color="tab:gray", alpha=0.7, label="applied (with perturbation)")
        ax.plot(time[:-1], commands[:, j], lw=1.2, color="tab:blue", label="commanded")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, path)
    return ("The optimal control over time, commanded and as applied with the perturbation "
            "(the report's Figs. 6 and 10).")


def wiener_law(path: Path, nu: float = 1.0, dt: float = 0.01, steps: int = 200, paths: int = 20000,
               seed: int = 0) -> str:
    """The report's eq. 1.5-1.7: integrated noise paths, their variance against nu t, densities against eq. 1.7."""
    process = WienerProcess(nu, dtype=torch.float64)
    x = process.paths(paths, steps, dt, torch.Generator().manual_seed(seed))[..., 0].numpy()
    t = np.arange(steps + 1) * dt
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    axes[0].plot(t, x[:30].T, lw=0.5)
    axes[0].set_xlabel("time t [s]")
    axes[0].set_ylabel("x(t) [-]")
    axes[0].set_title("sample paths")
    axes[1].plot(t, x.var(0), label="empirical variance")
    axes[1].plot(t, nu * t, "--", label=f"$\\nu t$, $\\nu$ = {nu:g}")
    axes[1].plot(t, x.mean(0), label="empirical mean")
    axes[1].set_xlabel("time t [s]")
    axes[1].set_ylabel("moment [-]")
    axes[1].legend(fontsize=8)
    for i, c in zip((steps // 10, steps // 2, steps), ("tab:blue", "tab:orange", "tab:green")):
        grid = np.linspace(-4, 4, 300) * np.sqrt(nu * t[i])
        axes[2].hist(x[:, i], bins=80, density=True, alpha=0.3, color=c)
        axes[2].plot(grid, process.density(torch.as_tensor(grid), float(t[i])).numpy(), color=c,
                     label=f"eq. 1.7, t = {t[i]:.1f} s")
    axes[2].set_xlabel("x [-]")
    axes[2].set_ylabel("density [-]")
    axes[2].legend(fontsize=8)
    _save(fig, path)
    rel = float(np.abs(x[:, -1].var() / (nu * t[-1]) - 1))
    return (f"Wiener process of eq. 1.5 ({paths} paths, dt = {dt} s): mean ~ 0, variance grows as nu t "
            f"(relative error {rel:.3f} at t = {t[-1]:.1f} s); histograms against the Gaussian of eq. 1.7.")
