"""Inverted pendulum on a cart (the report's section 3.1, eq. 3.2)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

from torch_mppi.systems.base import Components, TwoDofMechanism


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

    def derive(self, m1, m2, l, g):
        c = {"l": l, "-l": -l, "-g": -g, "m1+m2": m1 + m2, "m2 l": m2 * l, "m2 l^2": m2 * l**2}
        return c | {"-m2 g l": -m2 * g * l}

    def lhs(self, x: Components) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        c, cos_th = self.coefficients(), x.cos(2)
        return cos_th, c["l"], c["m1+m2"], c["m2 l"] * cos_th

    def rhs(self, x: Components, u: Sequence[Tensor]) -> tuple[Tensor, Tensor]:
        c, sin_th, thdot = self.coefficients(), x.sin(2), x[3]
        force = u[0]
        return c["-g"] * sin_th, force + c["m2 l"] * (thdot * thdot) * sin_th

    def tip_of(self, x: Components) -> tuple[Tensor, Tensor]:
        c = self.coefficients()
        return x[0] + c["l"] * x.sin(2), c["-l"] * x.cos(2)

    def energy_of(self, x: Components) -> Tensor:
        c, xdot, cos_th, thdot = self.coefficients(), x[1], x.cos(2), x[3]
        # 2 x kinetic: m1 xdot^2 + m2 |(xdot + l cos th thdot, l sin th thdot)|^2, expanded
        twice_kinetic = c["m1+m2"] * (xdot * xdot) + c["m2 l^2"] * (thdot * thdot)
        twice_kinetic = torch.add(twice_kinetic, c["m2 l"] * cos_th * xdot * thdot, alpha=2)
        potential = c["-m2 g l"] * cos_th
        return torch.add(potential, twice_kinetic, alpha=0.5)

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 1:2]

    def upright(self) -> Tensor:
        return torch.tensor([0.0, 0.0, math.pi, 0.0], dtype=self.dtype, device=self.device)
