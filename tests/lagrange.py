"""Independent equations of motion: Euler-Lagrange through autograd from kinetic and potential energy.

``d/dt dL/dqdot - dL/dq = Q(u)`` gives ``M(q) qddot = Q(u) + dL/dq - (d/dq dL/dqdot) qdot`` with
``M = d^2 L / dqdot^2``; every term is obtained by differentiating the Lagrangian written from positions alone.
"""

from __future__ import annotations

import torch


def euler_lagrange_accel(lagrangian, q: torch.Tensor, qdot: torch.Tensor, force: torch.Tensor) -> torch.Tensor:
    """qddot for one configuration: ``lagrangian(q, qdot) -> scalar``; ``q, qdot, force (n,)``."""
    M = torch.autograd.functional.hessian(lambda v: lagrangian(q, v), qdot)
    dL_dq = torch.autograd.functional.jacobian(lambda p: lagrangian(p, qdot), q)

    def dL_dqdot(p):
        return torch.autograd.functional.jacobian(lambda v: lagrangian(p, v), qdot, create_graph=True)

    mixed = torch.autograd.functional.jacobian(dL_dqdot, q)  # d/dq (dL/dqdot), (n, n)
    return torch.linalg.solve(M, force + dL_dq - mixed @ qdot)


def cartpole_lagrangian(m1, m2, l, g):
    def L(q, qdot):
        _, th = q[0], q[1]
        xd, thd = qdot[0], qdot[1]
        # positions: cart (x, 0), tip (x + l sin th, -l cos th); differentiate them for velocities
        tip_vx = xd + l * torch.cos(th) * thd
        tip_vy = l * torch.sin(th) * thd
        kinetic = 0.5 * m1 * xd**2 + 0.5 * m2 * (tip_vx**2 + tip_vy**2)
        potential = m2 * g * (-l * torch.cos(th))
        return kinetic - potential

    return L


def acrobot_lagrangian(m1, m2, l1, lc1, lc2, I1, I2, g):
    """Rigid links: each link's kinetic energy = translation of its centre of mass + rotation about it,
    with the centroidal inertia ``I_c = I_joint - m lc^2`` (parallel-axis theorem)."""

    def L(q, qdot):
        q1, q2 = q[0], q[1]
        w1, w2 = qdot[0], qdot[0] + qdot[1]
        c1_v = lc1 * w1 * torch.stack((torch.cos(q1), torch.sin(q1)))
        elbow_v = l1 * w1 * torch.stack((torch.cos(q1), torch.sin(q1)))
        c2_v = elbow_v + lc2 * w2 * torch.stack((torch.cos(q1 + q2), torch.sin(q1 + q2)))
        kinetic = (
            0.5 * m1 * (c1_v**2).sum()
            + 0.5 * (I1 - m1 * lc1**2) * w1**2
            + 0.5 * m2 * (c2_v**2).sum()
            + 0.5 * (I2 - m2 * lc2**2) * w2**2
        )
        y1 = -lc1 * torch.cos(q1)
        y2 = -l1 * torch.cos(q1) - lc2 * torch.cos(q1 + q2)
        potential = m1 * g * y1 + m2 * g * y2
        return kinetic - potential

    return L
