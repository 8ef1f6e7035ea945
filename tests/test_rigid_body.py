"""torch_mppi.systems.rigid_body: the dynamics of a URDF against Pinocchio (ABA, RNEA, CRBA) and MuJoCo
(``mj_forward``'s ``qacc``) on seeded random states and torques of every packaged URDF with masses and of a branched
tree with prismatic, fixed and continuous joints, damping and friction (float64, 1e-9 relative); the packaged
two-link arm and acrobot against the closed-form ``Acrobot``; refusals; batching, parameters, the controllers."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
import torch

from torch_mppi.systems import Acrobot
from torch_mppi.systems.rigid_body import Arm7Torque, RigidBodySystem
from torch_mppi.urdfs import packaged_urdf

F64 = torch.float64
MASSIVE = ("two_link_arm", "acrobot", "arm7_torque")  # the packaged URDFs with masses
KINEMATIC = ("planar_arm", "arm7")  # the packaged URDFs of the kinematic arms: no masses

# A tree that the packaged arms are not: a prismatic base joint, a fixed joint whose link is merged into its parent,
# two branches, a continuous joint, axes off the frame's, full inertias off the links' origins, damping, friction.
BRANCHED = """<?xml version="1.0"?>
<robot name="branched">
  <link name="base"/>
  <link name="carriage"><inertial><origin xyz="0.01 -0.02 0.03" rpy="0.1 0.2 0.3"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0.002" ixz="-0.001" iyy="0.03" iyz="0.003" izz="0.025"/></inertial></link>
  <link name="plate"><inertial><origin xyz="0.05 0 0.01"/><mass value="0.5"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial></link>
  <link name="thigh"><inertial><origin xyz="0 0.02 -0.2" rpy="0.3 -0.1 0.2"/><mass value="1.2"/>
    <inertia ixx="0.016" ixy="-0.001" ixz="0.0005" iyy="0.015" iyz="0.001" izz="0.004"/></inertial></link>
  <link name="shin"><inertial><origin xyz="0.01 0 -0.15"/><mass value="0.8"/>
    <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.001"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0 0 0.15"/><mass value="0.6"/>
    <inertia ixx="0.0045" ixy="0" ixz="0.0002" iyy="0.0045" iyz="0" izz="0.0008"/></inertial></link>
  <link name="hand"><inertial><origin xyz="0.02 0.01 0"/><mass value="0.3"/>
    <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0005"/></inertial></link>
  <link name="tail"><inertial><origin xyz="-0.1 0 0"/><mass value="0.4"/>
    <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0015"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="carriage"/>
    <origin xyz="0.1 0 0.2" rpy="0.1 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="50" velocity="2"/>
    <dynamics damping="0.5"/></joint>
  <joint name="mount" type="fixed"><parent link="carriage"/><child link="plate"/>
    <origin xyz="0 0.05 0.1" rpy="0.3 0.2 0.1"/></joint>
  <joint name="hip" type="revolute"><parent link="plate"/><child link="thigh"/>
    <origin xyz="0.2 0 0" rpy="0 0.5 0"/><axis xyz="0 0.6 0.8"/><limit lower="-2" upper="2" effort="30" velocity="5"/>
    <dynamics damping="0.3" friction="0.2"/></joint>
  <joint name="knee" type="continuous"><parent link="thigh"/><child link="shin"/>
    <origin xyz="0 0 -0.4"/><axis xyz="1 0 0"/><limit effort="20" velocity="5"/></joint>
  <joint name="arm" type="revolute"><parent link="plate"/><child link="upper"/>
    <origin xyz="-0.2 0.1 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="wrist" type="prismatic"><parent link="upper"/><child link="hand"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-0.2" upper="0.2" effort="10" velocity="1"/>
    <dynamics friction="0.1"/></joint>
  <joint name="tail" type="revolute"><parent link="base"/><child link="tail"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="5"/></joint>
