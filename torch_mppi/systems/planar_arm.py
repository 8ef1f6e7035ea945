"""Kinematic arms described by URDF files in the package, controlled by their joint velocities.

State ``q`` (the joint angles), control ``u`` (the joint velocities): ``qdot = G u`` with ``G = I`` and
``f = 0``. The end effector comes from batched forward kinematics of the URDF (pytorch-kinematics), so a
reaching cost (:class:`ReachCost`) evaluates every one of the K sampled states of a rollout step in one call.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

from torch_mppi.kinematics import Kinematics
from torch_mppi.systems.base import ControlAffineSystem
from torch_mppi.urdfs import packaged_urdf


class KinematicArm(ControlAffineSystem):
    """A serial arm from a URDF, joint-velocity controlled: ``qdot = u`` (``f = 0``, ``G = I``).

    Args:
        urdf: a packaged URDF name (``"planar_arm"``, ``"arm7"``) or URDF text.
        end_link: the end-effector link.
        home: the initial joint angles (:meth:`hanging`, the default start); zeros by default.
        u_max, u_min: joint-velocity bounds (rad/s); default: the URDF's velocity limits.
    """

    defaults: dict[str, float] = {}
    position_index = ()  # no velocities in the state: integrators treat the state as a whole
    velocity_index = ()

    def __init__(
        self,
        urdf: str = "planar_arm",
        end_link: str = "tip",
        home: Sequence[float] | Tensor | None = None,
        u_max: float | Tensor | None = None,
        u_min: float | Tensor | None = None,
        dtype: torch.dtype | None = None,
        device: torch.device | str | None = None,
    ) -> None:
        text = urdf if urdf.lstrip().startswith("<") else packaged_urdf(urdf)
        self.urdf, self.end_link = text, end_link
        self.kinematics = Kinematics(text, end_link, dtype=dtype, device=device)
        n = self.kinematics.n_joints
        self.nx = self.nu = n
        self.state_names = tuple(self.kinematics.joint_names)
        self.control_names = tuple(f"{name}_velocity" for name in self.kinematics.joint_names)
        self.angle_mask = (True,) * n
        self.joint_index = tuple(range(n))
        _, high = self.kinematics.chain.get_joint_velocity_limits()
        limited = all(math.isfinite(v) and v > 0 for v in high)
        self.default_u_max = torch.tensor(high) if limited else 1.0  # pytorch-kinematics: symmetric limits
        super().__init__(u_max=u_max, u_min=u_min, dtype=dtype, device=device)
        lo, hi = self.kinematics.chain.get_joint_limits()
        self.q_min = torch.tensor(lo, dtype=self.dtype, device=self.device)
        self.q_max = torch.tensor(hi, dtype=self.dtype, device=self.device)
        home_t = torch.zeros(n) if home is None else torch.as_tensor(home)
        if home_t.shape != (n,):
            names = ", ".join(self.state_names)
            raise ValueError(f"home={home_t.tolist()} is not accepted: {n} joint angles ({names}) are")
        self.home = home_t.to(dtype=self.dtype, device=self.device)

    def to(self, *args, **kwargs) -> KinematicArm:
        new = super().to(*args, **kwargs)
        new.kinematics = Kinematics(self.urdf, self.end_link, dtype=new.dtype, device=new.device)
        new.q_min, new.q_max = self.q_min.to(new.u_max), self.q_max.to(new.u_max)
        new.home = self.home.to(new.u_max)
        return new

    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        """``qdot = u``: ``(..., n), (..., n)`` -> ``(..., n)``."""
        return (u + torch.zeros_like(x)).to(x.dtype)

    def end_effector(self, x: Tensor) -> Tensor:
        """World position of the end effector (z up), ``(..., n)`` -> ``(..., 3)``."""
        return self.kinematics.end_effector(x)

    def tip(self, x: Tensor) -> Tensor:
        """The end effector in plane coordinates, world ``(x, z)``: exact for a planar arm, a projection else."""
        return self.end_effector(x)[..., (0, 2)]

    def energy(self, x: Tensor) -> Tensor:
        """A kinematic arm has no mass model: zero."""
        return x.new_zeros(x.shape[:-1])

    def actuated_velocity(self, x: Tensor) -> Tensor:
        """No forces in a kinematic model: the input power is reported as zero."""
        return torch.zeros_like(x)

    def hanging(self) -> Tensor:
        """The home pose, the default start."""
        return self.home.clone()

    def upright(self) -> Tensor:
        """The home pose (a kinematic arm has no balanced goal; tip-height metrics are not meaningful)."""
        return self.home.clone()


class PlanarArm(KinematicArm):
    """The 3-link planar arm of ``torch_mppi/urdf/planar_arm.urdf`` (links 0.5, 0.4, 0.3 m along +x at zero).

    The end effector in the plane is ``sum_i l_i (cos(q_1 + .. + q_i), sin(q_1 + .. + q_i))``.
    """

    def __init__(self, home: Sequence[float] | Tensor | None = None, **kwargs) -> None:
        super().__init__(urdf="planar_arm", home=(0.5, -0.5, -0.5) if home is None else home, **kwargs)


class Arm7(KinematicArm):
    """The 7-joint spatial arm of ``torch_mppi/urdf/arm7.urdf``, starting in its ready pose."""

    READY = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)

    def __init__(self, home: Sequence[float] | Tensor | None = None, **kwargs) -> None:
        super().__init__(urdf="arm7", home=self.READY if home is None else home, **kwargs)
