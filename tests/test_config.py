"""conf/, torch_mppi/config.py and torch_mppi/build.py: every option of every group composes and builds; bad
values are refused before any rollout with one line naming the key; the CLI exits non-zero for each."""

from __future__ import annotations

import subprocess
import sys

import pytest
import torch
from hydra_util import REPO, compose_cfg, env, run_app_calls
from omegaconf import OmegaConf

from torch_mppi.build import ConfigError, build
from torch_mppi.run import CONF_DIR

TINY = ["controller.num_samples=8", "sim.duration=0.05", "progress=false"]


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


GROUPS = sorted(p.name for p in CONF_DIR.iterdir() if p.is_dir())  # every group is composed below
ADDED_GROUPS = ("task", "benchmark", "tune")


def test_conf_dir_is_the_checkouts():
    assert CONF_DIR == REPO / "conf"
    assert {"system", "cost", "noise", "controller", "sim"} <= set(GROUPS)


@pytest.mark.parametrize("group_option", [(g, o) for g in GROUPS for o in options(g)], ids="{0[0]}={0[1]}".format)
def test_every_option_composes_and_builds(group_option):
    group, option = group_option
    # a cost made for one system (arm_reach: a URDF arm's) is built with that system
    own = [f"system={s}" for s in options("system") if group == "cost" and (option == s or option.startswith(f"{s}_"))]
    if group == "system_defaults":  # a system's values of other groups (a noise scale per control) with that system
        own = [f"system={option}"]
    vehicles = {"navigation": "diff_drive", "race": "bicycle", "costmap_track": "diff_drive", "gates": "quadrotor"}
    if group == "cost" and option in vehicles:  # a vehicle's
        own = [f"system={vehicles[option]}"]
    if group == "cost" and option == "function":  # one's own function, by its import path (tests/own_functions.py)
        own = ["cost.running=own_functions.pendulum_upright"]
    if group == "tuned":  # a controller's preset for a system: CONTROLLER_SYSTEM, chosen by the two
        controller = _preset_controller(option)
        if _brings_a_task(option):  # a task's preset, named CONTROLLER_TASK_VARIANT: chosen by name alone
            own = [f"controller={controller}", f"tuned={option}"]
        else:
            system = _preset_system(option)
            own = [f"controller={controller}", f"system={system}"]
            if option != f"{controller}_{system}":  # a named variant, not the one chosen by controller and system
                own.append(f"tuned={option}")
        option = None
    added = "+" if group in ADDED_GROUPS else ""  # groups outside config.yaml's defaults list: +task=, +benchmark=
    chosen = [] if option is None else [f"{added}{group}={option}"]
    cfg = compose_cfg(*chosen, *(own if group == "tuned" else own[:1]), *TINY)
    built = build(cfg)
    assert built.controller.num_samples == 8
    assert built.x0.shape == ((cfg.sim.episodes,) if cfg.sim.episodes > 1 else ()) + (built.model.nx,)
    OmegaConf.to_yaml(cfg, resolve=True)  # every interpolation resolves


def _preset_controller(option: str) -> str:
    return next(c for c in options("controller") if option.startswith(f"{c}_"))


def _preset_system(option: str) -> str:
    """The system of a preset named CONTROLLER_SYSTEM or CONTROLLER_SYSTEM_VARIANT (chosen by name: tuned=...)."""
    rest = option.removeprefix(_preset_controller(option) + "_")
    return max((s for s in options("system") if rest == s or rest.startswith(f"{s}_")), key=len)


def _brings_a_task(option: str) -> bool:
    defaults = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "tuned" / f"{option}.yaml")).get("defaults") or []
    return any(isinstance(d, dict) and "/task" in d for d in defaults)


def test_a_tasks_tuned_preset_wins_over_its_task():
    # +task= comes after every other default, so a preset that changes a task's own values brings its task
    cfg = compose_cfg("controller=smooth_mppi", "tuned=smooth_mppi_gates_optuna")
    assert cfg.system.name == "quadrotor" and cfg.cost.name == "gates"
    assert cfg.controller.horizon == 10 and cfg.noise.gain == pytest.approx(0.2711)  # the task's horizon is 20
    assert compose_cfg("+task=gates").controller.horizon == 20
    with pytest.raises(Exception, match="task appears more than once"):
        compose_cfg("+task=gates", "controller=smooth_mppi", "tuned=smooth_mppi_gates_optuna")


