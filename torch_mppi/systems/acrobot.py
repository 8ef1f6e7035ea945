"""The planar two-link arm and the acrobot (seed section 3.2, eq. 3.3, Tedrake's manipulator form)."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi.systems.base import TwoDofMechanism


class Acrobot(TwoDofMechanism):
    """Two links on a fixed pivot: ``M(q) qddot + C(q, qdot) qdot = tau_g(q) + B u`` (seed eq. 3.3).

    State ``[q1, q1dot, q2, q2dot]``: q1 is the shoulder angle from the downward vertical, q2 the elbow angle
    relative to link 1 (upright = (pi, 0)). ``I1, I2`` are the link inertias about their joints, ``lc1, lc2``
    the distances from joint to centre of mass. ``actuated="elbow"`` (the acrobot, ``B = [0, 1]^T``,
    control ``[tau_elbow]``) or ``"both"`` (the two-link arm, ``B = I``, ``[tau_shoulder, tau_elbow]``)::

        M = [[I1 + I2 + m2 l1^2 + 2 m2 l1 lc2 c2,  I2 + m2 l1 lc2 c2],
             [I2 + m2 l1 lc2 c2,                   I2              ]]
        C = [[-2 m2 l1 lc2 s2 q2dot, -m2 l1 lc2 s2 q2dot],
             [   m2 l1 lc2 s2 q1dot,  0                 ]]
        tau_g = [-m1 g lc1 s1 - m2 g (l1 s1 + lc2 s12),  -m2 g lc2 s12]
    """

    state_names = ("q1", "q1dot", "q2", "q2dot")
    angle_mask = (True, False, True, False)
    defaults = {"m1": 1.0, "m2": 1.0, "l1": 1.0, "l2": 1.0, "lc1": 0.5, "lc2": 0.5, "I1": 1 / 3, "I2": 1 / 3, "g": 9.81}
    default_u_max = 20.0
    mass_groups = {"m1": ("m1", "I1"), "m2": ("m2", "I2")}  # a heavier link has a proportionally larger inertia

    def __init__(self, actuated: str = "elbow", **kwargs) -> None:
        if actuated not in ("elbow", "both"):
            raise ValueError(f"actuated={actuated!r} is not accepted: it must be 'elbow' or 'both'")
        self.actuated = actuated
        self.nu = 1 if actuated == "elbow" else 2
        self.control_names = ("tau_elbow",) if actuated == "elbow" else ("tau_shoulder", "tau_elbow")
        super().__init__(**kwargs)

    def mass_matrix(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Entries ``(M11, M12, M21, M22)`` of ``M(q)``."""
        m2, l1, lc2, I1, I2 = self.m2, self.l1, self.lc2, self.I1, self.I2
        c2 = torch.cos(x[..., 2])
        m12 = I2 + m2 * l1 * lc2 * c2
        m11 = I1 + I2 + m2 * l1**2 + 2 * m2 * l1 * lc2 * c2
        return m11, m12, m12, I2.expand_as(c2)

    def lhs(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        return self.mass_matrix(x)

    def rhs(self, x: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        m1, m2, l1, lc1, lc2, g = self.m1, self.m2, self.l1, self.lc1, self.lc2, self.g
        q1, q1dot, q2, q2dot = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
        s1, s2, s12 = torch.sin(q1), torch.sin(q2), torch.sin(q1 + q2)
        h = m2 * l1 * lc2 * s2
        coriolis1 = -2 * h * q2dot * q1dot - h * q2dot * q2dot  # (C qdot)_1
        coriolis2 = h * q1dot * q1dot  # (C qdot)_2
        gravity1 = -m1 * g * lc1 * s1 - m2 * g * (l1 * s1 + lc2 * s12)
        gravity2 = -m2 * g * lc2 * s12
        if self.actuated == "elbow":
            tau1, tau2 = torch.zeros_like(u[..., 0]), u[..., 0]
        else:
            tau1, tau2 = u[..., 0], u[..., 1]
        return gravity1 - coriolis1 + tau1, gravity2 - coriolis2 + tau2

    def elbow(self, x: Tensor) -> Tensor:
        """Position of the elbow, ``(..., nx)`` -> ``(..., 2)``."""
        q1 = x[..., 0]
        return torch.stack((self.l1 * torch.sin(q1), -self.l1 * torch.cos(q1)), dim=-1)

    def tip(self, x: Tensor) -> Tensor:
        q12 = x[..., 0] + x[..., 2]
        link2 = torch.stack((self.l2 * torch.sin(q12), -self.l2 * torch.cos(q12)), dim=-1)
        return self.elbow(x) + link2

    def energy(self, x: Tensor) -> Tensor:
        m11, m12, _, m22 = self.mass_matrix(x)
        q1, q1dot, q2, q2dot = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
        kinetic = 0.5 * (m11 * q1dot**2 + 2 * m12 * q1dot * q2dot + m22 * q2dot**2)
        m1, m2, l1, lc1, lc2, g = self.m1, self.m2, self.l1, self.lc1, self.lc2, self.g
        potential = -m1 * g * lc1 * torch.cos(q1) - m2 * g * (l1 * torch.cos(q1) + lc2 * torch.cos(q1 + q2))
        return kinetic + potential

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 3:4] if self.actuated == "elbow" else x[..., (1, 3)]

    def upright(self) -> Tensor:
        return torch.tensor([math.pi, 0.0, 0.0, 0.0], dtype=self.dtype, device=self.device)


class TwoLinkArm(Acrobot):
    """The fully actuated planar two-link arm: :class:`Acrobot` with ``B = I``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(actuated="both", **kwargs)
