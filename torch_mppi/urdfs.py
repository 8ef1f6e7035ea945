"""The URDF of every system: written from a closed-form system's current parameters (:func:`urdf_for`: the
cart-pole, the acrobot and two-link arm, the pendulum, the vehicles, the quadrotor), so a drawn link always matches
the simulated one, or read from the files shipped in ``torch_mppi/urdf/`` (:func:`packaged_urdf`: the arms).

Frames. A URDF here is written in the frame of Rerun's 3D world (z up): the plane of motion of the
conventions (x right, y up) is the world's x-z plane, a plane point ``(px, py)`` being the world point
``(px, 0, py)``. A counter-clockwise rotation in the plane is a rotation about the world's ``-y`` axis, so
every planar revolute joint has ``axis = (0, -1, 0)``; the pendulum links of the cart-pole and the acrobot
hang along ``-z`` at zero angle (their angles are measured from the downward vertical), the links of the
planar arm point along ``+x``. Their forward kinematics (:mod:`torch_mppi.kinematics`) then gives world
positions, and plane coordinates are ``world[..., (0, 2)]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources

PLANE_AXIS = "0 -1 0"  # counter-clockwise in the (x, y) plane, seen in the world's x-z plane


def packaged_urdf(name: str) -> str:
    """The text of a URDF file shipped in ``torch_mppi/urdf/`` (``name`` with or without ``.urdf``)."""
    name = name if name.endswith(".urdf") else f"{name}.urdf"
    path = resources.files("torch_mppi").joinpath("urdf", name)
    if not path.is_file():
        shipped = sorted(p.name for p in resources.files("torch_mppi").joinpath("urdf").iterdir())
        raise ValueError(f"no packaged URDF {name!r}: shipped are {shipped}")
    return path.read_text()


def _f(value: float) -> str:
    """A number as the shortest text that reads back as the same float."""
    return repr(float(value))


def _scalar(system, name: str) -> float:
    """A length parameter as a float; with batch dimensions, the first set (all episodes are drawn alike)."""
    return float(system.params[name].reshape(-1)[0])


def _inertial(mass: float, com_z: float, iyy: float) -> str:
    """An ``<inertial>`` with the mass at ``(0, 0, com_z)`` and inertia ``iyy`` about the planar axis."""
    tiny = max(iyy, 1e-9)
    return (
        f'<inertial><origin xyz="0 0 {_f(com_z)}"/><mass value="{_f(mass)}"/>'
        f'<inertia ixx="{_f(tiny)}" ixy="0" ixz="0" iyy="{_f(tiny)}" iyz="0" izz="{_f(tiny)}"/></inertial>'
    )


def _rod(length: float, radius: float, material: str) -> str:
    """A rod visual hanging from its joint along ``-z``."""
    return (
        f'<visual><origin xyz="0 0 {_f(-length / 2)}"/>'
        f'<geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>'
        f'<material name="{material}"/></visual>'
    )


_MATERIALS = (
    '<material name="cart"><color rgba="0.35 0.45 0.6 1"/></material>'
    '<material name="link"><color rgba="0.8 0.47 0.13 1"/></material>'
    '<material name="bob"><color rgba="0.8 0.2 0.2 1"/></material>'
)


def cartpole_urdf(l: float, m1: float = 1.0, m2: float = 1.0, cart_size: Sequence[float] = (0.5, 0.25, 0.25)) -> str:
    """The cart-pole: a prismatic cart joint along x, a revolute pole joint, the point mass at the tip.

    Joint ``cart`` is the state's ``x``, joint ``pole`` its ``theta`` (from the downward vertical, the pole
    hanging along ``-z`` at zero); the ``tip`` link is at ``(x + l sin theta, 0, -l cos theta)``.
    """
    w, d, h = (float(s) for s in cart_size)
    return f"""<?xml version="1.0"?>
<robot name="cartpole">
  {_MATERIALS}
  <link name="world"/>
  <link name="cart">
    {_inertial(m1, 0.0, 0.0)}
    <visual><geometry><box size="{_f(w)} {_f(d)} {_f(h)}"/></geometry><material name="cart"/></visual>
  </link>
  <link name="pole">{_rod(l, 0.02, "link")}</link>
  <link name="tip">
    {_inertial(m2, 0.0, 0.0)}
    <visual><geometry><sphere radius="0.06"/></geometry><material name="bob"/></visual>
  </link>
  <joint name="cart" type="prismatic">
    <parent link="world"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-1e3" upper="1e3" effort="1e3" velocity="1e3"/>
  </joint>
  <joint name="pole" type="continuous">
    <parent link="cart"/><child link="pole"/><axis xyz="{PLANE_AXIS}"/>
  </joint>
  <joint name="tip" type="fixed">
    <parent link="pole"/><child link="tip"/><origin xyz="0 0 {_f(-l)}"/>
  </joint>
