"""The report's figures draw from episode arrays (experiments/figures.py), on a short synthetic episode."""

import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
import figures as figs  # noqa: E402

from torch_mppi.systems import Acrobot, CartPole  # noqa: E402


def test_every_figure_is_written_with_a_caption(tmp_path):
    t = np.arange(51) * 0.01
    for system in (CartPole(), Acrobot()):
        states = np.stack([np.linspace(0, 1, 51) * u for u in system.upright().numpy()], axis=-1)
        u = np.sin(t[:-1, None] * np.arange(1, system.nu + 1))
        made = [
            figs.snapshots(system, t, states, tmp_path / "snap.png", t_mid=0.2),
            figs.states_over_time(t, states, system.state_names, tmp_path / "states.png"),
            figs.control_over_time(t, u, u + 0.1, system.control_names, "N", tmp_path / "control.png"),
        ]
        assert all(isinstance(c, str) and c for c in made)
        for name in ("snap.png", "states.png", "control.png"):
            assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    gen = torch.Generator().manual_seed(0)
    caption = figs.perturbation_pdf(torch.randn(2000, generator=gen).numpy(), 1.0, tmp_path / "pdf.png", "N m")
    assert "against the nominal 1 N m" in caption
    assert "variance grows as nu t" in figs.wiener_law(tmp_path / "w.png", paths=2000, steps=50)
