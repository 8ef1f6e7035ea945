"""Rigid-body dynamics of a fixed-base kinematic tree from its URDF, torque controlled (Featherstone, *Rigid Body
Dynamics Algorithms*, 2008: spatial vectors, ch. 2; recursive Newton-Euler, ch. 5.3; composite rigid body, ch. 6.2).

``M(q) qddot + C(q, qdot) qdot + g(q) = B u - damping qdot - friction sign(qdot)``: the bias ``C qdot + g`` by the
recursive Newton-Euler algorithm at ``qddot = 0`` (gravity as an upward acceleration of the base), the mass
matrix ``M`` by the composite-rigid-body algorithm, ``qddot`` by a Cholesky factorisation of ``M``.

The algorithms are :mod:`torch_mppi.systems.featherstone`'s, written on components
(:mod:`torch_mppi.systems.spatial`): every scalar is a tensor of the batch shape or a constant of the URDF, folded
away where it is 0 or 1, so one call is one tensor program over every sample, a loop over the joints of the tree
only. This module reads the URDF (:mod:`torch_mppi.systems.urdf_tree`), holds the parameters and gives the system's
interface.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from torch_mppi.systems import spatial as sp
from torch_mppi.systems.base import ControlAffineSystem, per_state
from torch_mppi.systems.featherstone import (
    TINY,
    Topology,
    bias_forces,
    joint_poses,
    mass_matrix,
    unit_inertia,
    world_poses,
)
from torch_mppi.systems.urdf_tree import parameter_name, parse_tree
from torch_mppi.urdfs import packaged_urdf

GRAVITY = 9.81


class RigidBodySystem(ControlAffineSystem):
    """A fixed-base kinematic tree from a URDF (revolute, continuous, prismatic and fixed joints), driven by the
    torques (forces, on prismatic joints) of its actuated joints.

    State ``[q_1, q_1dot, q_2, q_2dot, ...]``, a joint's position and velocity side by side as the acrobot's, in
    the tree's depth-first order (:attr:`joint_names`); control ``u``, one torque per actuated joint::

        xdot = [qdot, M(q)^-1 (B u - C(q, qdot) qdot - g(q) - damping qdot - friction sign(qdot))]

    with the joints' ``<dynamics damping friction>`` (a viscous and a Coulomb term; no stiction), gravity ``g``
    along the world's -z. Parameters: ``g`` and one mass ``m_<link>`` per link with mass that moves (a heavier
    link has a proportionally larger inertia about its centre of mass; its centre stays where it was). The URDF's
    ``<limit>`` gives the bounds: ``effort`` the torque limit, ``lower``/``upper`` the joint limits
    (:attr:`q_min`, :attr:`q_max`; not enforced by the dynamics).

    Args:
        urdf: a packaged URDF name (``"two_link_arm"``, ``"acrobot"``, ``"arm7_torque"``), a path to a file, or
            URDF text.
        actuated: the names of the actuated joints (``B`` selects them, in the tree's order); default: every
            moving joint with a positive ``<limit effort>``.
        end_link: the end effector (:meth:`end_effector`, :meth:`tip`); default ``"tip"`` if there is such a link,
            else the child link of the last joint.
        home: the joint positions of :meth:`hanging`, the default start (zeros by default).
        upright: the joint positions of :meth:`upright`, the goal of the balance metrics (default ``home``).
        armature: the drives' reflected rotor inertia (kg m^2; kg on a prismatic joint), one number or one per
            joint, added to the diagonal of ``M`` (a URDF has no place for it; MuJoCo's joint ``armature``,
            Pinocchio's ``model.armature``). Default 0.
        gravity_compensation: the drives add the gravity torques of the model as built, ``g0(q)``, to the commanded
            ``u``, as a torque-controlled arm's own controller does: ``M qddot + C qdot + g(q) = u + g0(q)``. A copy
            with other masses or ``g`` (:meth:`replace`, a mismatched plant) keeps ``g0``, so its gravity is
            compensated as far as the nominal model knows it. Every moving joint must be actuated.
        u_max, u_min: torque bounds (default: the URDF's effort limits of the actuated joints), on ``u``.
    """

    #: the URDF's tree and text, read only when parameters are set or a copy is made
    RUNTIME = ControlAffineSystem.RUNTIME | {"_tree", "urdf"}

    def __init__(
        self,
        urdf: str = "two_link_arm",
        actuated: Sequence[str] | None = None,
        end_link: str | None = None,
        home: Sequence[float] | Tensor | None = None,
        upright: Sequence[float] | Tensor | None = None,
        armature: float | Sequence[float] = 0.0,
        gravity_compensation: bool = False,
        u_max: float | Sequence[float] | Tensor | None = None,
        u_min: float | Sequence[float] | Tensor | None = None,
        dtype: torch.dtype | None = None,
        device: torch.device | str | None = None,
        **params: float | Tensor,
    ) -> None:
        self.urdf = _urdf_text(urdf)
        tree = self._tree = parse_tree(self.urdf)
        joints = [b.joint for b in tree.bodies]
        if not joints:
            raise ValueError(f"urdf={tree.name!r} is not accepted: it has no revolute, continuous or prismatic joint")
        n = self.n_joints = len(joints)
        self.joint_names = tuple(j.name for j in joints)
        self.nx, self.position_index, self.velocity_index = 2 * n, tuple(range(0, 2 * n, 2)), tuple(range(1, 2 * n, 2))
        self.state_names = tuple(s for name in self.joint_names for s in (name, f"{name}_dot"))
        self.angle_mask = tuple(m for j in joints for m in (j.type != "prismatic", False))
        if actuated is None:
            actuated = [j.name for j in joints if j.effort > 0]
            if not actuated:
                raise ValueError(f"actuated=None is not accepted for {tree.name!r}: no joint has a <limit effort> > 0; "
                                 f"name the actuated joints among {list(self.joint_names)}")
        actuated = [actuated] if isinstance(actuated, str) else list(actuated)
        for name in actuated:
            if name not in self.joint_names:
                fixed = [j for j in _all_joints(self.urdf) if j not in self.joint_names]
                also = f" (fixed joints {fixed} move nothing)" if fixed else ""
                raise ValueError(f"actuated={actuated} is not accepted: {name!r} is not a moving joint of "
                                 f"{tree.name!r}; its moving joints are {list(self.joint_names)}{also}")
        self.actuated = tuple(sorted(set(actuated), key=self.joint_names.index))
        self.actuated_index = tuple(self.joint_names.index(a) for a in self.actuated)
        self.nu = len(self.actuated)
        self.control_names = tuple(f"tau_{a}" for a in self.actuated)
        efforts = [joints[i].effort for i in self.actuated_index]
        if u_max is None and not all(e > 0 for e in efforts):
            missing = [a for a, e in zip(self.actuated, efforts) if not e > 0]
            raise ValueError(f"u_max=None is not accepted: the actuated joints {missing} have no <limit effort> > 0 in "
                             "the URDF; give u_max")
        self.default_u_max = torch.tensor(efforts, dtype=torch.float64) if all(e > 0 for e in efforts) else 1.0
        self.end_link = end_link or ("tip" if "tip" in tree.link_body else joints[-1].child)
        if self.end_link not in tree.link_body:
            raise ValueError(f"end_link={self.end_link!r} is not accepted: the links are {tree.links}")
        # what the dynamics read: the tree's shape and the joints' numbers, as plain values
        self._parents = tuple(b.parent for b in tree.bodies)
        self._damping = tuple(j.damping for j in joints)
        self._friction = tuple(j.friction for j in joints)
        values = [float(armature)] * n if isinstance(armature, (int, float)) else [float(a) for a in armature]
        if len(values) != n or not all(math.isfinite(a) and a >= 0 for a in values):
            raise ValueError(f"armature={armature!r} is not accepted: a finite number >= 0, or one per joint "
                             f"({', '.join(self.joint_names)}), is")
        self._armature = tuple(values)
        self._top = Topology.of(tree, self._armature)  # what the algorithms read (torch_mppi.systems.featherstone)
        self._link_inertia = {name: unit_inertia(tree, name) for name in tree.inertials}
        body = tree.link_body[self.end_link][0]
        chain = []
        while body >= 0:
            chain.append(body)
            body = self._parents[body]
        self.joint_index = tuple(2 * i for i in reversed(chain))  # the recording's joints: root to end link
        moving = [name for name in tree.links if tree.link_body[name][0] >= 0 and name in tree.inertials]
        self._mass_links = {parameter_name(name): name for name in moving}
        self.defaults = {**{p: tree.inertials[name].mass for p, name in self._mass_links.items()}, "g": GRAVITY}
        self.mass_groups = {p: (p,) for p in self._mass_links}  # (the link's inertia follows its mass in setup)
        self._nominal, self._nominal_g = None, GRAVITY  # the compensated gravity's masses and g
        if gravity_compensation:
            if len(self.actuated) != n:
                passive = [j for j in self.joint_names if j not in self.actuated]
                raise ValueError(f"gravity_compensation=True is not accepted with the passive joints {passive}: the "
                                 "drives compensate gravity where there are drives; actuate every joint")
            given = {p: params.get(p, v) for p, v in self.defaults.items()}
            if not all(isinstance(v, (int, float)) for v in given.values()):
                raise ValueError("gravity_compensation=True is not accepted with tensor parameters: the nominal "
                                 "model's masses and g are numbers")
            self._nominal = {p: float(given[p]) for p in self._mass_links}
            self._nominal_g = float(given["g"])
        super().__init__(u_max=u_max, u_min=u_min, dtype=dtype, device=device, **params)
        self.q_min = torch.tensor([j.lower for j in joints], dtype=self.dtype, device=self.device)
        self.q_max = torch.tensor([j.upper for j in joints], dtype=self.dtype, device=self.device)
        self.home = self._joint_vector("home", home, torch.zeros(n))
        self.upright_q = self._joint_vector("upright", upright, self.home)
        self._check_mass_matrix()

    def _joint_vector(self, key: str, value, default: Tensor) -> Tensor:
        t = default if value is None else torch.as_tensor(value, dtype=torch.float64)
        if t.shape != (self.n_joints,) or not bool(torch.isfinite(t).all()):
            raise ValueError(f"{key}={t.tolist()} is not accepted: {self.n_joints} finite joint positions "
                             f"({', '.join(self.joint_names)}) are")
        return t.to(dtype=self.dtype, device=self.device)

    def _check_mass_matrix(self) -> None:
        """Refuse a tree whose mass matrix at the home pose is singular (a joint that moves no inertia)."""
        M = self.to(torch.float64).mass_matrix(self.hanging().to(torch.float64)).numpy()
        for k in range(1, self.n_joints + 1):
            if np.linalg.eigvalsh(M[:k, :k]).min() <= 1e-12 * max(1.0, float(np.abs(M).max())):
                raise ValueError(f"the joints up to {self.joint_names[k - 1]!r} are not accepted: the mass matrix "
                                 "at the home pose is singular there (a joint that moves no mass or inertia); "
                                 "every moving joint needs links with mass beyond it")

    # -- parameters ---------------------------------------------------------------------------------
    def setup(self) -> None:
        """Each body's inertia about its origin, in its frame, from the masses: ``sum_l m_l (1, c_l, J_l)`` over
        its links ``l`` (mass, first moment ``m c``, rotational inertia ``m J``, ``J`` the link's inertia per kg
        about the body's origin), so a link's inertia about its centre of mass scales with its mass. With gravity
        compensation, the weights of the gravity that is left, ``g m_l - g0 m0_l`` (the compensation's ``g0``,
        ``m0``: the values built with), in place of ``g m_l``: zero, and no gravity at all, for the nominal model."""
        self._inertias = self._body_inertias({p: self.params[p] for p in self._mass_links})
        self._up = (0.0, 0.0, self.g)  # the base's acceleration: gravity, upwards
        self._gravity = None  # (the weighted inertias and the up of the gravity pass, when it is separate)
        if self._nominal is not None:
            weights = {}
            for p, m0 in self._nominal.items():
                g, m = self.values["g"], self.values[p]
                numbers = isinstance(g, float) and isinstance(m, float)
                weights[p] = g * m - self._nominal_g * m0 if numbers else self.g * self.params[p] - self._nominal_g * m0
            if not all(isinstance(w, float) and w == 0.0 for w in weights.values()):
                self._gravity = (self._body_inertias(weights), (0.0, 0.0, 1.0))

    def _body_inertias(self, masses: dict) -> tuple:
        inertias = []
        for b in self._tree.bodies:
            m, h, J = 0.0, sp.ZERO, sp.diagonal(0.0)
            for name in b.links:
                if name in self._link_inertia:
                    mass = masses[parameter_name(name)]
                    c, unit = self._link_inertia[name]
                    m, h, J = sp.add(m, mass), sp.vadd(h, sp.scale(mass, c)), sp.madd(J, sp.mscale(mass, unit))
            inertias.append((m, h, J))
        return tuple(inertias)

    def to(self, *args, **kwargs) -> RigidBodySystem:
        new = super().to(*args, **kwargs)
        for name in ("q_min", "q_max", "home", "upright_q"):
            setattr(new, name, getattr(self, name).to(new.u_max))
        return new

    # -- the algorithms -----------------------------------------------------------------------------
    def _terms(self, x: Tensor) -> tuple[list[Tensor], list[Tensor], list]:
        """``(q, qdot, poses)`` of states ``x (..., nx)``: each body's pose in its parent body, ``(R, p)``; ``R``
        takes the body's coordinates to the parent's, ``p`` is the body's origin in the parent's."""
        parts = x.unbind(-1)
        q, qdot = list(parts[0::2]), list(parts[1::2])
        return q, qdot, joint_poses(self._top, q)

    def _state_terms(self, x: Tensor) -> tuple[list[Tensor], list[Tensor], list]:
        return per_state(x, self, "terms", lambda: self._terms(x))

    def _bias(self, qdot: list, poses: list) -> list[sp.Scalar]:
        """``C(q, qdot) qdot + g(q)`` per joint (:func:`~torch_mppi.systems.featherstone.bias_forces`), with gravity
        compensation ``C qdot`` and the gravity the nominal compensation leaves, by a second pass at rest."""
        if self._nominal is None:
            return bias_forces(self._top, qdot, poses, self._up, self._inertias)
        tau = bias_forces(self._top, qdot, poses, sp.ZERO, self._inertias)
        if self._gravity is None:
            return tau
        inertias, up = self._gravity
        left = bias_forces(self._top, [0.0] * self.n_joints, poses, up, inertias)
        return [sp.add(a, b) for a, b in zip(tau, left)]

    # -- the interface ------------------------------------------------------------------------------
    def dynamics(self, x: Tensor, u: Tensor) -> Tensor:
        """``[qdot, qddot]`` interleaved as the state: ``(..., nx), (..., nu)`` -> ``(..., nx)``."""
        q, qdot, poses = self._state_terms(x)
        bias = self._bias(qdot, poses)
        controls = u.unbind(-1)
        forces = []
        for i in range(self.n_joints):
            f = sp.neg(bias[i])
            if self._damping[i]:
                f = sp.sub(f, sp.mul(self._damping[i], qdot[i]))
            if self._friction[i]:
                f = sp.sub(f, sp.mul(self._friction[i], torch.sign(qdot[i])))
            if i in self.actuated_index:
                f = sp.add(f, controls[self.actuated_index.index(i)])
            forces.append(f)
        qddot = sp.cholesky_solve(mass_matrix(self._top, poses, self._inertias), forces)
        like = torch.broadcast_tensors(*(sp.value(t) for t in (*qdot, *qddot) if not sp.const(t)))[0]
        parts = []
        for i in range(self.n_joints):
            parts += [sp.as_tensor(qdot[i], like), sp.as_tensor(qddot[i], like)]
        return torch.stack(parts, dim=-1)

    def _vector(self, values: Sequence[sp.Scalar], x: Tensor) -> Tensor:
        """Scalars as one tensor ``(..., len(values))`` (traced for compiling, the components kept)."""
        like = x[..., 0]
        tensors = [sp.as_tensor(v, like) if sp.const(v) else sp.value(v) for v in values]
        shape = torch.broadcast_shapes(*(t.shape for t in tensors))
        return torch.stack([t.expand(shape) for t in tensors], -1)

    def _matrix(self, rows: list[list[sp.Scalar]], x: Tensor) -> Tensor:
        like = x[..., 0]
        tensors = [[sp.as_tensor(v, like) if sp.const(v) else sp.value(v) for v in row] for row in rows]
        shape = torch.broadcast_shapes(*(t.shape for row in tensors for t in row))
        return torch.stack([torch.stack([t.expand(shape) for t in row], -1) for row in tensors], -2)

    def mass_matrix(self, x: Tensor) -> Tensor:
        """``M(q)``: ``(..., nx)`` -> ``(..., n, n)``."""
        M = mass_matrix(self._top, self._terms(x)[2], self._inertias)
        n = self.n_joints
        return self._matrix([[M[max(i, j)][min(i, j)] for j in range(n)] for i in range(n)], x)

    def bias(self, x: Tensor) -> Tensor:
        """``C(q, qdot) qdot + g(q)``: ``(..., nx)`` -> ``(..., n)``."""
        q, qdot, poses = self._terms(x)
        return self._vector(self._bias(qdot, poses), x)

    def gravity_torques(self, x: Tensor, nominal: bool = False) -> Tensor:
        """``g(q)``, the gravity torques at the positions of ``x (..., nx)`` (its velocities are not read) ->
        ``(..., n)``; ``nominal=True``: of the model as built, what gravity compensation adds."""
        poses = self._terms(x)[2]
        if nominal:
            masses = self._nominal if self._nominal is not None else dict(self.values)
            inertias, up = self._body_inertias(masses), (0.0, 0.0, self._nominal_g if self._nominal else self.g)
        else:
            inertias, up = self._inertias, self._up
        return self._vector(bias_forces(self._top, [0.0] * self.n_joints, poses, up, inertias), x)

    def link_poses(self, x: Tensor) -> list:
        """Each body's world pose ``(R, p)`` (rotation rows and position as scalars) for states ``(..., nx)``."""
        return per_state(x, self, "world", lambda: world_poses(self._top, self._state_terms(x)[2]))

    def points(self, x: Tensor, link: str, local: Sequence[Sequence[float]]) -> list[sp.Vec]:
        """World positions of points ``local`` (3-vectors in ``link``'s frame) as scalar triples."""
        body, pose = self._tree.link_body[link]
        at_body = [sp.constants(pose[:3, :3] @ np.asarray(v, dtype=np.float64) + pose[:3, 3], TINY) for v in local]
        if body < 0:
            return at_body
        R, p = self.link_poses(x)[body]
        return [sp.vadd(p, sp.mv(R, v)) for v in at_body]

    def end_effector(self, x: Tensor) -> Tensor:
        """World position of :attr:`end_link` (z up): ``(..., nx)`` -> ``(..., 3)``."""
        point = self.points(x, self.end_link, [(0.0, 0.0, 0.0)])[0]
        return self._vector(point, x)

    def tip(self, x: Tensor) -> Tensor:
        """The end effector in the plane of the planar systems, world ``(x, z)``."""
        return self.end_effector(x)[..., (0, 2)]

    def energy(self, x: Tensor) -> Tensor:
        """``1/2 qdot^T M qdot + g sum_bodies (m z_origin + (R h)_z)``: ``(..., nx)`` -> ``(...)``."""
        q, qdot, poses = self._terms(x)
        M = mass_matrix(self._top, poses, self._inertias)
        kinetic: sp.Scalar = 0.0
        for i in range(self.n_joints):  # 1/2 sum_ij M_ij qd_i qd_j over the lower triangle
            kinetic = sp.add(kinetic, sp.mul(0.5, sp.mul(M[i][i], sp.mul(qdot[i], qdot[i]))),
                             *(sp.mul(M[i][j], sp.mul(qdot[i], qdot[j])) for j in range(i)))
        potential: sp.Scalar = 0.0
        for (R, p), (m, h, _) in zip(world_poses(self._top, poses), self._inertias):
            potential = sp.add(potential, sp.mul(self.g, sp.add(sp.mul(m, p[2]), sp.mv(R, h)[2])))
        return sp.as_tensor(sp.add(kinetic, potential), x[..., 0])

    def actuated_velocity(self, x: Tensor) -> Tensor:
        return x[..., [2 * i + 1 for i in self.actuated_index]]

    def _state(self, q: Tensor) -> Tensor:
        return torch.stack((q, torch.zeros_like(q)), -1).reshape(-1)

    def hanging(self) -> Tensor:
        """The home pose at rest, the default start."""
        return self._state(self.home)

    def upright(self) -> Tensor:
        """The ``upright`` pose at rest (the home pose unless given)."""
        return self._state(self.upright_q)


def _urdf_text(urdf: str) -> str:
    """The URDF's text from a packaged name, a file's path or the text itself; a path that cannot be read, or a
    name that is neither a file nor packaged, is refused in one line."""
    if urdf.lstrip().startswith("<"):
        return urdf
    path = Path(urdf).expanduser()
    if path.suffix == ".urdf" or path.is_file():
        try:
            return path.read_text()
        except OSError as err:
            raise ValueError(f"urdf={urdf} is not accepted: {err.strerror or err} ({path.resolve()}); a readable "
                             ".urdf file's path, a packaged name or URDF text is accepted") from err
    try:
        return packaged_urdf(urdf)
    except ValueError as err:
        raise ValueError(f"urdf={urdf} is not accepted: it is neither a file nor a packaged URDF ({err}); a .urdf "
                         "file's path or URDF text is accepted") from err


def _all_joints(text: str) -> list[str]:
    return [el.get("name", "") for el in ET.fromstring(text).findall("joint")]




class Arm7Torque(RigidBodySystem):
    """The 7-joint arm of ``torch_mppi/urdf/arm7_torque.urdf`` (the kinematic :class:`~torch_mppi.systems.Arm7`'s
    joints, with this project's aluminium links), torque controlled on top of its drives' gravity compensation (as
    a torque-controlled arm's interface is: the commanded torque ``u`` plus ``g0(q)`` of the nominal model),
    starting at rest in the ready pose. Each drive's reflected rotor inertia is :attr:`ARMATURE` (a small motor's
    rotor, about 1e-5 kg m^2, through a 100:1 gear)."""

    READY = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
    ARMATURE = 0.1  # kg m^2, every joint

    def __init__(self, home: Sequence[float] | Tensor | None = None, armature: float | Sequence[float] = ARMATURE,
                 gravity_compensation: bool = True, **kwargs) -> None:
        super().__init__(urdf="arm7_torque", home=self.READY if home is None else home, armature=armature,
                         gravity_compensation=gravity_compensation, **kwargs)
