"""The planar two-link arm and the acrobot (the report's section 3.2, eq. 3.3, Tedrake's manipulator form)."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torch_mppi.systems.base import TwoDofMechanism, per_state


class Acrobot(TwoDofMechanism):
    """Two links on a fixed pivot: ``M(q) qddot + C(q, qdot) qdot = tau_g(q) + B u`` (the report's eq. 3.3).

    State ``[q1, q1dot, q2, q2dot]``: q1 is the shoulder angle from the downward vertical, q2 the elbow angle
    relative to link 1 (upright = (pi, 0)). ``I1, I2`` are the link inertias about their joints, ``lc1, lc2``
    the distances from joint to centre of mass. ``actuated="elbow"`` (the acrobot, ``B = [0, 1]^T``,
    control ``[tau_elbow]``) or ``"both"`` (the two-link arm, ``B = I``, ``[tau_shoulder, tau_elbow]``)::

        M = [[I1 + I2 + m2 l1^2 + 2 m2 l1 lc2 c2,  I2 + m2 l1 lc2 c2],
             [I2 + m2 l1 lc2 c2,                   I2              ]]
        C = [[-2 m2 l1 lc2 s2 q2dot, -m2 l1 lc2 s2 q2dot],
             [   m2 l1 lc2 s2 q1dot,  0                 ]]
        tau_g = [-m1 g lc1 s1 - m2 g (l1 s1 + lc2 s12),  -m2 g lc2 s12]

    with ``s1 = sin q1``, ``c2 = cos q2``, ``s12 = sin(q1 + q2)`` and so on.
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

    def setup(self) -> None:
        m1, m2, l1, lc1, lc2, I1, I2, g = self.m1, self.m2, self.l1, self.lc1, self.lc2, self.I1, self.I2, self.g
        self.m2l1lc2 = m2 * l1 * lc2  # the coupling of the links in M and C
        self.M11_folded = I1 + I2 + m2 * l1**2  # M11 = M11_folded + 2 m2 l1 lc2 c2
        self.gravity1 = (m1 * lc1 + m2 * l1) * g  # tau_g1 = -gravity1 s1 - gravity12 s12
        self.gravity12 = m2 * lc2 * g  # tau_g2 = -gravity12 s12

    def trig(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor, Tensor]:
        """``(s1, c1, s2, c2, s12, c12)``: sines and cosines of q1, q2 and q1 + q2 (computed once per state)."""

        def compute():
            q1, q2 = x[..., 0], x[..., 2]
            s1, c1, s2, c2 = torch.sin(q1), torch.cos(q1), torch.sin(q2), torch.cos(q2)
            return s1, c1, s2, c2, s1 * c2 + c1 * s2, c1 * c2 - s1 * s2  # (the angle-sum identities)

        return per_state(x, self, "trig", compute)

    def mass_matrix(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """``(M11, M12, M22)`` of the symmetric ``M(q)`` (``M21 = M12``)."""

        def compute():
            coupling = self.m2l1lc2 * self.trig(x)[3]  # m2 l1 lc2 c2
            return self.M11_folded + 2 * coupling, self.I2 + coupling, self.I2

        return per_state(x, self, "mass_matrix", compute)

    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        _, q1dot, _, q2dot = x.unbind(-1)
        s1, _, s2, _, s12, _ = self.trig(x)
        M11, M12, M22 = self.mass_matrix(x)
        h = self.m2l1lc2 * s2  # m2 l1 lc2 s2
        Cqdot1 = -h * q2dot * (2 * q1dot + q2dot)  # C(q, qdot) qdot
        Cqdot2 = h * q1dot * q1dot
        tau_g1 = -self.gravity1 * s1 - self.gravity12 * s12  # -m1 g lc1 s1 - m2 g (l1 s1 + lc2 s12)
        tau_g2 = -self.gravity12 * s12  # -m2 g lc2 s12
        b1, b2 = tau_g1 - Cqdot1, tau_g2 - Cqdot2 + u[..., -1]  # tau_g - C qdot + B u
        if self.actuated == "both":
            b1 = b1 + u[..., 0]
        q1ddot, q2ddot = self.solve(M11, M12, M12, M22, b1, b2)
        return torch.stack((q1dot, q1ddot, q2dot, q2ddot), dim=-1)

    def elbow(self, x: Tensor) -> Tensor:
        """Position of the elbow, ``(..., nx)`` -> ``(..., 2)``."""
        s1, c1 = self.trig(x)[:2]
        return torch.stack((self.l1 * s1, -self.l1 * c1), dim=-1)

    def tip(self, x: Tensor) -> Tensor:
        l1, l2 = self.l1, self.l2
        s1, c1, _, _, s12, c12 = self.trig(x)
        return torch.stack((l1 * s1 + l2 * s12, -l1 * c1 - l2 * c12), dim=-1)

    def energy(self, x: Tensor) -> Tensor:
        _, q1dot, _, q2dot = x.unbind(-1)
        _, c1, _, _, _, c12 = self.trig(x)
        M11, M12, M22 = self.mass_matrix(x)
        kinetic = 0.5 * (M11 * q1dot * q1dot + M22 * q2dot * q2dot) + M12 * q1dot * q2dot  # 1/2 qdot^T M qdot
        potential = -self.gravity1 * c1 - self.gravity12 * c12  # -m1 g lc1 c1 - m2 g (l1 c1 + lc2 c12)
        return kinetic + potential

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 3:4] if self.actuated == "elbow" else x[..., (1, 3)]

    def upright(self) -> Tensor:
        return torch.tensor([math.pi, 0.0, 0.0, 0.0], dtype=self.dtype, device=self.device)


class TwoLinkArm(Acrobot):
    """The fully actuated planar two-link arm: :class:`Acrobot` with ``B = I``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(actuated="both", **kwargs)
