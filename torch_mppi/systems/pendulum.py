"""The simple pendulum: a point mass on a massless rod, torque at the pivot."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

from torch_mppi.systems.base import Components, ControlAffineSystem


class Pendulum(ControlAffineSystem):
    """``m l^2 thddot = -m g l sin th - b thdot + u``; state ``[theta, thetadot]`` from the downward vertical."""

    nx = 2
    nu = 1
    state_names = ("theta", "thetadot")
    control_names = ("tau",)
    angle_mask = (True, False)
    position_index = (0,)
    velocity_index = (1,)
    defaults = {"m": 1.0, "l": 1.0, "g": 9.81, "b": 0.0}
    default_u_max = 5.0
    may_be_zero = ("b",)
    mass_groups = {"m": ("m",)}

    def derive(self, m, l, g, b):
        return {"l": l, "-l": -l, "b": b, "m l^2": m * l**2, "m l^2 / 2": m * l**2 / 2, "m g l": m * g * l}

    def derivative(self, x: Components, u: Sequence[Tensor]) -> tuple[Tensor, ...]:
        c, thdot = self.coefficients(), x[1]
        thddot = (u[0] - c["m g l"] * x.sin(0) - c["b"] * thdot) / c["m l^2"]
        return thdot, thddot

    def tip_of(self, x: Components) -> tuple[Tensor, Tensor]:
        c = self.coefficients()
        return c["l"] * x.sin(0), c["-l"] * x.cos(0)

    def energy_of(self, x: Components) -> Tensor:
        c, thdot = self.coefficients(), x[1]
        return c["m l^2 / 2"] * (thdot * thdot) - c["m g l"] * x.cos(0)

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 1:2]

    def upright(self) -> Tensor:
        return torch.tensor([math.pi, 0.0], dtype=self.dtype, device=self.device)
