"""Inverted pendulum on a cart (the report's section 3.1, eq. 3.2)."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi.systems.base import TwoDofMechanism, per_state


class CartPole(TwoDofMechanism):
    """Cart of mass ``m1`` with a point mass ``m2`` on a massless pole of length ``l``; no friction.

    State ``[x, xdot, theta, thetadot]`` with theta from the downward vertical (upright = pi); control
    ``[F]``, the horizontal force on the cart (N). Equation 3.2 of the report::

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

    def setup(self) -> None:
        self.total_mass = self.m1 + self.m2
        self.pole_mass_length = self.m2 * self.l  # m2 l
        self.pole_inertia = self.m2 * self.l**2  # m2 l^2, about the pivot

    def sin_cos(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """``sin theta`` and ``cos theta`` (computed once per state)."""
        return per_state(x, self, "sin_cos", lambda: (torch.sin(x[..., 2]), torch.cos(x[..., 2])))

    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        l, g, m2l = self.l, self.g, self.pole_mass_length
        _, xdot, _, thetadot = x.unbind(-1)
        force = u[..., 0]
        s, c = self.sin_cos(x)
        # eq. 3.2, solved for the accelerations
        xddot, thetaddot = self.solve(
            c, l,
            self.total_mass, m2l * c,
            -g * s, force + m2l * (thetadot * thetadot) * s,
        )
        return torch.stack((xdot, xddot, thetadot, thetaddot), dim=-1)

    def tip(self, x: Tensor) -> Tensor:
        s, c = self.sin_cos(x)
        return torch.stack((x[..., 0] + self.l * s, -self.l * c), dim=-1)

    def energy(self, x: Tensor) -> Tensor:
        m2l = self.pole_mass_length
        _, xdot, _, thetadot = x.unbind(-1)
        _, c = self.sin_cos(x)
        # 1/2 m1 xdot^2 + 1/2 m2 |tip velocity|^2, tip velocity (xdot + l c thdot, l s thdot)
        twice_kinetic = self.total_mass * xdot * xdot + self.pole_inertia * thetadot * thetadot
        potential = -(m2l * self.g) * c  # m2 g times the tip height -l c
        return torch.add(potential, twice_kinetic, alpha=0.5) + m2l * c * xdot * thetadot

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 1:2]

    def upright(self) -> Tensor:
        return torch.tensor([0.0, 0.0, math.pi, 0.0], dtype=self.dtype, device=self.device)