def _leaves(node, prefix=""):
    if not isinstance(node, dict):
        return {prefix}
    return set().union(*(_leaves(v, f"{prefix}.{k}" if prefix else str(k)) for k, v in node.items() if k != "defaults"))


def _task_system(task: str) -> str | None:
    defaults = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "task" / f"{task}.yaml")).get("defaults") or []
    return next((d["override /system"] for d in defaults if isinstance(d, dict) and "override /system" in d), None)


def test_no_task_sets_back_a_value_of_its_systems_tuned_presets():
    # a system's preset sits before +task= in the defaults; a task setting the same key would silently win
    for option in options("tuned"):
        if _brings_a_task(option):
            continue
        preset = _leaves(OmegaConf.to_container(OmegaConf.load(CONF_DIR / "tuned" / f"{option}.yaml")))
        system = _preset_system(option)
        for task in (t for t in options("task") if _task_system(t) == system):
            own = _leaves(OmegaConf.to_container(OmegaConf.load(CONF_DIR / "task" / f"{task}.yaml")))
            assert not preset & own, (f"+task={task} sets {sorted(preset & own)} back over tuned/{option}.yaml: "
                                      "let the preset bring its task (defaults: - /task: NAME)")


@pytest.mark.parametrize("system", options("system"))
def test_defaults_follow_the_system(system):
    cfg = compose_cfg(f"system={system}")
    assert cfg.system.name == system
    defaults = OmegaConf.load(CONF_DIR / "system_defaults" / f"{system}.yaml")
    assert cfg.noise.std == defaults.noise.std and cfg.sim.duration == defaults.sim.duration
    slot = OmegaConf.load(CONF_DIR / "cost" / f"{system}.yaml")  # names the system's default cost
    named = slot.defaults[0]
    what = {"arm7": "_reach", "arm7_torque": "_reach", "planar_arm": "_reach", "diff_drive": "navigation",
            "diff_drive_wheels": "navigation", "bicycle": "navigation", "quadrotor": "_hover"}.get(system, "_swingup")
    assert named.endswith(what)  # named for what it is
    cost = OmegaConf.load(CONF_DIR / "cost" / f"{named}.yaml")
    assert cfg.cost.name == cost.name and cfg.cost.get("state") == cost.get("state")
    built = build(cfg)
    assert built.model.nu == built.noise.nu


def test_the_control_period_and_the_bounds_follow_their_sources():
    """One value set once reaches every object that depends on it: the control period of the closed loop is
    the controller's replanning period, and a system's bound bounds the controller's samples symmetrically."""
    built = build(compose_cfg("sim.dt=0.02", "system.u_max=7", "sim.duration=0.1"))
    assert built.sim["dt"] == built.controller.control_dt == 0.02
    assert built.model.u_min.tolist() == built.controller.u_min.tolist() == [-7.0]
    assert built.controller.u_max.tolist() == [7.0]


@pytest.mark.parametrize(("overrides", "footer"), [
    ([], True),  # 10 s at 0.01 s: 1000 steps
    (["sim.duration=200"], True),  # 20,000 steps
    (["sim.duration=300"], False),  # 30,000: the footer's index would keep growing, so none
    (["sim.duration=300", "recording.footer=true"], True),
    (["recording.footer=false"], False),
])
def test_the_recording_footer_is_left_out_of_long_episodes(overrides, footer):
    assert build(compose_cfg("system=cartpole", *overrides)).recording["footer"] is footer


def test_build_device_dtype_and_plant():
    built = build(compose_cfg("dtype=float64", "sim.mismatch.relative=0.2"))
    assert built.model.dtype == torch.float64 and built.x0.dtype == torch.float64
    assert torch.allclose(built.plant.m2, 1.2 * built.model.m2) and torch.allclose(built.plant.I2, 1.2 * built.model.I2)
    assert torch.allclose(built.plant.l1, built.model.l1)
    built = build(compose_cfg("system=two_link_arm", "noise.sigma=[[4.0,1.0],[1.0,9.0]]"))
    assert torch.allclose(built.noise.sigma, torch.tensor([[4.0, 1.0], [1.0, 9.0]]))
    uniform = build(compose_cfg("sim.mismatch.mode=uniform", "sim.mismatch.names=[m1]", "sim.seed=3")).plant.m1
    assert uniform == build(compose_cfg("sim.mismatch.mode=uniform", "sim.mismatch.names=[m1]", "sim.seed=3")).plant.m1
    x0 = build(compose_cfg("system=pendulum", "sim.initial_state=[0.1,0.0]")).x0
    assert x0.tolist() == pytest.approx([0.1, 0.0])


