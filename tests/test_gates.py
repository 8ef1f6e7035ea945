"""torch_mppi/worlds/gates.py and cost.name=gates: the frame's distance against points on the torus, the path's
projection, the passages of hand-made flights (in order, inside the opening, forwards), the metrics, bad gates
refused in one line before any rollout, compiled against eager, and a flight through the task's gates (slow)."""

import math

import pytest
import torch
from hydra_util import compose_cfg

from torch_mppi.build import ConfigError, build
from torch_mppi.controllers import MPPI
from torch_mppi.noise import GaussianNoise
from torch_mppi.run import run
from torch_mppi.sim import Episode
from torch_mppi.systems import Quadrotor
from torch_mppi.vehicle_metrics import aggregate_gates, evaluate_gates
from torch_mppi.worlds.gates import GatePath, Gates, GatesCost, passages

F64 = torch.float64
TINY = ["controller.num_samples=8", "sim.duration=0.05", "progress=false", "recording.enabled=false"]
ROWS = [[3.0, 0.0, 1.0, 0.0, 0.6], [6.0, 1.5, 1.5, 0.5, 0.6], [9.0, 1.5, 1.0, -0.5, 0.6]]


def flight(points, steps_per_leg=50, dt=0.01):
    """An episode along the polyline ``points`` (3-D), ``steps_per_leg`` steps per leg."""
    p = torch.tensor(points, dtype=F64)
    legs = [p[i] + (p[i + 1] - p[i]) * torch.linspace(0, 1, steps_per_leg + 1, dtype=F64)[:-1, None]
            for i in range(len(p) - 1)]
    pos = torch.cat((*legs, p[-1:]))
    states = torch.cat((pos, torch.zeros(len(pos), 9, dtype=F64)), -1)
    n = len(pos) - 1
    return Episode(time=torch.arange(n + 1, dtype=F64) * dt, states=states, commands=torch.zeros(n, 4, dtype=F64),
                   applied=torch.zeros(n, 4, dtype=F64), costs=torch.zeros(n, dtype=F64), dt=dt)


def test_the_frame_clearance_is_the_distance_to_the_torus():
    gates = Gates([[1.0, 2.0, 3.0, 0.7, 0.5]], frame=0.1, dtype=F64)
    g = torch.Generator().manual_seed(0)
    u, v = torch.meshgrid(torch.linspace(0, 2 * math.pi, 720, dtype=F64), torch.linspace(0, 2 * math.pi, 120,
                                                                                          dtype=F64), indexing="ij")
    u, v = u.reshape(-1), v.reshape(-1)  # points on the surface, every half degree round the ring
    n, e1, e2 = (torch.tensor(t, dtype=F64) for t in ((math.cos(0.7), math.sin(0.7), 0.0),
                                                      (-math.sin(0.7), math.cos(0.7), 0.0), (0.0, 0.0, 1.0)))
    tube = 0.6 * (torch.cos(u)[:, None] * e1 + torch.sin(u)[:, None] * e2)  # the tube's centre circle
    surface = torch.tensor([1.0, 2.0, 3.0], dtype=F64) + tube * (1 + 0.1 / 0.6 * torch.cos(v)[:, None]) \
        + 0.1 * torch.sin(v)[:, None] * n
    q = torch.rand(50, 3, generator=g, dtype=F64) * 2.0 + torch.tensor([0.0, 1.0, 2.0], dtype=F64)
    brute = (q[:, None] - surface[None]).norm(dim=-1).amin(-1)
    inside = ((q[:, None] - (torch.tensor([1.0, 2.0, 3.0], dtype=F64) + tube)[None]).norm(dim=-1).amin(-1) < 0.1)
    got = gates.frame_clearance(q[:, 0], q[:, 1], q[:, 2])
    torch.testing.assert_close(got[~inside], brute[~inside], rtol=0, atol=2e-3)
    assert bool((got[inside] < 0).all())
    centre = gates.frame_clearance(*(torch.tensor([c], dtype=F64) for c in (1.0, 2.0, 3.0)))
    assert float(centre) == pytest.approx(0.5, abs=1e-5)  # the opening's radius from its centre


def test_the_path_leads_through_every_gate_in_order():
    gates = Gates(ROWS, dtype=F64)
    path = GatePath(gates, [0.0, 0.0, 1.0], approach=1.0, run_out=3.0)
    assert path.points.shape == (3 * 3 + 2, 3)
    s, d, t = path.project(*(gates.centres[:, i] for i in range(3)))
    assert bool((s.diff() > 0).all()) and float(d.max()) < 1e-5
    torch.testing.assert_close(torch.stack(t, -1), gates.normals)  # through each gate along its direction
    assert path.length == pytest.approx(float(s[-1]) + 4.0)


