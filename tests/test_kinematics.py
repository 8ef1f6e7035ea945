import math

import pytest
import torch

from torch_mppi.kinematics import Kinematics
from torch_mppi.systems import Acrobot, Arm7, CartPole, Pendulum, PlanarArm, TwoLinkArm
from torch_mppi.urdfs import acrobot_urdf, cartpole_urdf, packaged_urdf, urdf_for

F64 = torch.float64
ATOL = 1e-6  # pytorch-kinematics parses URDF origins in float32: about 1e-7 relative on link lengths


@pytest.fixture(autouse=True)
def _one_thread(_seeded):
    torch.set_num_threads(1)  # tiny FK batches: one thread is faster and steady on a shared machine


def random_states(n, nx, scale=4.0):
    return scale * (2 * torch.rand(n, 3, nx, dtype=F64) - 1)


@pytest.mark.parametrize(
    "system",
    [
        CartPole(dtype=F64),
        CartPole(dtype=F64, l=0.73),
        Acrobot(dtype=F64),
        Acrobot(dtype=F64, l1=0.6, l2=1.35, lc1=0.3, lc2=0.7, I1=0.2, I2=0.9),
        TwoLinkArm(dtype=F64, l1=1.7, l2=0.45),
        Pendulum(dtype=F64, l=0.6),
    ],
    ids=["cartpole", "cartpole-l0.73", "acrobot", "acrobot-lengths", "two-link-arm", "pendulum-l0.6"],
)
def test_fk_tip_equals_the_systems_tip_at_random_states(system):
    kin = Kinematics.of(system)
    x = random_states(50, system.nx)
    tip = kin.tip(x)
    assert tip.shape == (50, 3, 2) and tip.dtype == F64
    torch.testing.assert_close(tip, system.tip(x), atol=ATOL, rtol=0)
    # the world point of the plane point (px, py) is (px, 0, py)
    world = kin.end_effector(kin.joints(x))
    torch.testing.assert_close(world[..., 1], torch.zeros_like(world[..., 1]), atol=ATOL, rtol=0)


def test_acrobot_elbow_and_cart_frames_follow_the_state():
    ac = Acrobot(dtype=F64, l1=0.8, l2=1.1)
    x = random_states(20, 4)
    elbow = Kinematics.of(ac).positions(x[..., (0, 2)], ["link2"])[..., 0, (0, 2)]
    torch.testing.assert_close(elbow, ac.elbow(x), atol=ATOL, rtol=0)
    cp = CartPole(dtype=F64)
    cart = Kinematics.of(cp).positions(x[..., (0, 2)], ["cart"])[..., 0, :]
    torch.testing.assert_close(cart[..., 0], x[..., 0], atol=ATOL, rtol=0)
    torch.testing.assert_close(cart[..., 1:], torch.zeros_like(cart[..., 1:]), atol=ATOL, rtol=0)


def test_generated_urdf_carries_the_systems_parameters():
    from pytorch_kinematics.urdf_parser_py.urdf import URDF

    ac = Acrobot(l1=0.6, l2=1.3, m1=2.0, m2=0.5, lc1=0.25, lc2=0.6, I1=0.3, I2=0.4)
    robot = URDF.from_xml_string(urdf_for(ac))
    joints = {j.name: j for j in robot.joints}
    links = {link.name: link for link in robot.links}
    assert joints["elbow"].origin.xyz == pytest.approx([0, 0, -0.6])
    assert joints["tip"].origin.xyz == pytest.approx([0, 0, -1.3])
    assert links["link1"].inertial.mass == pytest.approx(2.0)
    assert links["link2"].inertial.origin.xyz == pytest.approx([0, 0, -0.6])
    assert links["link2"].inertial.inertia.iyy == pytest.approx(0.4 - 0.5 * 0.6**2)  # about the centre of mass
    robot = URDF.from_xml_string(urdf_for(CartPole(l=0.8, m2=3.0)))
    assert {j.name: j for j in robot.joints}["tip"].origin.xyz == pytest.approx([0, 0, -0.8])
    assert {lk.name: lk for lk in robot.links}["tip"].inertial.mass == pytest.approx(3.0)
    assert urdf_for(CartPole(l=0.8, dtype=F64)) == cartpole_urdf(0.8)
    assert urdf_for(Acrobot(dtype=F64)) == acrobot_urdf(1.0, 1.0)


def test_batched_lengths_draw_the_first_parameter_set():
    ac = Acrobot(dtype=F64).replace(l1=torch.tensor([0.7, 0.9], dtype=F64))
    x = random_states(5, 4)[:, 0]
    torch.testing.assert_close(Kinematics.of(ac).tip(x), ac.replace(l1=0.7).tip(x), atol=ATOL, rtol=0)


def test_planar_arm_fk_is_the_closed_form():
    arm = PlanarArm(dtype=F64)
    q = random_states(30, 3, scale=math.pi)
    lengths = torch.tensor([0.5, 0.4, 0.3], dtype=F64)
    angles = q.cumsum(-1)
    expected = torch.stack(((lengths * angles.cos()).sum(-1), (lengths * angles.sin()).sum(-1)), dim=-1)
    torch.testing.assert_close(arm.tip(q), expected, atol=ATOL, rtol=0)


def test_seven_joint_arm_zero_pose_and_visuals():
    arm = Arm7(dtype=F64)
    assert arm.nx == arm.nu == 7
    flange = arm.end_effector(torch.zeros(7, dtype=F64))
    torch.testing.assert_close(flange, torch.tensor([0.088, 0.0, 0.926], dtype=F64), atol=ATOL, rtol=0)
    kinds = {v.kind for v in arm.kinematics.visuals()}
    assert kinds == {"cylinder", "sphere"}


def test_packaged_urdfs_and_errors():
    assert "<robot" in packaged_urdf("planar_arm") and "<robot" in packaged_urdf("arm7.urdf")
    with pytest.raises(ValueError, match="shipped are"):
        packaged_urdf("nope")
    with pytest.raises(ValueError, match="no URDF"):
        urdf_for(object())
    with pytest.raises(ValueError, match="joints"):
        Kinematics(acrobot_urdf(1.0, 1.0), joint_index=(0,))
    with pytest.raises(ValueError, match="required"):
        Kinematics(acrobot_urdf(1.0, 1.0)).positions(torch.zeros(3))


def test_pytorch_kinematics_loads_without_its_unused_modules_which_stay_usable():
    """In a fresh process: building the kinematics imports neither matplotlib's pyplot (the inverse kinematics)
    nor scipy.linalg, and both are there for whoever uses them afterwards."""
    import subprocess
    import sys

    code = "\n".join([
        "import sys, torch",
        "from torch_mppi.kinematics import Kinematics",
        "from torch_mppi.systems import Acrobot",
        "Kinematics.of(Acrobot())",
        "print('matplotlib.pyplot' in sys.modules, 'scipy.linalg' in sys.modules)",
        "import pytorch_kinematics as pk",
        "assert pk.PseudoInverseIK.__name__ == 'PseudoInverseIK'",  # the ik module, imported at first use
        "from arm_pytorch_utilities import linalg",
        "root = linalg.sqrtm(torch.eye(2, dtype=torch.float64) * 4.0)",  # its module-level scipy.linalg
        "import scipy.linalg",
        "print(root.diag().tolist(), float(scipy.linalg.sqrtm([[9.0]])[0, 0].real))",
    ])  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.split("\n")[:2] == ["False False", "[2.0, 2.0] 3.0"]
