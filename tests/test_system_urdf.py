"""``system=urdf``: any robot from its URDF file in the app (torch_mppi/build.py's ``build_urdf_arguments`` and
:class:`~torch_mppi.systems.RigidBodySystem`): the file's robot is built, the default's closed loop is the
closed-form acrobot's, bad values are refused in one line, and the compiled app swings a file's acrobot up."""

from __future__ import annotations

import math
import re

import pytest
import torch

from torch_mppi.systems.rigid_body import RigidBodySystem
from torch_mppi.urdfs import packaged_urdf


def _moved_acrobot(tmp_path) -> str:
    """The packaged acrobot with its first link 1.3 m long (a robot of the same shape, other numbers), as a file."""
    text = packaged_urdf("acrobot").replace('<robot name="acrobot">', '<robot name="acrobot_b">')
    text = re.sub(r'(<joint name="elbow".*?<origin xyz=")0 0 -1(")', r"\g<1>0 0 -1.3\2", text, flags=re.S)
    assert "-1.3" in text
    path = tmp_path / "acrobot_b.urdf"
    path.write_text(text)
    return str(path)


def test_system_urdf_builds_the_robot_of_its_file(tmp_path):
    from hydra_util import compose_cfg

    from torch_mppi.build import build

    path = _moved_acrobot(tmp_path)
    built = build(compose_cfg("system=urdf", f"system.urdf={path}", "dtype=float64", "recording.enabled=false"))
    own = RigidBodySystem(path, upright=[math.pi, 0.0], dtype=torch.float64)
    model = built.model
    assert type(model) is RigidBodySystem and model.joint_names == ("shoulder", "elbow") and model.nu == 1
    assert model.urdf == own.urdf and model.end_link == "tip"
    assert built.name == "acrobot_b (urdf)"  # the summary line and progress bar name the file's robot
    x = torch.randn(64, 4, dtype=torch.float64, generator=torch.Generator().manual_seed(5))
    u = torch.randn(64, 1, dtype=torch.float64, generator=torch.Generator().manual_seed(6))
    torch.testing.assert_close(model.dynamics(x, u), own.dynamics(x, u), rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(model.upright(), own.upright())
    packaged = RigidBodySystem("acrobot", upright=[math.pi, 0.0], dtype=torch.float64)
    assert not torch.allclose(model.dynamics(x, u), packaged.dynamics(x, u))  # the file's robot, not the default's
    assert isinstance(built.controller.cost, type(build(compose_cfg("system=acrobot")).controller.cost))  # swing-up


def test_system_urdf_by_default_is_the_acrobot_and_its_closed_loop_the_closed_form_ones():
    """The default system=urdf (the packaged acrobot's file) runs the closed loop of system=acrobot: the same
    physics (to 1e-10, tested above), cost, noise and perturbations, so the same episode in float64."""
    from hydra_util import compose_cfg

    from torch_mppi.build import build
    from torch_mppi.sim import simulate

    def episode(system: str):
        built = build(compose_cfg(f"system={system}", "dtype=float64", "controller.num_samples=64",
                                  "sim.duration=0.3", "recording.enabled=false"))
        return simulate(built.controller, built.plant, built.x0, **built.sim)

    urdf, closed_form = episode("urdf"), episode("acrobot")
    torch.testing.assert_close(urdf.states, closed_form.states, rtol=1e-7, atol=1e-8)
    torch.testing.assert_close(urdf.commands, closed_form.commands, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize("override, says", [
    ("system.urdf=/no/such/robot.urdf", "system.urdf=/no/such/robot.urdf is not accepted: No such file or directory"),
    ("system.urdf=no_such_robot",
     "system.urdf=no_such_robot is not accepted: it is neither a file nor a packaged URDF"),
    ("system.upright=[1.0]", "system.upright=[1.0] is not accepted: 2 finite joint positions (shoulder, elbow) are"),
    ("system.actuated=[wrist]", "system.actuated=['wrist'] is not accepted: 'wrist' is not a moving joint"),
    ("system.end_link=hand", "system.end_link='hand' is not accepted: the links are"),
])
def test_system_urdf_refuses_in_one_line(override, says):
    from hydra_util import compose_cfg

    from torch_mppi.build import ConfigError, build

    with pytest.raises(ConfigError) as err:
        build(compose_cfg("system=urdf", override))
    assert str(err.value).startswith("config error: " + says) and "\n" not in str(err.value)


@pytest.mark.slow
def test_the_app_swings_up_a_robot_from_its_urdf_file(tmp_path):
    """The app's default command (compiled) swings up the acrobot of a URDF file given by its path."""
    from hydra_util import compose_cfg

    from torch_mppi.run import run

    path = packaged_urdf("acrobot")
    (tmp_path / "acrobot.urdf").write_text(path)
    m = run(compose_cfg("system=urdf", f"system.urdf={tmp_path / 'acrobot.urdf'}", "controller.compile=true",
                        "sim.duration=6", "progress=false", "recording.enabled=false", "threads=1"), tmp_path / "run")
    assert m["status"] == "ok" and m["compiled"] and m["success"] and m["swingup_time"] < 5.0
