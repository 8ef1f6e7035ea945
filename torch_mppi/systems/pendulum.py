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
        theta, thetadot = x.unbind(-1)
        thetaddot = (u[..., 0] - m * g * l * torch.sin(theta) - b * thetadot) / (m * l**2)
        return torch.stack((thetadot, thetaddot), dim=-1)

    def tip(self, x: Tensor) -> Tensor:
        theta = x[..., 0]
        return torch.stack((self.l * torch.sin(theta), -self.l * torch.cos(theta)), dim=-1)

    def energy(self, x: Tensor) -> Tensor:
        m, l, g = self.m, self.l, self.g
        theta, thetadot = x.unbind(-1)
        return 0.5 * m * l**2 * thetadot**2 - m * g * l * torch.cos(theta)

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 1:2]

    def upright(self) -> Tensor:
        return torch.tensor([math.pi, 0.0], dtype=self.dtype, device=self.device)