</robot>
"""


def acrobot_urdf(
    l1: float, l2: float, m1: float = 1.0, m2: float = 1.0, lc1: float = 0.5, lc2: float = 0.5,
    I1: float = 1 / 3, I2: float = 1 / 3,
) -> str:
    """The acrobot / two-link arm: revolute ``shoulder`` (q1) and ``elbow`` (q2, relative to link 1).

    Both links hang along ``-z`` at zero; the ``elbow`` link sits at ``l1 (sin q1, 0, -cos q1)`` and the
    ``tip`` at the conventions' tip. Masses and inertias (about the centre of mass, ``I - m lc^2``) are
    those of the system.
    """
    return f"""<?xml version="1.0"?>
<robot name="acrobot">
  {_MATERIALS}
  <link name="base">
    <visual><geometry><sphere radius="0.05"/></geometry><material name="cart"/></visual>
  </link>
  <link name="link1">
    {_inertial(m1, -lc1, I1 - m1 * lc1**2)}
    {_rod(l1, 0.03, "link")}
  </link>
  <link name="link2">
    {_inertial(m2, -lc2, I2 - m2 * lc2**2)}
    {_rod(l2, 0.03, "link")}
  </link>
  <link name="tip">
    <visual><geometry><sphere radius="0.05"/></geometry><material name="bob"/></visual>
  </link>
  <joint name="shoulder" type="continuous">
    <parent link="base"/><child link="link1"/><axis xyz="{PLANE_AXIS}"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="link1"/><child link="link2"/><origin xyz="0 0 {_f(-l1)}"/><axis xyz="{PLANE_AXIS}"/>
  </joint>
  <joint name="tip" type="fixed">
    <parent link="link2"/><child link="tip"/><origin xyz="0 0 {_f(-l2)}"/>
  </joint>
</robot>
"""


def pendulum_urdf(l: float, m: float = 1.0) -> str:
    """The pendulum: one revolute joint ``pivot`` (theta from the downward vertical), the point mass at the tip."""
    return f"""<?xml version="1.0"?>
<robot name="pendulum">
  {_MATERIALS}
  <link name="base">
    <visual><geometry><sphere radius="0.05"/></geometry><material name="cart"/></visual>
  </link>
  <link name="rod">{_rod(l, 0.02, "link")}</link>
  <link name="tip">
    {_inertial(m, 0.0, 0.0)}
    <visual><geometry><sphere radius="0.06"/></geometry><material name="bob"/></visual>
  </link>
  <joint name="pivot" type="continuous">
    <parent link="base"/><child link="rod"/><axis xyz="{PLANE_AXIS}"/>
  </joint>
  <joint name="tip" type="fixed">
    <parent link="rod"/><child link="tip"/><origin xyz="0 0 {_f(-l)}"/>
  </joint>
