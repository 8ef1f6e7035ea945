"""Inverted pendulum on a cart (seed section 3.1, eq. 3.2)."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi.systems.base import TwoDofMechanism


class CartPole(TwoDofMechanism):
    """Cart of mass ``m1`` with a point mass ``m2`` on a massless pole of length ``l``; no friction.

    State ``[x, xdot, theta, thetadot]`` with theta from the downward vertical (upright = pi); control
    ``[F]``, the horizontal force on the cart (N). Equation 3.2 of the seed::

        [[cos th,  l          ],   [xddot ]   [-g sin th                 ]
         [m1 + m2, m2 l cos th]] @ [thddot] = [F + m2 l thdot^2 sin th   ]
    """

    nu = 1
    state_names = ("x", "xdot", "theta", "thetadot")
    control_names = ("F",)
    angle_mask = (False, False, True, False)
    defaults = {"m1": 1.0, "m2": 1.0, "l": 1.0, "g": 9.81}
    default_u_max = 50.0
    mass_groups = {"m1": ("m1",), "m2": ("m2",)}

    def lhs(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        m1, m2, l = self.m1, self.m2, self.l
        cos_th = torch.cos(x[..., 2])
        return cos_th, l.expand_as(cos_th), (m1 + m2).expand_as(cos_th), m2 * l * cos_th

    def rhs(self, x: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        m2, l, g = self.m2, self.l, self.g
        sin_th, thdot = torch.sin(x[..., 2]), x[..., 3]
        force = u[..., 0]
        return -g * sin_th, force + m2 * l * thdot**2 * sin_th

    def tip(self, x: Tensor) -> Tensor:
        th = x[..., 2]
        return torch.stack((x[..., 0] + self.l * torch.sin(th), -self.l * torch.cos(th)), dim=-1)

    def energy(self, x: Tensor) -> Tensor:
        xdot, th, thdot = x[..., 1], x[..., 2], x[..., 3]
        m1, m2, l, g = self.m1, self.m2, self.l, self.g
        tip_vx = xdot + l * torch.cos(th) * thdot
        tip_vy = l * torch.sin(th) * thdot
        kinetic = 0.5 * m1 * xdot**2 + 0.5 * m2 * (tip_vx**2 + tip_vy**2)
        potential = -m2 * g * l * torch.cos(th)
        return kinetic + potential

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 1:2]

    def upright(self) -> Tensor:
        return torch.tensor([0.0, 0.0, math.pi, 0.0], dtype=self.dtype, device=self.device)