@pytest.mark.parametrize("overrides,std", [
    ([], [3.0, 0.75]),  # the two-link arm's default: each joint's noise in proportion to its gravity torque
    (["noise.std=2"], [2.0, 0.5]),  # the scale keeps the joints' ratio
    (["noise.scale=null"], [3.0, 3.0]),
    (["noise=colored"], [3.0, 0.75]),
    (["noise.gain=0.5"], [1.5, 0.375]),  # the gain multiplies the noise whatever its form
    (["noise=colored", "noise.gain=2"], [6.0, 1.5]),
])
def test_noise_scale_gives_each_control_its_std(overrides, std):
    noise = build(compose_cfg("system=two_link_arm", *overrides)).noise
    assert torch.diagonal(noise.chol).tolist() == pytest.approx(std)


def test_noise_gain_scales_a_covariance_and_a_factor():
    sigma = build(compose_cfg("system=two_link_arm", "noise.sigma=[[4.0,1.0],[1.0,9.0]]", "noise.gain=0.5")).noise
    assert torch.allclose(sigma.sigma, 0.25 * torch.tensor([[4.0, 1.0], [1.0, 9.0]]))
    gates, halved = (build(compose_cfg("+task=gates", *extra)).noise for extra in ((), ("noise.gain=0.5",)))
    assert torch.allclose(halved.chol, 0.5 * gates.chol) and torch.allclose(halved.sigma, 0.25 * gates.sigma)


# key named in the message, override; all are refused before any rollout
RANGE_ERRORS = [
    ("controller.lambda_", "controller.lambda_=-1.0"),
    ("controller.lambda_", "controller.lambda_=0"),
    ("controller.num_samples", "controller.num_samples=0"),
    ("controller.horizon", "controller.horizon=0"),
    ("controller.dt", "controller.dt=0"),
    ("controller.dt", "controller.dt=-0.05"),
    ("controller.iterations", "controller.iterations=0"),
    ("controller.ess_target", "controller.ess_target=1.5"),
    ("controller.num_elites", "controller=cem controller.num_elites=5000"),
    ("controller.alpha", "controller=cem controller.alpha=0"),
    ("controller.q", "controller=tsallis_mppi controller.q=0"),
    ("noise.beta", "noise=colored noise.beta=-1"),
    ("controller.substeps", "controller.substeps=0"),
    ("controller.interpolation", "controller.interpolation=quintic"),
    ("controller.integrator", "controller.integrator=midpoint"),
    ("controller.temperature", "controller.temperature=hot"),
    ("controller.u_min", "controller.u_min=5 controller.u_max=1"),
    ("system.u_min", "system.u_min=20"),
    ("system.u_max", "system.u_max=-1"),
    ("system.m1", "system.m1=-1"),
    ("system.name", "system.name=rocket"),
    ("noise.sigma", "noise.sigma=[[-1.0]]"),
    ("noise.sigma", "system=two_link_arm noise.sigma=[[1.0,2.0],[2.0,1.0]]"),  # not positive definite
    ("noise.sigma", "system=two_link_arm noise.sigma=[[1.0,0.0],[1.0,1.0]]"),  # not symmetric
    ("noise.sigma", "system=two_link_arm noise.sigma=[[1.0]]"),  # not 2 x 2
    ("noise.sigma", "noise.sigma=[[1.0,0.0],[0.0,1.0]]"),  # not 1 x 1
    ("noise.std", "noise.std=0"),
    ("noise.gain", "noise.gain=0"),
    ("noise.gain", "noise=colored noise.gain=-2"),
    ("noise.scale", "system=two_link_arm noise.scale=[1.0]"),  # one factor per control
    ("noise.scale", "system=two_link_arm noise.scale=[1.0,0.0]"),
    ("sim.duration", "sim.duration=-1"),
    ("sim.duration", "sim.duration=0.001"),  # shorter than one control period
    ("sim.dt", "sim.dt=0"),
    ("sim.control_noise_std", "sim.control_noise_std=-1"),
    ("sim.substeps", "sim.substeps=0"),
    ("sim.initial_state", "sim.initial_state=[0.0,0.0]"),
    ("sim.mismatch.relative", "sim.mismatch.relative=-0.1"),
    ("sim.mismatch.mode", "sim.mismatch.mode=normal"),
    ("sim.mismatch.names", "sim.mismatch.names=[m3]"),
    ("cost.lqr_q", "cost.lqr_q=[1.0,2.0]"),
    ("cost.lqr_r", "cost.lqr_r=0"),
    ("cost.energy", "cost.energy=-1"),
    ("device", "device=tpu"),
    ("dtype", "dtype=float16"),
    ("threads", "threads=0"),
    ("controller.foo", "+controller.foo=1"),  # + bypasses Hydra's schema check, build does not
    ("bar", "+bar=1"),
]


