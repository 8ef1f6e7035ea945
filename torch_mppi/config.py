"""The structured-config schemas of ``conf/``.

Every option of every group in ``conf/`` names its schema (a dataclass stored here in Hydra's ConfigStore) as
its first default, so Hydra refuses a wrong type or an unknown key while composing. Turning a composed config
into objects is :func:`torch_mppi.build.build`. The costs' schemas are in :mod:`torch_mppi.config_costs`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, make_dataclass
from typing import Any

import torch
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from torch_mppi.config_costs import (
    CostmapTrackCostConfig,
    FunctionCostConfig,
    GatesCostConfig,
    NavigationCostConfig,
    QuadraticCostConfig,
    RaceCostConfig,
    ReachCostConfig,
    SwingupCostConfig,
)
from torch_mppi.controllers import CONTROLLERS, SamplingController
from torch_mppi.controllers.base import settings_of
from torch_mppi.metrics import ANGLE_TOL, VELOCITY_TOL
from torch_mppi.systems import (
    Acrobot,
    Arm7,
    Arm7Torque,
    CartPole,
    ControlAffineSystem,
    DiffDrive,
    DiffDriveWheels,
    KinematicArm,
    KinematicBicycle,
    Pendulum,
    PlanarArm,
    Quadrotor,
    RigidBodySystem,
    TwoLinkArm,
)

SYSTEMS: dict[str, type[ControlAffineSystem]] = {
    "acrobot": Acrobot,
    "two_link_arm": TwoLinkArm,
    "cartpole": CartPole,
    "pendulum": Pendulum,
    "planar_arm": PlanarArm,
    "arm7": Arm7,
    "arm7_torque": Arm7Torque,
    "urdf": RigidBodySystem,  # any robot from its URDF file (system.urdf=PATH)
    "diff_drive": DiffDrive,
    "diff_drive_wheels": DiffDriveWheels,
    "bicycle": KinematicBicycle,
    "quadrotor": Quadrotor,
}
DTYPES = {"float32": torch.float32, "float64": torch.float64}
DEVICES = ("cpu", "cuda")
OBJECTIVES = ("cost", "success")  # what the app returns to a sweeper (metrics.tuning_objective for success)


# -- schemas ----------------------------------------------------------------------------------------
def _system_schema(name: str, system: type[ControlAffineSystem]) -> type:
    """``name``, ``u_max``, ``u_min`` and one float per physical parameter, defaulting to the core's values.

    A URDF arm has no physical parameters: ``u_max`` (None: the URDF's joint-velocity limits) and ``home``
    (its start, None: the arm's own home pose); ``system=urdf`` adds the robot's ``urdf`` (a file's path), its
    ``actuated`` joints, its ``end_link`` and its ``upright`` pose.
    """
    if issubclass(system, RigidBodySystem):  # a URDF's masses are not fields: sim.mismatch varies them all
        fields = [("name", str, field(default=name))]
        if system is RigidBodySystem:  # system=urdf: the robot's file and what it does not say
            fields += [
                ("urdf", str, field(default="acrobot")),  # a path to a .urdf file, or a packaged URDF's name
                ("actuated", list[str] | None, field(default=None)),  # None: every joint with a <limit effort> > 0
                ("end_link", str | None, field(default=None)),  # None: "tip" if there is one, else the last joint's
                ("upright", list[float] | None, field(default=None)),  # the goal's joint positions; None: home
            ]
        fields += [
            ("u_max", Any, field(default=None)),  # a number or one per actuated joint; None: the URDF's efforts
            ("u_min", Any, field(default=None)),
            ("home", list[float] | None, field(default=None)),
            ("armature", float, field(default=getattr(system, "ARMATURE", 0.0))),
            ("gravity_compensation", bool, field(default=system is Arm7Torque)),
        ]
        return make_dataclass(f"{system.__name__}Config", fields)
    if issubclass(system, KinematicArm):
        fields = [
            ("name", str, field(default=name)),
            ("u_max", float | None, field(default=None)),
            ("u_min", float | None, field(default=None)),
            ("home", list[float] | None, field(default=None)),
        ]
        return make_dataclass(f"{system.__name__}Config", fields)
    bound = system.default_u_max
    if isinstance(bound, tuple):  # one bound per control (a vehicle's speed and turn rate)
        fields = [
            ("name", str, field(default=name)),
            ("u_max", list[float], field(default_factory=lambda: list(bound))),
            ("u_min", list[float] | None, field(default=None)),  # None: -u_max
        ]
    else:
        fields = [
            ("name", str, field(default=name)),
            ("u_max", float, field(default=bound)),
            ("u_min", float | None, field(default=None)),  # None: -u_max
        ]
    fields += [(param, float, field(default=value)) for param, value in system.defaults.items()]
    return make_dataclass(f"{system.__name__}Config", fields)


SYSTEM_SCHEMAS = {name: _system_schema(name, cls) for name, cls in SYSTEMS.items()}
for _schema in SYSTEM_SCHEMAS.values():  # importable by name, so that a composed config pickles
    _schema.__module__, _schema.__qualname__ = __name__, _schema.__name__
    globals()[_schema.__name__] = _schema


@dataclass
class RecordingConfig:
    """The Rerun recording of a run (:class:`torch_mppi.recording.Recorder`), ``recording.rrd`` in the run's
    folder; ``enabled=false`` creates no Rerun stream at all."""

    enabled: bool = True
    best: int = 32  # highest-weight rollouts drawn per step
    random: int = 8  # and this many samples drawn at random (among all K)
    max_points: int = 8  # points per drawn tip path at most
    trail_steps: int = 300  # steps of the tip's trail
    plan: str = "mean"  # mean | rollout: how the updated plan's path is drawn
    send_every: int = 100  # steps buffered before they are written (each write adds to the file's in-memory index)
    footer: str = "auto"  # auto | true | false: the file's footer (an index of every chunk, held in memory until
    # the end); auto: for episodes of at most FOOTER_MAX_STEPS steps (torch_mppi.build), not for longer ones


@dataclass
class GaussianNoiseConfig:
    """``N(0, std^2 I)``, or ``N(0, sigma)`` when the full covariance ``sigma`` is given."""

    name: str = "gaussian"
    std: float | None = 3.0
    # rows of numbers (typed Any: OmegaConf refuses an integer inside a typed nested list; build takes 4 as 4.0)
    sigma: list[list[Any]] | None = None
    factor: list[list[Any]] | None = None  # Sigma = L L^T from L (nu x m), may be singular; replaces std
    scale: list[float] | None = None  # one factor per control: control i's std is std * scale[i]
    gain: float = 1.0  # times the noise, whichever its form: std and factor times gain, sigma times gain^2


#: controller arguments whose default in the app differs from the class's: the app's command is compiled (a
#: second run of a configuration loads its compiled code from the compile cache, :mod:`torch_mppi.compile_cache`)
APP_DEFAULTS: dict[str, Any] = {"compile": True}
#: controller arguments the app sets itself: the model, cost and noise it builds, the recording's switch, the
#: loop's period (``control_dt`` is ``sim.dt``), and the models a sample is rolled out through with the risk over
#: them (the ``model`` and ``risk`` groups)
APP_SET = ("model", "cost", "noise", "keep_states", "control_dt", "members", "risk")


def _config_type(annotation: str) -> Any:
    """A controller argument's annotation as a type OmegaConf accepts (a tensor argument becomes a float)."""
    parts = [p.strip() for p in annotation.split("|") if p.strip() not in ("Tensor", "torch.Tensor")]
    namespace = {"float": float, "int": int, "str": str, "bool": bool, "None": None}
    types = [namespace[p] for p in parts]
    return types[0] if len(types) == 1 else (types[0] | None if None in types else float)


def controller_schema(name: str, cls: type[SamplingController]) -> type:
    """The schema of ``controller=NAME``, from the controller's own signature: every argument with its default
    (``seed`` follows ``sim.seed``; :data:`APP_DEFAULTS` where the app's differs), so that the class is the one
    source of its defaults."""
    fields = [("name", str, field(default=name))]
    for arg, p in settings_of(cls).items():
        if arg in APP_SET:
            continue
        default = "${sim.seed}" if arg == "seed" else APP_DEFAULTS.get(arg, p.default)
        if arg == "compile" and not cls.compilable:  # a variant the compiled engine cannot run: eager, no warning
            default = False
        fields.append((arg, _config_type(p.annotation), field(default=default)))
    return make_dataclass(f"{cls.__name__}Config", fields)


CONTROLLER_SCHEMAS = {name: controller_schema(name, cls) for name, cls in CONTROLLERS.items()}
for _schema in CONTROLLER_SCHEMAS.values():  # importable by name, so that a composed config pickles
    _schema.__module__, _schema.__qualname__ = __name__, _schema.__name__
    globals()[_schema.__name__] = _schema


@dataclass
class ColoredNoiseConfig:
    """:class:`torch_mppi.noise.ColoredNoise`: power spectrum ``1 / f^beta`` along the horizon (0 white, 1 pink,
    2 red), marginal ``N(0, std^2 I)`` or ``N(0, sigma)``."""

    name: str = "colored"
    std: float | None = 3.0
    sigma: list[list[float]] | None = None
    beta: float = 1.0
    scale: list[float] | None = None  # one factor per control: control i's std is std * scale[i]
    gain: float = 1.0  # one number times the noise: std times gain, sigma times gain^2


@dataclass
class MismatchConfig:
    """The plant's parameters ``names`` (None: every mass) differ from the model's by ``relative``."""

    relative: float = 0.1
    mode: str = "fixed"  # fixed | uniform
    names: list[str] | None = None


@dataclass
class SuccessConfig:
    """The strict success rule (:func:`torch_mppi.metrics.balanced_mask`): every joint angle within ``angle_tol``
    (rad) of the upright and every joint's rate within ``velocity_tol`` (rad/s), over the whole last second."""

    angle_tol: float = ANGLE_TOL
    velocity_tol: float = VELOCITY_TOL


@dataclass
class SimConfig:
    """The arguments of :func:`torch_mppi.sim.simulate`; ``initial_state`` None starts hanging at rest."""

    duration: float = 10.0
    dt: float = 0.01
    control_noise_std: float = 1.0
    process_noise_std: float = 0.0
    substeps: int = 1
    seed: int = 0
    initial_state: list[float] | None = None
    episodes: int = 1  # E episodes advanced together (E x K rollouts per step), each with its own noise
    initial_state_std: float = 0.0  # std of a Gaussian spread of the E initial states around initial_state
    mismatch: MismatchConfig = field(default_factory=MismatchConfig)
    checkpoint_every: float | None = 1.0  # s of simulated time between writes of the episode so far (None: off)
    # the time a command takes to reach the plant (torch_mppi.latency): 0 (the clock stops while it is computed), a
    # delay in seconds, measured (each command's compute time x compute_scale) or replay:PATH (an episode.npz's)
    latency: Any = 0.0
    compute_scale: float = 1.0  # measured delays are the compute times times this (4: a computer 4 times slower)
    success: SuccessConfig = field(default_factory=SuccessConfig)  # what counts as balanced (metrics.json)


@dataclass
class ModelConfig:
    """What the controller plans through (:mod:`torch_mppi.build_models`).

    ``name=exact``: the system's own equations; with ``members`` M > 1, M physical models at once, each mass
    (with what scales with it) the nominal times ``1 + spread U(-1, 1)``, drawn per member from ``seed``, each
    sample's M costs reduced by ``risk``. ``name=learned``: a network fitted to the plant's transitions
    (:mod:`torch_mppi.learning`), refitted every ``retrain_every`` steps; ``members`` > 1 is an ensemble, its
    rollouts propagated by ``propagation`` (fixed: a member per sample; mean; members: every member, the costs
    reduced by ``risk``); the seed data ``seed_transitions`` from random controls held ``seed_hold`` steps, or
    the file ``seed_file`` (an ``.npz`` of :meth:`~torch_mppi.learning.Transitions.save`). The keys of the
    other name are not read (one schema, so that a preset of either can be run with the other)."""

    name: str = "exact"  # exact | learned
    members: int = 1
    spread: float = 0.3  # exact
    propagation: str = "fixed"  # learned: fixed | mean | members
    width: int = 32
    depth: int = 2
    activation: str = "tanh"  # tanh | silu | relu
    epochs: int = 100
    batch_size: int = 128
    lr: float = 3e-3
    weight_decay: float = 0.0
    validation: float = 0.1
    patience: int | None = 20
    seed_transitions: int = 1000
    seed_hold: int = 5
    seed_file: str | None = None
    retrain_every: int | None = 20  # steps between refits (None: the seed fit only)
    seed: int = "${sim.seed}"  # type: ignore[assignment]


@dataclass
class PlantConfig:
    """What the closed loop steps (:func:`torch_mppi.build_sim.build_plant`). ``name=model``: the system's own equations
    with ``sim.mismatch``, integrated by RK4. ``name=mujoco``: MuJoCo's model of the same system with the same
    perturbations (:mod:`torch_mppi.plants.mujoco`: the cart-pole, the acrobot, the two-link arm, a URDF's
    rigid-body system), stepped at ``timestep`` (s; ``sim.dt / sim.substeps`` a whole number of them) by its
    ``integrator`` (RK4 | Euler | implicitfast)."""

    name: str = "model"  # model | mujoco
    timestep: float = 0.001
    integrator: str = "RK4"


@dataclass
class RiskConfig:
    """The risk over the members (:mod:`torch_mppi.risk`): ``mean``, ``worst``, ``var`` and ``cvar`` (``alpha``
    in (0, 1], the worst share of the members), ``exponential`` (``gamma != 0``, in the cost's inverse units)."""

    name: str = "mean"
    alpha: float | None = None
    gamma: float | None = None


@dataclass
class Config:
    """The top level: one option of each group plus where and how to compute."""

    system: Any = MISSING
    cost: Any = MISSING
    noise: Any = MISSING
    controller: Any = MISSING
    sim: Any = MISSING
    model: Any = MISSING
    risk: Any = MISSING
    plant: Any = MISSING
    device: str = "cpu"
    dtype: str = "float32"
    threads: int | None = None
    progress: bool = True
    objective: str = "cost"  # what the app returns to a sweeper: cost (the episodes' mean cost) | success
    recording: RecordingConfig = field(default_factory=RecordingConfig)


def register() -> None:
    """Store every schema in Hydra's ConfigStore (done on import; storing twice is harmless)."""
    cs = ConfigStore.instance()
    cs.store(name="schema_config", node=Config)
    for name, schema in SYSTEM_SCHEMAS.items():
        cs.store(group="schema/system", name=name, node=schema)
    cs.store(group="schema/cost", name="swingup", node=SwingupCostConfig)
    cs.store(group="schema/cost", name="quadratic", node=QuadraticCostConfig)
    cs.store(group="schema/cost", name="reach", node=ReachCostConfig)
    cs.store(group="schema/cost", name="navigation", node=NavigationCostConfig)
    cs.store(group="schema/cost", name="race", node=RaceCostConfig)
    cs.store(group="schema/cost", name="costmap_track", node=CostmapTrackCostConfig)
    cs.store(group="schema/cost", name="gates", node=GatesCostConfig)
    cs.store(group="schema/cost", name="function", node=FunctionCostConfig)
    cs.store(group="schema/noise", name="gaussian", node=GaussianNoiseConfig)
    cs.store(group="schema/noise", name="colored", node=ColoredNoiseConfig)
    for name, schema in CONTROLLER_SCHEMAS.items():
        cs.store(group="schema/controller", name=name, node=schema)
    cs.store(group="schema/sim", name="sim", node=SimConfig)
    cs.store(group="schema/model", name="model", node=ModelConfig)
    cs.store(group="schema/risk", name="risk", node=RiskConfig)
    cs.store(group="schema/plant", name="plant", node=PlantConfig)


register()
