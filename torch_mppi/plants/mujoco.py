"""MuJoCo as the plant: E episodes of a system's twin in MuJoCo, stepped from a batch of states and controls, the
states read back in the controller's convention (``[q_1, q_1dot, q_2, q_2dot, ...]``).

The twin of each episode is built from that episode's parameters (a plant from :func:`torch_mppi.sim.mismatched`
carries them with the episode batch shape), so the perturbations of the closed loop are MuJoCo's masses:

- a :class:`~torch_mppi.systems.RigidBodySystem`: its URDF as MuJoCo reads it (``<compiler discardvisual
  fusestatic="false" balanceinertia="false">``: visuals dropped, fixed joints kept as bodies, inertias as given),
  then each link's mass set to the episode's and its inertia scaled with it; what the rigid-body model has and
  MuJoCo does not read from a URDF is set on the model: each joint's ``armature``; joint limits and contacts are
  off (the model has neither). A system with gravity compensation has each body's ``gravcomp`` at
  ``g0 m0 / (g m)``: MuJoCo adds the gravity torques of the nominal model (masses ``m0``, ``g0``), the ones the
  drives compensate, at every stage of a step. MuJoCo keeps its own friction (``frictionloss``, a constraint,
  where the model has a Coulomb torque);
- the acrobot and the two-link arm (:class:`~torch_mppi.systems.Acrobot`): two hinges in MJCF from ``m1, m2,
  l1, lc1, lc2, I1, I2, g`` (each link's inertia about its centre of mass ``I - m lc^2``);
- the cart-pole (:class:`~torch_mppi.systems.CartPole`): a slider and a hinge in MJCF, the cart of mass ``m1``,
  the pole's mass ``m2`` at its end ``l`` (a point mass: an inertia of ``1e-10 m2 l^2`` about it, which MuJoCo
  needs).

Each keeps MuJoCo's own integrator (``integrator``: ``"RK4"`` by default, ``"Euler"``, ``"implicitfast"``) at
``timestep``. ``mujoco`` is imported when a :class:`MujocoPlant` is built.
"""

from __future__ import annotations

import copy
import re

import numpy as np
import torch
from torch import Tensor

INTEGRATORS = ("RK4", "Euler", "implicitfast")


def supports(system) -> bool:
    """Whether :class:`MujocoPlant` has a MuJoCo twin of ``system``."""
    from torch_mppi.systems import Acrobot, CartPole, RigidBodySystem

    return isinstance(system, (RigidBodySystem, Acrobot, CartPole))


