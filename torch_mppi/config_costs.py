"""The schemas of ``conf/cost/``: one dataclass per cost, stored by :func:`torch_mppi.config.register` as
``schema/cost/NAME``, so Hydra refuses a wrong type or an unknown key of a cost while composing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class SwingupCostConfig:
    """:func:`torch_mppi.costs.swingup_cost`; ``lqr_q`` and ``state`` are ``nx`` weights (None: the default)."""

    name: str = "swingup"
    energy: float = 1.0
    tip: float = 0.2
    control: float = 1e-3
    lqr_q: list[float] | None = None
    lqr_r: float = 1.0
    cap: float = 100.0
    state: list[float] | None = None


@dataclass
class QuadraticCostConfig:
    """``e^T diag(state) e + control |u|^2`` running and ``e^T diag(terminal) e`` terminal (None: no terminal)."""

    name: str = "quadratic"
    state: list[float] | None = None  # None: 10 on positions and angles, 1 on velocities
    control: float = 1e-3
    terminal: list[float] | None = None
    wrap: bool = True  # False: the plain difference x - goal, no angle wrapping (the seed's MATLAB cost)


@dataclass
class ReachCostConfig:
    """:func:`torch_mppi.costs.reach_cost` of a URDF arm: ``target`` in the plane ``(x, y)`` or the world
    ``(x, y, z)``; a run succeeds when the end effector stays within ``tolerance`` (m) over the last second."""

    name: str = "reach"
    target: list[float] = field(default_factory=lambda: [0.3, 0.8])
    terminal: float = 10.0
    control: float = 1e-2
    limits: float = 100.0
    tolerance: float = 0.03
    running: float = 1.0  # the weight of the running distance term
    distance: str = "squared"  # squared | smooth: the running term's |p - target|^2 or sqrt(|p - target|^2 + 1 cm^2)
    velocity: float = 0.0  # a torque-controlled arm: the weight of |qdot|^2, running and terminal
    obstacles: list[list[float]] | None = None  # spheres, rows [x, y, z, radius] (m); a torque-controlled arm's
    collision: float = 50.0  # the weight of the links' soft contact cost with the obstacles
    margin: float = 0.05  # m: the soft contact cost is 0 beyond it


@dataclass
class NavigationCostConfig:
    """:func:`torch_mppi.worlds.navigation_cost` of a vehicle driving to ``goal`` among obstacles: discs
    ``obstacles`` (rows ``[x, y, radius]``), boxes (rows ``[x, y, half width, half height]``) and a random forest
    of ``trees`` discs in ``[0, area]^2`` drawn from ``sim.seed`` (one per episode). The controller reads the
    clearance from a map of ``costmap`` m per cell (null: from the obstacles themselves) and, with
    ``route=geodesic``, the distance to the goal along the free space from a route map of ``route_resolution`` m
    per cell (:func:`torch_mppi.worlds.route.route_map`); the metrics read the obstacles. A run succeeds
    within ``tolerance`` (m) of the goal over the last second without a collision."""

    name: str = "navigation"
    goal: list[float] = field(default_factory=lambda: [10.0, 0.0])
    tolerance: float = 1.0
    robot_radius: float = 0.3
    goal_weight: float = 1.0
    terminal: float = 5.0
    collision: float = 1000.0
    soft: float = 20.0
    margin: float = 0.5
    control: float = 0.01
    obstacles: list[list[Any]] | None = None
    boxes: list[list[Any]] | None = None
    trees: int = 0
    area: float = 50.0
    tree_radius: list[float] = field(default_factory=lambda: [0.25, 0.5])
    clearing: float = 2.0
    costmap: float | None = 0.1
    route: str = "geodesic"  # the distance to the goal: geodesic (along the free space, a route map) | euclidean
    route_resolution: float = 0.5  # m per cell of the route map


@dataclass
class RaceCostConfig:
    """:class:`torch_mppi.worlds.RaceCost` of the bicycle round an oval track (:meth:`torch_mppi.worlds.Track.oval`:
    semi-axes ``a``, ``b`` m through ``points`` points, ``width`` m wide), or round the closed centre line
    ``centre`` (rows ``[x, y]``, at least 3) when it is given. A run succeeds with a lap in the episode and the
    car's edge (``margin`` m from its centre) never off the track."""

    name: str = "race"
    a: float = 40.0
    b: float = 20.0
    points: int = 48
    width: float = 8.0
    centre: list[list[Any]] | None = None
    progress: float = 1.0
    centre_weight: float = 1.0
    off: float = 1000.0
    margin: float = 1.0
    grip: float = 1.0
    a_lat: float = 8.0
    control: float = 0.01


@dataclass
class CostmapTrackCostConfig:
    """:class:`torch_mppi.worlds.CostmapTrackCost` of a robot round a track read from costmaps
    (:class:`torch_mppi.worlds.TrackMaps`: the corridor's cost, ``outside`` beyond its edges, and the direction of
    travel, ``resolution`` m per cell, ``border`` m round the corridor): an oval (semi-axes ``a``, ``b`` m through
    ``points`` points, ``width`` m wide) or the closed centre line ``centre`` (rows ``[x, y]``). A run succeeds with
    a lap in the episode and the robot's edge (``margin`` m from its centre) never out of the corridor."""

    name: str = "costmap_track"
    a: float = 4.0
    b: float = 3.0
    points: int = 96
    width: float = 1.2
    centre: list[list[Any]] | None = None
    resolution: float = 0.1
    border: float = 1.0
    outside: float = 10.0
    v_target: float = 1.0
    corridor: float = 10.0
    speed: float = 10.0
    control: float = 0.01
    margin: float = 0.2


@dataclass
class GatesCostConfig:
    """:class:`torch_mppi.worlds.gates.GatesCost` of the quadrotor through ring gates in order: ``gates`` rows
    ``[x, y, z, yaw, radius]`` (the centre, the direction of passage's yaw, the opening's radius; m and rad),
    ``frame`` m the frames' tube radius, the robot a sphere of ``robot_radius`` m; the path followed runs from the
    start through each gate (``approach`` m before and after it) and ``run_out`` m on. A run succeeds with every
    gate passed in order and no frame touched."""

    name: str = "gates"
    gates: list[list[Any]] = field(default_factory=lambda: [[3.0, 0.0, 1.0, 0.0, 0.6]])
    frame: float = 0.05
    robot_radius: float = 0.25
    approach: float = 1.0
    run_out: float = 3.0
    v_target: float = 2.0
    speed: float = 5.0
    lateral: float = 20.0
    collision: float = 1000.0
    soft: float = 20.0
    margin: float = 0.3
    attitude: float = 5.0
    rates: float = 5.0
    control: float = 0.1
    progress: float = 1.0


@dataclass
class FunctionCostConfig:
    """:class:`torch_mppi.costs.FunctionCost` of one's own plain functions, each named by its import path
    (``package.module.function``, importable where the app runs: installed, or on ``PYTHONPATH``): ``running``
    ``q(x, u) -> (...)`` and ``terminal`` ``phi(x) -> (...)``, either may be None (not both)."""

    name: str = "function"
    running: str | None = None
    terminal: str | None = None
