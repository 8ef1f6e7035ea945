"""The planar two-link arm and the acrobot (the report's section 3.2, eq. 3.3, Tedrake's manipulator form)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

from torch_mppi.systems.base import Components, TwoDofMechanism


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

    def derive(self, m1, m2, l1, l2, lc1, lc2, I1, I2, g):
        b = m2 * l1 * lc2  # the coupling m2 l1 lc2 of M and C
        return {
            "l1": l1,
            "l2": l2,
            "-l1": -l1,
            "I2": I2,
            "M11_0": I1 + I2 + m2 * l1**2,  # M11 = M11_0 + 2 b cos q2
            "b": b,
            "2b": 2 * b,
            "g1": (m1 * lc1 + m2 * l1) * g,  # tau_g1 = -g1 sin q1 - g12 sin(q1 + q2)
            "-g1": -(m1 * lc1 + m2 * l1) * g,
            "g12": m2 * lc2 * g,  # tau_g2 = -g12 sin(q1 + q2)
        }

    @staticmethod
    def _sin12(x: Components) -> Tensor:
        return x.sin_cos_sum(0, 2)[0]

    @staticmethod
    def _cos12(x: Components) -> Tensor:
        return x.sin_cos_sum(0, 2)[1]

    def mass_matrix_of(self, x: Components) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Entries ``(M11, M12, M21, M22)`` of ``M(q)``, computed once per state."""

        def compute():
            c, c2 = self.coefficients(), x.cos(2)
            m12 = c["I2"] + c["b"] * c2  # I2 + m2 l1 lc2 c2
            m11 = c["M11_0"] + c["2b"] * c2  # I1 + I2 + m2 l1^2 + 2 m2 l1 lc2 c2
            return m11, m12, m12, c["I2"]

        return x.cached(("mass_matrix", self), compute)

    def mass_matrix(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Entries ``(M11, M12, M21, M22)`` of ``M(q)`` for ``x (..., nx)``."""
        return tuple(m.expand(x.shape[:-1]) for m in self.mass_matrix_of(Components.of(x)))

    def lhs(self, x: Components) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        return self.mass_matrix_of(x)

    def rhs(self, x: Components, u: Sequence[Tensor]) -> tuple[Tensor, Tensor]:
        c = self.coefficients()
        q1dot, q2dot = x[1], x[3]
        h = c["b"] * x.sin(2)  # m2 l1 lc2 s2
        minus_coriolis1 = h * q2dot * torch.add(q2dot, q1dot, alpha=2)  # -(C qdot)_1 = h q2dot (2 q1dot + q2dot)
        coriolis2 = h * q1dot * q1dot  # (C qdot)_2
        gravity12 = c["g12"] * self._sin12(x)  # m2 g lc2 s12
        # b1 = tau_g1 - (C qdot)_1 + tau1, tau_g1 = -m1 g lc1 s1 - m2 g (l1 s1 + lc2 s12)
        b1 = minus_coriolis1 - gravity12 - c["g1"] * x.sin(0)
        if self.actuated == "both":
            b1 = b1 + u[0]
        return b1, u[-1] - gravity12 - coriolis2  # b2 = tau_g2 - (C qdot)_2 + tau2

    def elbow(self, x: Tensor) -> Tensor:
        """Position of the elbow, ``(..., nx)`` -> ``(..., 2)``."""
        q1 = x[..., 0]
        return torch.stack((self.l1 * torch.sin(q1), -self.l1 * torch.cos(q1)), dim=-1)

    def tip_of(self, x: Components) -> tuple[Tensor, Tensor]:
        c = self.coefficients()
        l1, l2 = c["l1"], c["l2"]
        return l1 * x.sin(0) + l2 * self._sin12(x), c["-l1"] * x.cos(0) - l2 * self._cos12(x)

    def energy_of(self, x: Components) -> Tensor:
        c = self.coefficients()
        m11, m12, _, m22 = self.mass_matrix_of(x)
        q1dot, q2dot = x[1], x[3]
        # qdot^T M qdot = q1dot (M11 q1dot + 2 M12 q2dot) + M22 q2dot^2
        twice_kinetic = q1dot * torch.add(m11 * q1dot, m12 * q2dot, alpha=2) + m22 * (q2dot * q2dot)
        potential = c["-g1"] * x.cos(0) - c["g12"] * self._cos12(x)  # -m1 g lc1 c1 - m2 g (l1 c1 + lc2 c12)
        return torch.add(potential, twice_kinetic, alpha=0.5)

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., 3:4] if self.actuated == "elbow" else x[..., (1, 3)]

    def upright(self) -> Tensor:
        return torch.tensor([math.pi, 0.0, 0.0, 0.0], dtype=self.dtype, device=self.device)


class TwoLinkArm(Acrobot):
    """The fully actuated planar two-link arm: :class:`Acrobot` with ``B = I``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(actuated="both", **kwargs)