</robot>
"""


_SLIDE = '<limit lower="-1e4" upper="1e4" effort="1e3" velocity="1e3"/>'


def planar_vehicle_urdf(length: float, width: float, height: float = 0.2) -> str:
    """A vehicle in the plane, drawn as a box ``length x width`` (m): joints ``x`` and ``y`` slide along the world's
    x and z (the plane's x and y), ``heading`` turns counter-clockwise in the plane; the ``tip`` link is its
    position ``(x, 0, y)``."""
    return f"""<?xml version="1.0"?>
<robot name="planar_vehicle">
  {_MATERIALS}
  <link name="world"/>
  <link name="slide_x"/>
  <link name="slide_y"/>
  <link name="body">
    <visual><geometry><box size="{_f(length)} {_f(height)} {_f(width)}"/></geometry><material name="cart"/></visual>
    <visual><origin xyz="{_f(0.4 * length)} 0 0"/><geometry><sphere radius="{_f(0.15 * width)}"/></geometry>
      <material name="bob"/></visual>
  </link>
  <link name="tip"/>
  <joint name="x" type="prismatic">
    <parent link="world"/><child link="slide_x"/><axis xyz="1 0 0"/>{_SLIDE}
  </joint>
  <joint name="y" type="prismatic">
    <parent link="slide_x"/><child link="slide_y"/><axis xyz="0 0 1"/>{_SLIDE}
  </joint>
  <joint name="heading" type="continuous">
    <parent link="slide_y"/><child link="body"/><axis xyz="{PLANE_AXIS}"/>
  </joint>
  <joint name="tip" type="fixed"><parent link="body"/><child link="tip"/></joint>
</robot>
"""


def quadrotor_urdf(arm: float) -> str:
    """The quadrotor in 3-D: joints ``x, y, z`` slide along the world's axes, ``psi, theta, phi`` turn about z, y
    and x in that order (``R = Rz Ry Rx``); a body and four rotors at ``arm`` (m) on the +x, +y, -x, -y arms; the
    ``tip`` link is its centre."""
    rotors = "".join(
        f'<visual><origin xyz="{_f(dx * arm)} {_f(dy * arm)} 0.02"/><geometry><cylinder radius="{_f(0.4 * arm)}" '
        f'length="0.01"/></geometry><material name="{"bob" if k == 0 else "link"}"/></visual>'
        for k, (dx, dy) in enumerate(((1, 0), (0, 1), (-1, 0), (0, -1))))
    joints = "".join(
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<axis xyz="{axis}"/>{_SLIDE if kind == "prismatic" else ""}</joint>'
        for name, kind, parent, child, axis in (
            ("x", "prismatic", "world", "l_x", "1 0 0"), ("y", "prismatic", "l_x", "l_y", "0 1 0"),
            ("z", "prismatic", "l_y", "l_z", "0 0 1"), ("psi", "continuous", "l_z", "l_psi", "0 0 1"),
            ("theta", "continuous", "l_psi", "l_theta", "0 1 0"), ("phi", "continuous", "l_theta", "body", "1 0 0")))
    return f"""<?xml version="1.0"?>
<robot name="quadrotor">
  {_MATERIALS}
  <link name="world"/><link name="l_x"/><link name="l_y"/><link name="l_z"/><link name="l_psi"/><link name="l_theta"/>
  <link name="body">
    <visual><geometry><box size="{_f(2.2 * arm)} {_f(0.15 * arm)} 0.02"/></geometry><material name="cart"/></visual>
    <visual><geometry><box size="{_f(0.15 * arm)} {_f(2.2 * arm)} 0.02"/></geometry><material name="cart"/></visual>
    {rotors}
  </link>
  <link name="tip"/>
  {joints}
  <joint name="tip" type="fixed"><parent link="body"/><child link="tip"/></joint>
</robot>
"""


def urdf_for(system) -> str:
    """The URDF of ``system`` from its current parameters (cart-pole, acrobot, two-link arm, pendulum, the vehicles,
    the quadrotor; URDF arms)."""
    from torch_mppi.systems.acrobot import Acrobot
    from torch_mppi.systems.bicycle import KinematicBicycle
    from torch_mppi.systems.cartpole import CartPole
    from torch_mppi.systems.diff_drive import DiffDrive
    from torch_mppi.systems.pendulum import Pendulum
    from torch_mppi.systems.quadrotor import Quadrotor

    if isinstance(system, CartPole):
        return cartpole_urdf(_scalar(system, "l"), _scalar(system, "m1"), _scalar(system, "m2"))
    if isinstance(system, Acrobot):
        names = ("l1", "l2", "m1", "m2", "lc1", "lc2", "I1", "I2")
        return acrobot_urdf(*(_scalar(system, n) for n in names))
    if isinstance(system, Pendulum):
        return pendulum_urdf(_scalar(system, "l"), _scalar(system, "m"))
    if isinstance(system, DiffDrive):
        return planar_vehicle_urdf(0.5, 0.4)
    if isinstance(system, KinematicBicycle):
        return planar_vehicle_urdf(_scalar(system, "l_f") + _scalar(system, "l_r"), 1.8, 1.2)
    if isinstance(system, Quadrotor):
        return quadrotor_urdf(_scalar(system, "L"))
    if getattr(system, "urdf", None) is not None:
        return system.urdf
    raise ValueError(
        f"{type(system).__name__} has no URDF description: CartPole, Acrobot, Pendulum, the vehicles, the quadrotor "
        "and the URDF arms have one"
    )
