"""Forward kinematics of the systems' URDFs through pytorch-kinematics: world poses and positions of their links,
the tip or end effector in plane coordinates, and the primitive visuals the recording draws.

A system's URDF comes from :func:`torch_mppi.urdfs.urdf_for` (written from its parameters, or its own for a URDF
arm); its frames are described there: plane coordinates are ``world[..., (0, 2)]``.

pytorch-kinematics is imported when a :class:`Kinematics` is built (without executing ``matplotlib.pyplot``,
which it imports for its inverse kinematics, nor ``scipy.linalg`` until something uses it:
:func:`_pytorch_kinematics`).
It parses URDF origins in float32, so link offsets carry a relative rounding of about 1e-7 even when the
chain is evaluated in float64.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from torch_mppi.urdfs import urdf_for


@dataclass
class Visual:
    """One visual of a link: ``kind`` in ``box, cylinder, sphere``, its ``size`` (box sizes, ``(radius, length)``,
    ``(radius,)``), ``offset`` its pose in the link frame (4x4) and ``rgba`` its colour (0..1)."""

    link: str
    kind: str
    size: tuple[float, ...]
    offset: np.ndarray
    rgba: tuple[float, float, float, float]


def _pytorch_kinematics():
    """``pytorch_kinematics``, imported without two modules that forward kinematics never uses, each put in place
    by an empty stand-in for the duration of the import:

    - ``pytorch_kinematics.ik``, the inverse kinematics: it imports matplotlib's pyplot, most of the package's
      import time. Its names stay reachable: the first access to one (``pytorch_kinematics.PseudoInverseIK``)
      imports it.
    - ``scipy.linalg``, which the transforms import (through ``arm_pytorch_utilities``) for two functions that
      forward kinematics never calls: about 0.1 s of every recorded run's start on a 2-core x86 CPU
      (``python -X importtime``). Whoever uses it later gets the real module: ``scipy.linalg`` is imported at
      its first access (scipy's own lazy submodules) or by an ``import`` as usual.

    Where anything differs (either is imported already, scipy has no lazy submodules, the import fails), the
    package is imported as is."""
    import importlib
    import sys
    import types

    if "pytorch_kinematics" in sys.modules:
        return sys.modules["pytorch_kinematics"]
    ik_name = "pytorch_kinematics.ik"
    stubs = {ik_name: types.ModuleType(ik_name)}
    if "scipy.linalg" not in sys.modules:
        try:
            scipy = importlib.import_module("scipy")
        except ImportError:
            scipy = None
        if scipy is not None and callable(scipy.__dict__.get("__getattr__")) and "linalg" not in scipy.__dict__:
            stubs["scipy.linalg"] = types.ModuleType("scipy.linalg")
    for name, stub in stubs.items():
        stub.__all__ = []
        sys.modules[name] = stub
    try:
        import pytorch_kinematics as pk
    except Exception:  # noqa: BLE001 - import it as it is
        for name in ("pytorch_kinematics", *stubs):
            sys.modules.pop(name, None)
        import pytorch_kinematics as pk

        return pk
    finally:
        for name, stub in stubs.items():
            if sys.modules.get(name) is stub:
                del sys.modules[name]
            parent, _, child = name.rpartition(".")
            if sys.modules.get(parent) is not None and sys.modules[parent].__dict__.get(child) is stub:
                delattr(sys.modules[parent], child)

    def __getattr__(attr: str):  # the inverse kinematics, imported at its first use
        if attr.startswith("__"):
            raise AttributeError(attr)
        ik = importlib.import_module(ik_name)
        if attr == "ik":
            return ik
        try:
            return getattr(ik, attr)
        except AttributeError:
            raise AttributeError(f"module 'pytorch_kinematics' has no attribute {attr!r}") from None

    if "__getattr__" not in pk.__dict__:
        pk.__getattr__ = __getattr__
    return pk


class Kinematics:
    """Batched forward kinematics of a serial URDF chain, through a pytorch-kinematics ``SerialChain``.

    Args:
        urdf: the URDF text.
        end_link: the last link of the serial chain (the tip or end effector).
        joint_index: which state components are the chain's joints, in the chain's joint order
            (``None``: the state is the joint vector).
        dtype, device: of the evaluation (the chain is built first, then moved).
    """

    def __init__(
        self,
        urdf: str,
        end_link: str = "tip",
        joint_index: Sequence[int] | None = None,
        dtype: torch.dtype | None = None,
        device: torch.device | str | None = None,
    ) -> None:
        pk = _pytorch_kinematics()
        self.urdf, self.end_link = urdf, end_link
        chain = pk.build_chain_from_urdf(urdf)
        serial = pk.SerialChain(chain, end_link)  # built before moving: SerialChain copies float32 frames
        self.dtype = dtype or torch.get_default_dtype()
        self.device = torch.device(device) if device is not None else torch.device("cpu")
        self.chain = serial.to(dtype=self.dtype, device=self.device)
        self.joint_names: list[str] = list(self.chain.get_joint_parameter_names())
        self.link_names: list[str] = list(self.chain.get_frame_names(exclude_fixed=False))
        self.joint_index = tuple(range(len(self.joint_names))) if joint_index is None else tuple(joint_index)
        if len(self.joint_index) != len(self.joint_names):
            raise ValueError(
                f"joint_index has {len(self.joint_index)} entries: the chain has joints {self.joint_names}"
            )
        self._robot = pk.urdf_parser_py.urdf.URDF.from_xml_string(urdf)

    @classmethod
    def of(cls, system, dtype: torch.dtype | None = None) -> Kinematics:
        """The kinematics of a system: its own (URDF arms) or one from :func:`urdf_for` with its joints."""
        own = getattr(system, "kinematics", None)
        if isinstance(own, Kinematics) and (dtype is None or own.dtype == dtype):
            return own
        end = getattr(system, "end_link", "tip")
        joints = getattr(system, "joint_index", None) or system.position_index
        return cls(urdf_for(system), end, joints, dtype=dtype or system.dtype, device=system.device)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def joints(self, x: Tensor) -> Tensor:
        """The joint vector of states ``x (..., nx)`` -> ``(..., n_joints)``."""
        if self.joint_index == tuple(range(x.shape[-1])):
            return x
        return x[..., list(self.joint_index)]

    def transforms(self, q: Tensor, links: Sequence[str] | None = None) -> Tensor:
        """World poses of ``links`` (default: all) for joints ``q (..., n_joints)`` -> ``(..., L, 4, 4)``."""
        if q.shape[-1] != self.n_joints:
            raise ValueError(f"q has {q.shape[-1]} joints in its last dimension: {self.n_joints} are required")
        batch = q.shape[:-1]
        flat = q.reshape(-1, self.n_joints).to(dtype=self.dtype, device=self.device)
        T = self.chain.forward_kinematics_tensor(flat)  # (F, B, 4, 4)
        if links is not None:
            idx = torch.tensor([self.link_names.index(n) for n in links])  # (to a GPU without waiting for it)
            T = T.index_select(0, idx.to(T.device, non_blocking=True))
        return T.movedim(0, 1).reshape(*batch, T.shape[0], 4, 4)

    def positions(self, q: Tensor, links: Sequence[str] | None = None) -> Tensor:
        """World positions of ``links`` (default: all), ``q (..., n_joints)`` -> ``(..., L, 3)``."""
        return self.transforms(q, links)[..., :3, 3]

    def end_effector(self, q: Tensor) -> Tensor:
        """World position of the end link, ``(..., n_joints)`` -> ``(..., 3)``."""
        return self.positions(q, [self.end_link])[..., 0, :]

    def tip(self, x: Tensor) -> Tensor:
        """The end link in plane coordinates ``(x, y)`` for states ``x (..., nx)`` -> ``(..., 2)``."""
        return self.end_effector(self.joints(x))[..., (0, 2)]

    def visuals(self) -> list[Visual]:
        """The primitive visuals (box, cylinder, sphere) of the chain's links, for drawing."""
        out = []
        materials = {m.name: m for m in self._robot.materials}
        for link in self._robot.links:
            if link.name not in self.link_names:
                continue
            for vis in link.visuals:
                geom, kind = vis.geometry, type(vis.geometry).__name__.lower()
                if kind == "box":
                    size = tuple(float(s) for s in geom.size)
                elif kind == "cylinder":
                    size = (float(geom.radius), float(geom.length))
                elif kind == "sphere":
                    size = (float(geom.radius),)
                else:
                    continue  # meshes are not drawn
                offset = np.eye(4)
                if vis.origin is not None:
                    offset = _pose_matrix(vis.origin.xyz, vis.origin.rpy)
                rgba = (0.5, 0.5, 0.5, 1.0)  # a visual without a colour: mid grey, seen on light and dark
                mat = vis.material
                if mat is not None:
                    mat = materials.get(mat.name, mat) if mat.color is None else mat
                    if mat.color is not None:
                        rgba = tuple(float(c) for c in mat.color.rgba)
                out.append(Visual(link.name, kind, size, offset, rgba))
        return out


def _pose_matrix(xyz: Sequence[float] | None, rpy: Sequence[float] | None) -> np.ndarray:
    """The 4x4 pose of a URDF origin (fixed-axis roll, pitch, yaw)."""
    r, p, y = rpy if rpy is not None else (0.0, 0.0, 0.0)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz if xyz is not None else (0.0, 0.0, 0.0)
    return T