class MujocoPlant:
    """E episodes of ``system`` in MuJoCo, stepped together by :meth:`step`; ``system`` is the torch plant they
    stand for (its parameters one per episode, or shared): its sizes, state names and checks are the plant's."""

    def __init__(self, system, episodes: int = 1, timestep: float = 1e-3, integrator: str = "RK4") -> None:
        import mujoco

        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator={integrator!r} is not accepted: {', '.join(INTEGRATORS)} are")
        if not timestep > 0:
            raise ValueError(f"timestep={timestep!r} is not accepted: a number > 0 (s) is")
        if not supports(system):
            raise ValueError(f"plant=mujoco is not accepted for {type(system).__name__}: MuJoCo twins exist for the "
                             "cart-pole, the acrobot, the two-link arm and any RigidBodySystem (a URDF)")
        self.mujoco, self.system = mujoco, system
        for name, value in system.values.items():
            if isinstance(value, Tensor) and value.numel() not in (1, episodes):
                raise ValueError(f"the plant's {name} has {value.numel()} values: one, or one per episode "
                                 f"({episodes}), is accepted")
        models = [self._twin(system, e) for e in range(episodes)]
        for model in models:
            model.opt.timestep = float(timestep)
            model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
            model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
            model.jnt_limited[:] = 0
        self.models = models
        self.data = [mujoco.MjData(m) for m in models]
        for model, data in zip(self.models, self.data):
            mujoco.mj_setConst(model, data)  # (the masses were set after compiling)
        self.B = np.zeros((len(self.order), system.nu))  # the controls' generalized forces, the system's joint order
        for k, i in enumerate(self._actuated):
            self.B[i, k] = 1.0

    # -- the twins ------------------------------------------------------------------------------
    def _twin(self, system, e: int):
        from torch_mppi.systems import Acrobot, CartPole

        value = _episode_values(system, e)
        if isinstance(system, CartPole):
            self.order, self._actuated = [0, 1], [0]
            return self._compile(_cartpole_mjcf(**value))
        if isinstance(system, Acrobot):
            self.order, self._actuated = [0, 1], [1] if system.actuated == "elbow" else [0, 1]
            for i in (1, 2):
                if not value[f"I{i}"] > value[f"m{i}"] * value[f"lc{i}"] ** 2:
                    raise ValueError(f"I{i}={value[f'I{i}']:g} is not accepted for a MuJoCo twin: a link's inertia "
                                     f"about its joint must exceed m{i} lc{i}^2 = "
                                     f"{value[f'm{i}'] * value[f'lc{i}'] ** 2:g} (a body of positive inertia)")
            return self._compile(_acrobot_mjcf(**value))
        return self._rigid_body(system, value)

    def _compile(self, xml: str):
        return self.mujoco.MjModel.from_xml_string(xml)

    def _rigid_body(self, system, value: dict[str, float]):
        mujoco = self.mujoco
        if not hasattr(self, "_urdf_model"):  # one import of the URDF; each episode a copy with its masses
            ext = '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/></mujoco>'
            spec = mujoco.MjSpec.from_string(re.sub(r"(<robot[^>]*>)", r"\1" + ext, system.urdf, count=1))
            model = spec.compile()
            names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
            if sorted(names) != sorted(system.joint_names) or model.nq != len(names):
                raise ValueError(f"the URDF's joints in MuJoCo, {names}, are not the system's "
                                 f"{list(system.joint_names)}")
            self.order = [system.joint_names.index(n) for n in names]  # MuJoCo's joint k is the system's order[k]
            self._actuated = list(system.actuated_index)
            model.dof_armature[:] = np.array(system._armature)[self.order]
            self._urdf_model = model
        model = copy.deepcopy(self._urdf_model)
        model.opt.gravity[:] = (0.0, 0.0, -value["g"])
        nominal = getattr(system, "_nominal", None)  # the drives compensate the nominal model's gravity
        for p, link in system._mass_links.items():
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
            scale = value[p] / self._urdf_model.body_mass[b]
            model.body_mass[b] = value[p]
            model.body_inertia[b] = self._urdf_model.body_inertia[b] * scale
            if nominal is not None:
                model.body_gravcomp[b] = system._nominal_g * nominal[p] / (value["g"] * value[p])
        return model

    # -- stepping -------------------------------------------------------------------------------
    @property
    def episodes(self) -> int:
        return len(self.data)

    def step(self, x: Tensor, u: Tensor, dt: float) -> Tensor:
        """The states ``dt`` seconds after ``x (E, nx)`` under the controls ``u (E, nu)`` held (``E`` may be left
        out for one episode): MuJoCo's steps of ``timestep`` (``dt`` a whole number of them)."""
        single = x.ndim == 1
        xs = x.reshape(-1, self.system.nx).detach().cpu().double().numpy()
        us = u.reshape(-1, self.system.nu).detach().cpu().double().numpy()
        if len(xs) != self.episodes or len(us) != self.episodes:
            raise ValueError(f"x has {len(xs)} and u {len(us)} episodes: {self.episodes} are stepped")
        timestep = self.models[0].opt.timestep
        steps = round(dt / timestep)
        if steps < 1 or abs(steps * timestep - dt) > 1e-9 * max(1.0, dt):
            raise ValueError(f"dt={dt!r} is not accepted: a whole number of MuJoCo steps of {timestep} s is")
        out = np.empty_like(xs)
        forces = us @ self.B.T  # (E, joints), the system's joint order
        for e, (model, data) in enumerate(zip(self.models, self.data)):
            data.qpos[:] = xs[e, 0::2][self.order]
            data.qvel[:] = xs[e, 1::2][self.order]
            data.qfrc_applied[:] = forces[e][self.order]
            for _ in range(steps):
                self.mujoco.mj_step(model, data)
            out[e, 0::2][self.order] = data.qpos
            out[e, 1::2][self.order] = data.qvel
        result = torch.as_tensor(out, dtype=x.dtype, device=x.device)
        return result[0] if single else result.reshape(x.shape)


def _episode_values(system, e: int) -> dict[str, float]:
    """Episode ``e``'s parameters as numbers (a parameter given once is every episode's)."""
    out = {}
    for name, value in system.values.items():
        if isinstance(value, Tensor):
            flat = value.detach().reshape(-1)
            value = flat[e if flat.numel() > 1 else 0]
        out[name] = float(value)
    return out


def _acrobot_mjcf(m1, m2, l1, lc1, lc2, I1, I2, g, **_) -> str:
    """Two links on hinges about -y in the x-z plane, hanging along -z at zero (the closed-form convention)."""

    def link(name, m, lc, inertia):  # inertia about the centre of mass, across the link; a thin rod along it
        j = inertia - m * lc * lc
        return (f'<joint name="{name}" type="hinge" axis="0 -1 0"/>'
                f'<inertial pos="0 0 {-lc!r}" mass="{m!r}" diaginertia="{j!r} {j!r} {1e-3 * j!r}"/>')

    return (f'<mujoco model="acrobot"><option gravity="0 0 {-g!r}"/><worldbody>'
            f'<body name="link1">{link("q1", m1, lc1, I1)}'
            f'<body name="link2" pos="0 0 {-l1!r}">{link("q2", m2, lc2, I2)}</body>'
            '</body></worldbody></mujoco>')


def _cartpole_mjcf(m1, m2, l, g, **_) -> str:
    """A cart sliding along x and a pole hinged on it about -y, hanging along -z at zero."""
    point = 1e-10 * m2 * l * l
    return (f'<mujoco model="cartpole"><option gravity="0 0 {-g!r}"/><worldbody>'
            f'<body name="cart"><joint name="x" type="slide" axis="1 0 0"/>'
            f'<inertial pos="0 0 0" mass="{m1!r}" diaginertia="1 1 1"/>'
            f'<body name="pole"><joint name="theta" type="hinge" axis="0 -1 0"/>'
            f'<inertial pos="0 0 {-l!r}" mass="{m2!r}" diaginertia="{point!r} {point!r} {point!r}"/>'
            '</body></body></worldbody></mujoco>')
