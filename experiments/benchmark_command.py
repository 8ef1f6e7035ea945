"""The command the timing scripts compare (``rent.py``, ``ab_torch.py``, ``ab_versions.py``): MPPI on the
acrobot, float32, T = 100 knots of 0.01 s, one Euler step each, an absolute temperature of 1, the control-cost
term, the zero sample, compiled. ``tm`` and ``acrobot`` are the ``torch_mppi`` package and its ``Acrobot`` (an
older checkout's, for ``ab_versions.py``)."""

from __future__ import annotations


def acrobot_command(tm, acrobot, samples: int):
    """The compiled controller and the state it is timed at (hanging, every coordinate moved by 0.1)."""
    import torch

    model = acrobot(dtype=torch.float32)
    ctrl = tm.MPPI(model, tm.swingup_cost(model), tm.GaussianNoise(1, std=3.0, dtype=torch.float32),
                   num_samples=samples, horizon=100, dt=0.01, integrator="euler", lambda_=1.0,
                   temperature="absolute", information_cost=True, keep_nominal=False, keep_zero=True, compile=True)
    return ctrl, model.hanging() + 0.1