</robot>
"""
CASES = {**{name: packaged_urdf(name) for name in MASSIVE}, "branched": BRANCHED}
ARMATURE = {"arm7_torque": 0.1, "branched": [0.0, 0.02, 0.0, 0.01, 0.005, 0.0]}  # the drives' rotor inertia


def random_batch(system: RigidBodySystem, count: int, seed: int):
    """``count`` seeded states ``x (count, nx)`` (positions in [-pi, pi], prismatic ones in [-0.5, 0.5],
    velocities N(0, 2^2)) and joint forces ``tau (count, n)`` (N(0, 3^2))."""
    rng = np.random.default_rng(seed)
    n = system.n_joints
    q = rng.uniform(-np.pi, np.pi, (count, n))
    prismatic = [system.angle_mask[2 * i] is False for i in range(n)]
    q[:, prismatic] *= 0.5 / np.pi
    v = rng.normal(0.0, 2.0, (count, n))
    x = np.stack((q, v), -1).reshape(count, 2 * n)
    return torch.tensor(x), torch.tensor(rng.normal(0.0, 3.0, (count, n)))


def all_actuated(text: str, dtype=F64, armature=0.0) -> RigidBodySystem:
    names = [j for j, kind in re.findall(r'<joint name="([^"]+)" type="([a-z]+)"', text) if kind != "fixed"]
    return RigidBodySystem(text, actuated=names, u_max=100.0, armature=armature, dtype=dtype)


def relative(a, b) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(np.asarray(b)).max(), 1e-300))


def passive_forces(system: RigidBodySystem, x: torch.Tensor) -> np.ndarray:
    """``-damping qdot - friction sign(qdot)`` per joint, ``(count, n)``."""
    v = x[:, 1::2].numpy()
    return -np.array(system._damping) * v - np.array(system._friction) * np.sign(v)


# -- Pinocchio --------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
def test_pinocchio_aba_rnea_and_crba_agree(name):
    pin = pytest.importorskip("pinocchio")
    text = CASES[name]
    system = all_actuated(text, armature=ARMATURE.get(name, 0.0))
    model = pin.buildModelFromXML(text)
    joints = [model.names[j] for j in range(1, model.njoints)]
    assert sorted(joints) == sorted(system.joint_names)
    order = [system.joint_names.index(j) for j in joints]  # Pinocchio's joint k is ours order[k]
    model.armature = np.array(system._armature)[order]
    data = model.createData()
    x, tau = random_batch(system, 20, seed=1)
    ours_qddot = system.dynamics(x, tau)[:, 1::2].numpy()
    ours_M, ours_bias = system.mass_matrix(x).numpy(), system.bias(x).numpy()
    passive = passive_forces(system, x)
    for k in range(len(x)):
        q, v = x[k, 0::2].numpy(), x[k, 1::2].numpy()
        qp, vp = np.zeros(model.nq), np.zeros(model.nv)
        for j in range(1, model.njoints):
            i, at = order[j - 1], model.idx_qs[j]
            qp[at:at + model.nqs[j]] = [np.cos(q[i]), np.sin(q[i])] if model.nqs[j] == 2 else [q[i]]  # continuous
            vp[model.idx_vs[j]] = v[i]
        forces = (tau[k].numpy() + passive[k])[order]  # Pinocchio's ABA has no damping or friction: given as forces
        assert relative(ours_qddot[k][order], pin.aba(model, data, qp, vp, forces)) <= 1e-9
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T  # (CRBA fills the upper triangle)
        assert relative(ours_M[k][np.ix_(order, order)], M) <= 1e-9
        assert relative(ours_bias[k][order], pin.rnea(model, data, qp, vp, np.zeros(model.nv))) <= 1e-9


# -- MuJoCo ------------------------------------------------------------------------------------------
def mujoco_model(text: str):
    """The URDF in MuJoCo: visuals dropped, fixed joints kept as bodies (no fusing), inertias as given; no contacts,
    no joint limits (constraints the rigid-body dynamics do not have); dry friction (MuJoCo's constraint-based
    ``frictionloss``) removed, to be added back as a force."""
    mujoco = pytest.importorskip("mujoco")
    ext = '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/></mujoco>'
    model = mujoco.MjModel.from_xml_string(re.sub(r"(<robot[^>]*>)", r"\1" + ext, text, count=1))
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    model.jnt_limited[:] = 0
    model.dof_frictionloss[:] = 0.0
    return mujoco, model


@pytest.mark.parametrize("name", CASES)
def test_mujoco_forward_acceleration_agrees(name):
    text = CASES[name]
    mujoco, model = mujoco_model(text)
    system = all_actuated(text, armature=ARMATURE.get(name, 0.0))
    joints = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    order = [system.joint_names.index(j) for j in joints]
    model.dof_armature[:] = np.array(system._armature)[order]
    data = mujoco.MjData(model)
    assert model.nq == model.nv == len(order)
    np.testing.assert_allclose(model.dof_damping, np.array(system._damping)[order])  # the damping mapped by MuJoCo
    x, tau = random_batch(system, 20, seed=2)
    ours = system.dynamics(x, tau)[:, 1::2].numpy()
    friction = passive_forces(system, x) + np.array(system._damping) * x[:, 1::2].numpy()  # the friction alone
    for k in range(len(x)):
        data.qpos[:] = x[k, 0::2].numpy()[order]
        data.qvel[:] = x[k, 1::2].numpy()[order]
        data.qfrc_applied[:] = (tau[k].numpy() + friction[k])[order]
        mujoco.mj_forward(model, data)
        assert relative(ours[k][order], data.qacc) <= 1e-9


# -- the closed-form acrobot -------------------------------------------------------------------------
@pytest.mark.parametrize(("urdf", "actuated", "closed_form"), [
    ("two_link_arm", None, "both"),
    ("acrobot", None, "elbow"),
    ("two_link_arm", ["elbow"], "elbow"),
])
def test_the_packaged_two_link_arm_and_acrobot_are_the_closed_form_ones(urdf, actuated, closed_form):
    ours = RigidBodySystem(urdf, actuated=actuated, dtype=F64)
    reference = Acrobot(actuated=closed_form, dtype=F64)
    assert ours.nu == reference.nu and ours.control_names == reference.control_names
    assert ours.u_max.tolist() == reference.u_max.tolist() == [20.0] * ours.nu
    g = torch.Generator().manual_seed(3)
    x = torch.randn(2000, 4, generator=g, dtype=F64) * torch.tensor([3.0, 4.0, 3.0, 4.0], dtype=F64)
    u = 10 * torch.randn(2000, ours.nu, generator=g, dtype=F64)
    a, b = ours.dynamics(x, u), reference.dynamics(x, u)
    assert relative(a, b) <= 1e-10  # the same state, no mapping: q1 from the downward vertical, q2 relative
    torch.testing.assert_close(ours.energy(x), reference.energy(x), rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(ours.tip(x), reference.tip(x), rtol=1e-12, atol=1e-12)
    heavier = ours.replace(m_link2=1.3)  # a heavier link: its inertia in proportion, as the acrobot's mass group
    assert relative(heavier.dynamics(x, u), reference.replace(m2=1.3, I2=1.3 / 3).dynamics(x, u)) <= 1e-10


def test_the_arm7_torque_inertials_are_the_stated_aluminium_shells():
    """Each moving link of arm7_torque.urdf is its drawn cylinder or sphere as an aluminium shell (2700 kg/m^3,
    6 mm wall), as its comment states."""
    text = packaged_urdf("arm7_torque")
    rho, wall = 2700.0, 0.006
    links = re.findall(r'<link name="(link\d)">(.*?)</link>', text, re.S)
    assert [n for n, _ in links] == [f"link{i}" for i in range(1, 8)]
    for name, body in links:
        mass = float(re.search(r'<mass value="([^"]+)"', body).group(1))
        inertia = [float(v) for v in re.search(r'ixx="([^"]+)".*iyy="([^"]+)".*izz="([^"]+)"', body, re.S).groups()]
        visual = body[body.index("<visual>"):]
        sphere = re.search(r'<sphere radius="([^"]+)"', visual)
        if sphere:
            R = float(sphere.group(1))
            r = R - wall
            m = rho * 4 / 3 * math.pi * (R**3 - r**3)
            expected = [0.4 * m * (R**5 - r**5) / (R**3 - r**3)] * 3
        else:
            R, L = (float(v) for v in re.search(r'<cylinder radius="([^"]+)" length="([^"]+)"', visual).groups())
            r = R - wall
            m = rho * math.pi * (R * R - r * r) * L
            across = m * (3 * (R * R + r * r) + L * L) / 12
            expected = [across, across, m * (R * R + r * r) / 2]
        assert mass == pytest.approx(m, rel=1e-5) and inertia == pytest.approx(expected, rel=1e-5), name
    total = sum(float(v) for v in re.findall(r'<mass value="([^"]+)"', text))
    assert f"{total:.2f} kg moving in all" in text


# -- refusals ------------------------------------------------------------------------------------------
def test_a_non_positive_definite_inertia_is_refused_in_one_line():
    text = BRANCHED.replace('ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.001"',
                            'ixx="0.006" ixy="0.01" ixz="0" iyy="0.006" iyz="0" izz="0.001"')
    with pytest.raises(ValueError, match=r"^link 'shin' inertia \(ixx=0.006, ixy=0.01, .*\) is not positive "
                                         r"definite \(eigenvalues \[-0.004, .*positive-definite inertia") as err:
        RigidBodySystem(text)
    assert "\n" not in str(err.value)


def test_an_unsupported_joint_type_is_refused_in_one_line():
    text = BRANCHED.replace('<joint name="tail" type="revolute">', '<joint name="tail" type="floating">')
    with pytest.raises(ValueError, match=r"^joint 'tail' type='floating' is not accepted: revolute, continuous, "
                                         r"prismatic, fixed are$"):
        RigidBodySystem(text)


def test_an_unknown_actuated_joint_is_refused_in_one_line():
    with pytest.raises(ValueError, match=r"^actuated=\['elbow', 'wrist'\] is not accepted: 'wrist' is not a moving "
                                         r"joint of 'two_link_arm'; its moving joints are \['shoulder', 'elbow'\] "
                                         r"\(fixed joints \['tip'\] move nothing\)$"):
        RigidBodySystem("two_link_arm", actuated=["elbow", "wrist"])


@pytest.mark.parametrize("name", KINEMATIC)
def test_a_packaged_kinematic_arm_without_masses_is_refused(name):
    with pytest.raises(ValueError, match=r"^the joints up to '\w+' are not accepted: the mass matrix at the home pose "
                                         r"is singular there"):
        RigidBodySystem(name)


def test_a_passive_joint_without_a_bound_needs_u_max():
    with pytest.raises(ValueError, match=r"^u_max=None is not accepted: the actuated joints \['shoulder'\] have no "
                                         r"<limit effort> > 0"):
        RigidBodySystem("acrobot", actuated=["shoulder", "elbow"])
    assert RigidBodySystem("acrobot", actuated=["shoulder", "elbow"], u_max=5.0).u_max.tolist() == [5.0, 5.0]


# -- the interface -------------------------------------------------------------------------------------
def test_any_leading_batch_shape_parameters_with_batch_dimensions_and_both_dtypes():
    system = all_actuated(BRANCHED)
    x, tau = random_batch(system, 12, seed=4)
    flat = system.dynamics(x, tau)
    torch.testing.assert_close(system.dynamics(x.reshape(3, 4, -1), tau.reshape(3, 4, -1)), flat.reshape(3, 4, -1))
    torch.testing.assert_close(system.dynamics(x[5], tau[5]), flat[5])  # one state, no batch
    heavier = torch.tensor([1.0, 1.5, 0.7], dtype=F64).reshape(3, 1)  # one mass per episode of (3, 4, nx) rollouts
    batched = system.replace(m_thigh=2.0 * heavier, g=9.81 * heavier)
    per_episode = batched.dynamics(x.reshape(3, 4, -1), tau.reshape(3, 4, -1))
    for e, factor in enumerate(heavier.flatten().tolist()):
        alone = system.replace(m_thigh=2.0 * factor, g=9.81 * factor)
        torch.testing.assert_close(per_episode[e], alone.dynamics(x[4 * e:4 * e + 4], tau[4 * e:4 * e + 4]))
    single = system.to(torch.float32)
    assert single.dtype == torch.float32 and single.dynamics(x.float(), tau.float()).dtype == torch.float32
    torch.testing.assert_close(single.dynamics(x.float(), tau.float()).double(), flat, rtol=2e-4, atol=2e-3)
    torch.testing.assert_close(single.to(F64).dynamics(x, tau), flat, rtol=0, atol=0)  # from the values as given


def test_energy_is_kept_without_damping_and_friction_and_g_is_the_control_matrix():
    from torch_mppi.integrators import rk4

    text = re.sub(r"<dynamics[^>]*/>", "", BRANCHED)
    system = all_actuated(text)
    x, _ = random_batch(system, 4, seed=5)
    zero = torch.zeros(4, system.nu, dtype=F64)
    start, y = system.energy(x), x
    for _ in range(50):
        y = rk4(system, y, zero, 2e-3)
    torch.testing.assert_close(system.energy(y), start, rtol=1e-7, atol=1e-7)
    M = system.mass_matrix(x)
    G = system.G(x)[:, 1::2, :]  # the accelerations per unit control: M^-1 B
    torch.testing.assert_close(M @ G, torch.eye(system.nu, dtype=F64).expand(4, -1, -1), rtol=1e-9, atol=1e-9)


def test_gravity_compensation_adds_the_nominal_models_gravity_to_the_command():
    plain = Arm7Torque(gravity_compensation=False, dtype=F64)
    compensated = Arm7Torque(dtype=F64)
    x, u = random_batch(compensated, 6, seed=6)
    at_rest = x.clone()
    at_rest[:, 1::2] = 0.0
    gravity = plain.bias(at_rest)  # g0(q)
    torch.testing.assert_close(compensated.gravity_torques(x, nominal=True), gravity, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(plain.replace(g=5.0).gravity_torques(x), gravity * 5.0 / 9.81, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(compensated.dynamics(x, u), plain.dynamics(x, u + gravity), rtol=1e-12, atol=1e-12)
    assert compensated._gravity is None  # the nominal model: no gravity pass at all
    heavier, heavier_plain = compensated.replace(m_link4=0.8, g=9.9), plain.replace(m_link4=0.8, g=9.9)
    torch.testing.assert_close(heavier.dynamics(x, u), heavier_plain.dynamics(x, u + gravity), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match=r"^gravity_compensation=True is not accepted with the passive joints "
                                         r"\['shoulder'\]"):
        RigidBodySystem("acrobot", gravity_compensation=True)
    with pytest.raises(ValueError, match=r"^armature=\[0.1\] is not accepted: a finite number >= 0, or one per "
                                         r"joint \(joint1, "):
        Arm7Torque(armature=[0.1])


def test_mismatched_masses_and_the_controllers_run_it():
    from torch_mppi import MPPI, GaussianNoise, simulate
    from torch_mppi.costs import reach_cost
    from torch_mppi.sim import mismatched

    model = Arm7Torque()
    assert model.hanging()[0::2].tolist() == pytest.approx(list(Arm7Torque.READY)) and model._armature == (0.1,) * 7
    assert set(model.mass_groups) == {f"m_link{i}" for i in range(1, 8)}
    plant = mismatched(model, 0.2, mode="uniform", batch_shape=(2,), generator=torch.Generator().manual_seed(0))
    assert plant.m_link5.shape == (2,) and not torch.equal(plant.m_link5, model.m_link5.expand(2))
    ctrl = MPPI(model, reach_cost(model, [0.4, 0.1, 0.5]), GaussianNoise(model.nu, std=0.5), num_samples=16,
                horizon=5, dt=0.02, integrator="semi_implicit_euler")
    episode = simulate(ctrl, plant, model.hanging().expand(2, -1), duration=0.06, dt=0.02)
    assert episode.states.shape == (2, 4, 14) and bool(torch.isfinite(episode.states).all())
    assert (episode.commands.abs() <= model.u_max).all()


@pytest.mark.compile
@pytest.mark.slow
@pytest.mark.parametrize(("urdf", "dtype", "integrator"), [("acrobot", torch.float32, "rk4"),
                                                          ("arm7_torque", F64, "euler")])
def test_the_compiled_command_equals_the_eager_one(urdf, dtype, integrator):
    import torch_mppi.compiled as compiled
    from torch_mppi.controllers import MPPI
    from torch_mppi.costs import reach_cost, swingup_cost
    from torch_mppi.noise import GaussianNoise

    compiled._warned.clear()
    model = RigidBodySystem(urdf, dtype=dtype) if urdf == "acrobot" else Arm7Torque(dtype=dtype)
    cost = swingup_cost(model) if urdf == "acrobot" else reach_cost(model, [0.4, 0.1, 0.5])

    def controller(compile):
        return MPPI(model, cost, GaussianNoise(model.nu, std=1.0, dtype=dtype), num_samples=32, horizon=6,
                    dt=0.02, integrator=integrator, seed=11, compile=compile, compile_chunk=1)

    eager, fast = controller(False), controller(True)
    x = model.hanging() + 0.1
    tol = 1e-9 if dtype == F64 else 2e-3
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(2):
            ua, _ = eager.command(x)
            ub, _ = fast.command(x)
            torch.testing.assert_close(ub, ua, rtol=tol, atol=tol)
            x = x + 0.02 * model.dynamics(x, ua)
    assert not [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert fast.compiled and fast.engine.active and not fast.engine.failed