@pytest.mark.parametrize("key,override", RANGE_ERRORS, ids=[o for _, o in RANGE_ERRORS])
def test_range_errors_name_the_key(key, override):
    cfg = compose_cfg(*override.split())
    with pytest.raises(ConfigError) as err:
        build(cfg)
    message = str(err.value)
    assert message.startswith("config error: ") and "\n" not in message
    assert f"{key}=" in message, message


def test_cuda_refused_without_a_gpu():
    if torch.cuda.is_available():
        pytest.skip("a GPU is visible")
    with pytest.raises(ConfigError, match="device='cuda' is not accepted"):
        build(compose_cfg("device=cuda"))


# the catalogue through the real entry point: what Hydra refuses while composing and what build refuses, each
# in one line (exit 2)
CATALOGUE = [
    ("controller.foo", "controller.foo=1", 2),  # unknown key
    ("system.m3", "system.m3=1", 2),  # unknown key
    ("controller.num_samples", "controller.num_samples=abc", 2),  # wrong type
    ("sim.duration", "sim.duration=long", 2),  # wrong type
    ("system=rocket", "system=rocket", 2),  # unknown system
    ("controller.lambda_", "controller.lambda_=-1", 2),
    ("controller.lambda_", "controller.lambda_=0", 2),
    ("controller.num_samples", "controller.num_samples=0", 2),
    ("controller.horizon", "controller.horizon=0", 2),
    ("controller.dt", "controller.dt=0", 2),
    ("system.u_min", "system.u_min=30", 2),
    ("noise.sigma", "noise.sigma=[[-1.0]]", 2),
    ("sim.duration", "sim.duration=-1", 2),
]

# runs the entry point once per override in one interpreter (one torch import), as the console script would


@pytest.mark.cli
def test_cli_refuses_the_catalogue(tmp_path):
    jobs = [([override], str(tmp_path / f"run{i}")) for i, (_, override, _) in enumerate(CATALOGUE)]
    results = run_app_calls(jobs, tmp_path, timeout=120)
    for (key, override, code), result in zip(CATALOGUE, results):
        assert result["code"] == code, (override, result)
        assert key in result["stderr"], (override, result["stderr"])
        if code == 2:  # exactly one line, and no run folder is left behind (nothing ran)
            assert result["stderr"].strip().count("\n") == 0 and result["stderr"].startswith("config error: ")
            assert not (tmp_path / f"run{CATALOGUE.index((key, override, code))}").exists()


@pytest.mark.cli
def test_cli_exit_code(tmp_path):
    """The process itself exits with the code (what Hydra refuses exits 2 the same way, through sys.exit), and
    Hydra's default folder outputs/DATE/TIME is removed again, up to the working directory."""
    (tmp_path / "keep.txt").write_text("mine")
    proc = subprocess.run(
        [sys.executable, "-m", "torch_mppi.run", "controller.horizon=0"],
        capture_output=True, text=True, env=env(), cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == "config error: controller.horizon=0 is not accepted: it must be an integer >= 1\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
    mine = tmp_path / "mine"  # a folder that already holds something is left as it is
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    proc = subprocess.run(
        [sys.executable, "-m", "torch_mppi.run", "controller.horizon=0", f"hydra.run.dir={mine}"],
        capture_output=True, text=True, env=env(), cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2 and (mine / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("controller", options("controller"))
def test_every_controller_config_pickles(controller):
    """A sweep job runs in a child process: its composed config (with the controller's generated schema) pickles."""
    import pickle

    cfg = compose_cfg(f"controller={controller}")
    assert pickle.loads(pickle.dumps(cfg)).controller.name == controller