def test_passages_count_crossings_inside_the_opening_in_order_and_forwards():
    gates = Gates(ROWS, dtype=F64)
    through = [[0.0, 0.0, 1.0], [3.0, 0.0, 1.0], [6.0, 1.5, 1.5], [9.0, 1.5, 1.0], [10.0, 1.0, 1.0]]
    m = evaluate_gates(flight(through), gates, robot_radius=0.25)
    assert int(m["gates_passed"]) == 3 and bool(m["success"]) and int(m["frame_hits"]) == 0
    assert float(m["finish_time"]) == pytest.approx(1.5, abs=0.011)  # three legs of 0.5 s to the last gate's centre
    passed, at = passages(flight(through).states, flight(through).time, gates)
    assert passed.tolist() == [True, True, True] and bool((at.diff() > 0).all())
    over = [[0.0, 0.0, 1.0], [3.0, 0.0, 2.0], [6.0, 1.5, 1.5], [9.0, 1.5, 1.0], [10.0, 1.0, 1.0]]  # above gate 1
    m = evaluate_gates(flight(over), gates, 0.25)
    assert int(m["gates_passed"]) == 0 and not bool(m["success"])  # gate 1 missed: the others are out of order
    assert math.isnan(float(m["finish_time"]))
    back = [[4.0, 0.0, 1.0], [2.0, 0.0, 1.0]]  # through gate 1 the wrong way
    assert int(evaluate_gates(flight(back), gates, 0.25)["gates_passed"]) == 0
    rim = [[0.0, 0.0, 1.0], [3.0, 0.0, 1.45], [6.0, 1.5, 1.5], [9.0, 1.5, 1.0], [10.0, 1.0, 1.0]]  # near the frame
    m = evaluate_gates(flight(rim), gates, 0.25)
    assert int(m["gates_passed"]) == 3 and int(m["frame_hits"]) == 1 and not bool(m["success"])
    assert float(m["min_frame_clearance"]) < 0
    batch = aggregate_gates({k: torch.stack((v, evaluate_gates(flight(through), gates, 0.25)[k]))
                             for k, v in m.items()})
    assert batch["successes"] == 1 and batch["frame_episodes"] == 1 and batch["gates_passed"] == 3.0


@pytest.mark.parametrize("override,message", [
    ("cost.gates=[]", r"cost.gates=\[\] is not accepted: at least one gate \[x, y, z, yaw, radius\] is"),
    ("cost.gates=[[3.0,0.0,1.0,0.0,0.0]]", r"cost.gates\[0\]=\[3.0, 0.0, 1.0, 0.0, 0.0\] is not accepted: its radius 0 "
                                          r"must be > 0"),
    ("cost.gates=[[3.0,0.0,1.0,0.0,0.6],[6.0,0.0,1.0,0.0,-0.5]]", r"cost.gates\[1\]=.* its radius -0.5 must be > 0"),
    ("cost.gates=[[3.0,0.0,1.0,0.0]]", r"cost.gates=\[\[3.0, 0.0, 1.0, 0.0\]\] is not accepted: a list of rows of 5"),
    ("cost.frame=0", r"cost.frame=0.0 is not accepted"),
    ("cost.gates=[[0.0,0.6,1.0,0.0,0.6]]", r"sim.initial_state=\[0.0, 0.0, 1.0\] is not accepted: the robot starts "
                                           r"touching a gate's frame"),
])
def test_bad_gates_are_refused_in_one_line_before_any_rollout(override, message):
    with pytest.raises(ConfigError, match=message) as err:
        build(compose_cfg("+task=gates", override, *TINY))
    assert "\n" not in str(err.value)


def test_gates_need_the_quadrotor():
    with pytest.raises(ConfigError, match="cost.name='gates' is not accepted with system=diff_drive: the quadrotor"):
        build(compose_cfg("system=diff_drive", "cost=gates", *TINY))


def test_a_short_run_reports_the_gates_metrics(tmp_path):
    m = run(compose_cfg("+task=gates", "sim.duration=0.2", "sim.episodes=2", "controller.num_samples=64",
                        "progress=false", "recording.enabled=false", "threads=1"), tmp_path)
    assert m["status"] == "ok" and m["successes"] == 0 and m["gates_passed"] == 0.0 and m["frame_episodes"] == 0
    assert m["swingup_time"] is None and "through every gate" in m["summary"]


@pytest.mark.compile
def test_compiled_gates_command_equals_the_eager_one():
    quad = Quadrotor(dtype=F64)
    gates = Gates(ROWS, dtype=F64)
    cost = GatesCost(quad, gates, GatePath(gates, [0.0, 0.0, 1.0]))

    def command(compile):
        c = MPPI(quad, cost, GaussianNoise(4, std=0.2, dtype=F64), num_samples=64, horizon=10, dt=0.05,
                 u_init=float(quad.hover_thrust()), compile=compile, seed=1)
        return c.command(torch.tensor([0.0, 0.1, 1.0, 0.5] + [0.0] * 8, dtype=F64))[0]

    torch.testing.assert_close(command(True), command(False), rtol=1e-9, atol=1e-10)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["mppi", "cem"])  # (CEM: sampling along the noise factor's columns)
def test_mppi_and_cem_fly_through_the_gates(tmp_path, controller):
    m = run(compose_cfg("+task=gates", f"controller={controller}", "sim.episodes=2", "sim.seed=0", "progress=false",
                        "recording.enabled=false", "threads=1"), tmp_path)
    assert m["successes"] == 2 and m["frame_episodes"] == 0 and m["gates_passed"] == 4.0 and m["finish_time"] < 10


@pytest.mark.parametrize("controller", ["mppi", "predictive_sampling", "cem", "smooth_mppi", "log_mppi",
                                        "tsallis_mppi"])
def test_every_controller_of_the_suite_takes_the_tasks_noise(tmp_path, controller):
    m = run(compose_cfg("+task=gates", f"controller={controller}", *TINY), tmp_path)  # (a square noise factor)
    assert m["status"] == "ok" and m["gates_passed"] == 0
