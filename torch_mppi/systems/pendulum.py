"""The simple pendulum: a point mass on a massless rod, torque at the pivot."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi.systems.base import ControlAffineSystem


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

    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        m, l, g, b = self.m, self.l, self.g, self.b
        th, thdot = x[..., 0], x[..., 1]
        thddot = (-m * g * l * torch.sin(th) - b * thdot + u[..., 0]) / (m * l**2)
        return torch.stack((thdot, thddot), dim=-1)

    def tip(self, x: Tensor) -> Tensor:
        th = x[..., 0]
        return torch.stack((self.l * torch.sin(th), -self.l * torch.cos(th)), dim=-1)

    def energy(self, x: Tensor) -> Tensor:
        th, thdot = x[..., 0], x[..., 1]
        return 0.5 * self.m * self.l**2 * thdot**2 - self.m * self.g * self.l * torch.cos(th)

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 1:2]

    def upright(self) -> Tensor:
        return torch.tensor([math.pi, 0.0], dtype=self.dtype, device=self.device)
