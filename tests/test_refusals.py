"""A catalogue of refused inputs: through the app's overrides and through the Python API, every one refused
before any rollout with one line naming the key or argument, the value and what is accepted.

The app's part composes each override with ``hydra.compose`` and builds it (:func:`torch_mppi.build.build`, what
the app runs before any rollout); a few go through the real entry point in a subprocess (exit 2, one line on
stderr, no traceback, no episode). Hydra's own refusals (a wrong type, an unknown key or group option) happen
while composing, before our code runs; they name the key and print no traceback."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pytest
import torch
from hydra.errors import HydraException
from hydra_util import compose_cfg, env, run_app_calls
from omegaconf.errors import OmegaConfBaseException

from torch_mppi.build import ConfigError, build
from torch_mppi.controllers import CEM, MPPI
from torch_mppi.costs import ControlQuadratic, QuadraticState, swingup_cost
from torch_mppi.integrators import get_integrator
from torch_mppi.noise import GaussianNoise, WienerProcess
from torch_mppi.recording import Recorder
from torch_mppi.rollout import rollout
from torch_mppi.sim import mismatched, simulate
from torch_mppi.systems import Acrobot, CartPole, Pendulum, TwoLinkArm

TINY = ["controller.num_samples=8", "sim.duration=0.05", "progress=false"]
nan, inf = math.nan, math.inf

# (overrides, the key the message names); refused by build before any rollout
APP = [
    # ranges of the controller
    ("controller.num_samples=0", "controller.num_samples"),
    ("controller.num_samples=-5", "controller.num_samples"),
    ("controller.num_samples=200000000", "controller.num_samples"),  # more memory than there is (estimate)
    ("controller.horizon=0", "controller.horizon"),
    ("controller.dt=0", "controller.dt"),
    ("controller.dt=nan", "controller.dt"),
    ("controller.lambda_=0", "controller.lambda_"),
    ("controller.lambda_=-1", "controller.lambda_"),
    ("controller.lambda_=inf", "controller.lambda_"),
    ("controller.substeps=0", "controller.substeps"),
    ("controller.iterations=0", "controller.iterations"),
    ("controller.integrator=midpoint", "controller.integrator"),
    ("controller.interpolation=quintic", "controller.interpolation"),
    ("controller.temperature=hot", "controller.temperature"),
    ("controller.ess_target=1.5", "controller.ess_target"),
    ("controller.compile_chunk=0", "controller.compile_chunk"),
    # bounds reversed or not finite
    ("controller.u_min=5 controller.u_max=1", "controller.u_min"),
    ("controller.u_max=inf", "controller.u_max"),
    ("system.u_max=-1", "system.u_max"),
    ("system.u_max=inf", "system.u_max"),
    ("system.u_min=nan", "system.u_min"),
    # physical parameters: negative, zero or not finite masses and lengths
    ("system.m1=-1", "system.m1"),
    ("system.l1=0", "system.l1"),
    ("system=cartpole system.l=-0.5", "system.l"),
    ("system=pendulum system.m=nan", "system.m"),
    ("system.I2=inf", "system.I2"),
    # noise: std, covariance not positive definite, not symmetric, wrong size, not numbers
    ("noise.std=0", "noise.std"),
    ("noise.std=-3", "noise.std"),
    ("noise.sigma=[[-1.0]]", "noise.sigma"),
    ("system=two_link_arm noise.sigma=[[1.0,2.0],[2.0,1.0]]", "noise.sigma"),
    ("system=two_link_arm noise.sigma=[[1.0,0.0],[1.0,1.0]]", "noise.sigma"),
    ("noise.sigma=[[1.0,0.0],[0.0,1.0]]", "noise.sigma"),
    ("noise.sigma=[[nan]]", "noise.sigma"),
    ("noise.sigma=[[a]]", "noise.sigma"),
    ("noise.factor=[[1.0],[1.0]]", "noise.factor"),
    # the episode: durations, episodes, periods, noise levels, initial state, checkpoints
    ("sim.duration=0", "sim.duration"),
    ("sim.duration=-1", "sim.duration"),
    ("sim.duration=0.001", "sim.duration"),
    ("sim.dt=0", "sim.dt"),
    ("sim.episodes=0", "sim.episodes"),
    ("sim.control_noise_std=-1", "sim.control_noise_std"),
    ("sim.process_noise_std=nan", "sim.process_noise_std"),
    ("sim.initial_state_std=-0.1", "sim.initial_state_std"),
    ("sim.initial_state=[0.0,0.0]", "sim.initial_state"),
    ("sim.initial_state=[nan,0.0,0.0,0.0]", "sim.initial_state"),
    ("sim.success.angle_tol=-0.1", "sim.success.angle_tol"),
    ("sim.success.angle_tol=0", "sim.success.angle_tol"),
    ("sim.success.angle_tol=4.0", "sim.success.angle_tol"),  # more than pi: every angle would count
    ("sim.success.velocity_tol=-2", "sim.success.velocity_tol"),
    ("sim.success.velocity_tol=inf", "sim.success.velocity_tol"),
    ("+sim.success.tip=0.9", "sim.success.tip"),  # + bypasses Hydra's schema check, build does not
    ("sim.initial_state=[inf,0.0,0.0,0.0]", "sim.initial_state"),
    ("sim.checkpoint_every=0", "sim.checkpoint_every"),
    # mismatch outside [0, 1), unknown mode or parameter
    ("sim.mismatch.relative=1.5 sim.mismatch.mode=uniform", "sim.mismatch.relative"),
    ("sim.mismatch.relative=1.0 sim.mismatch.mode=uniform", "sim.mismatch.relative"),
    ("sim.mismatch.relative=-0.1", "sim.mismatch.relative"),
    ("sim.mismatch.mode=normal", "sim.mismatch.mode"),
    ("sim.mismatch.names=[m3]", "sim.mismatch.names"),
    # costs
    ("cost.lqr_q=[1.0,2.0]", "cost.lqr_q"),
    ("cost.lqr_r=0", "cost.lqr_r"),
    ("cost.energy=-1", "cost.energy"),
    ("cost.state=[1.0,-1.0,0.0,0.0]", "cost.state"),
    ("cost=planar_arm_reach", "cost.name"),  # a URDF arm's cost on the acrobot
    # where and how
    ("device=tpu", "device"),
    ("dtype=float16", "dtype"),
    ("threads=0", "threads"),
    ("recording.send_every=0", "recording.send_every"),
    ("recording.plan=best", "recording.plan"),
    ("recording.footer=maybe", "recording.footer"),
    # unknown keys added with +, which bypasses Hydra's check
    ("+controller.foo=1", "controller.foo"),
    ("+sim.mismatch.scale=2", "sim.mismatch.scale"),
    ("+bar=1", "bar"),
]

# refused by Hydra while composing: wrong types, unknown keys and group options
HYDRA = [
    ("controller.num_samples=abc", "controller.num_samples"),
    ("controller.num_samples=1.5", "controller.num_samples"),
    ("sim.duration=long", "sim.duration"),
    ("controller.compile=maybe", "controller.compile"),
    ("noise.sigma=4", "noise.sigma"),
    ("controller.foo=1", "controller.foo"),
    ("system.m3=1", "system.m3"),
    ("system=rocket", "system"),
    ("cost=nope", "cost"),
    ("sim.success.angle_tol=small", "sim.success.angle_tol"),
]


def test_the_catalogue_is_large_enough():
    assert len(APP) + len(HYDRA) >= 30 and len(API) >= 30
    assert len({o for o, _ in APP + HYDRA}) == len(APP) + len(HYDRA)


@pytest.mark.parametrize("override, key", APP, ids=[o for o, _ in APP])
def test_the_app_refuses(override, key):
    cfg = compose_cfg(*TINY, *override.split())
    started = time.perf_counter()
    with pytest.raises(ConfigError) as err:
        build(cfg)
    message = str(err.value)
    assert message.startswith("config error: ") and "\n" not in message, message
    assert f"{key}=" in message, message  # the key and its value
    assert any(word in message for word in ("accepted", "required")), message  # what is accepted
    assert time.perf_counter() - started < 5.0  # before any work


@pytest.mark.parametrize("override, key", HYDRA, ids=[o for o, _ in HYDRA])
def test_hydra_refuses_while_composing(override, key):
    with pytest.raises((HydraException, OmegaConfBaseException)) as err:
        compose_cfg(*TINY, *override.split())
    text = f"{err.value} {err.value.__cause__ or ''}"
    assert key.split(".")[-1] in text, text


def test_memory_refusal_gives_the_numbers():
    with pytest.raises(ConfigError) as err:
        build(compose_cfg(*TINY, "controller.num_samples=200000000"))
    message = str(err.value)
    assert "needs about" in message and "GB" in message and "free" in message and "fits" in message, message
    fits = int(message.rsplit("K <= ", 1)[1].split()[0])
    assert 1000 < fits < 200_000_000
    build(compose_cfg(*TINY, f"controller.num_samples={min(fits // 4, 200_000)}"))  # what fits is accepted


def test_integer_covariance_is_taken_as_float():
    built = build(compose_cfg("noise.sigma=[[4]]", *TINY))
    assert built.noise.sigma.dtype == torch.float32 and built.noise.sigma.tolist() == [[4.0]]
    built = build(compose_cfg("system=two_link_arm", "noise.sigma=[[4,1],[1,9]]", *TINY))
    assert built.noise.sigma.tolist() == [[4.0, 1.0], [1.0, 9.0]]


def test_mismatch_in_range_keeps_masses_positive():
    plant = build(compose_cfg("sim.mismatch.relative=0.99", "sim.mismatch.mode=uniform", "sim.episodes=64",
                              *TINY)).plant  # fmt: skip
    assert bool((plant.m1 > 0).all() and (plant.m2 > 0).all()) and plant.m1.shape == (64,)
    assert float(plant.m1.min()) < 0.2 and float(plant.m1.max()) > 1.8  # the whole range is used
    heavier = build(compose_cfg("sim.mismatch.relative=1.5", *TINY)).plant  # fixed: 2.5 x, positive
    assert float(heavier.m2) == pytest.approx(2.5)


# through the real entry point: exit 2, one line, no traceback, no episode; noise.sigma=[[4]] runs
CLI = [
    (["controller.num_samples=200000000"], "controller.num_samples"),
    (["sim.mismatch.relative=1.5", "sim.mismatch.mode=uniform"], "sim.mismatch.relative"),
    (["sim.initial_state=[nan,0.0,0.0,0.0]"], "sim.initial_state"),
    (["system.u_max=inf"], "system.u_max"),
    (["noise.sigma=[[a]]"], "noise.sigma"),
]


def test_the_entry_point_refuses_in_one_line(tmp_path):
    jobs = [(o, str(tmp_path / f"run{i}")) for i, (o, _) in enumerate(CLI)]
    jobs.append((["noise.sigma=[[4]]", "sim.duration=0.02", "controller.num_samples=8", "recording.enabled=false"],
                 str(tmp_path / "ok")))  # fmt: skip
    results = run_app_calls(jobs, tmp_path, timeout=300)
    for i, ((overrides, key), result) in enumerate(zip(CLI, results)):
        stderr = result["stderr"]
        assert result["code"] == 2, (overrides, result)
        assert stderr.startswith("config error: ") and f"{key}=" in stderr and stderr.count("\n") == 1, stderr
        assert "Traceback" not in stderr and result["seconds"] < 10  # refused before any work
        folder = tmp_path / f"run{i}"  # a refused single run leaves no folder, or one that says config_error
        assert not folder.exists() or json.loads((folder / "metrics.json").read_text())["status"] == "config_error"
        assert not (folder / "episode.npz").exists()
    assert results[-1]["code"] == 0, results[-1]  # [[4]] is 4.0
    assert json.loads((tmp_path / "ok" / "metrics.json").read_text())["status"] == "ok"


# -- the Python API -------------------------------------------------------------------------------
def _cartpole_parts():
    model = CartPole()
    return model, QuadraticState(model, [1.0, 1.0, 1.0, 1.0]), GaussianNoise(1, std=1.0)


def _mppi(**kwargs):
    model, cost, noise = _cartpole_parts()
    args = {"num_samples": 8, "horizon": 5, "noise": noise, **kwargs}
    return MPPI(model, cost, args.pop("noise"), **args)


def _command(x):
    return _mppi().command(x)


def _simulate(x0, **kwargs):
    controller = _mppi()
    plant = kwargs.pop("plant", controller.model)
    return simulate(controller, plant, x0, kwargs.pop("duration", 0.05), **kwargs)


# (what is called, the argument the message names)
API = [
    # systems: parameters and bounds
    (lambda: CartPole(m1=-1.0), "m1="),
    (lambda: CartPole(l=0.0), "l="),
    (lambda: CartPole(m2=nan), "m2="),
    (lambda: Acrobot(l1=-1.0), "l1="),
    (lambda: Pendulum(m=inf), "m="),
    (lambda: CartPole(foo=1.0), "foo"),
    (lambda: CartPole(u_max=-1.0), "u_max="),
    (lambda: CartPole(u_max=inf), "u_max="),
    (lambda: CartPole(u_min=5.0, u_max=1.0), "u_min="),
    (lambda: CartPole().replace(m1=-1.0), "m1="),
    (lambda: CartPole().replace(m3=1.0), "m3"),
    # noise
    (lambda: GaussianNoise(1, std=0.0), "std="),
    (lambda: GaussianNoise(1, std=nan), "std="),
    (lambda: GaussianNoise(2, sigma=torch.tensor([[1.0, 2.0], [2.0, 1.0]])), "sigma="),
    (lambda: GaussianNoise(2, sigma=torch.tensor([[1.0, 0.0], [1.0, 1.0]])), "sigma="),
    (lambda: GaussianNoise(2, sigma=torch.eye(3)), "sigma has shape (3, 3)"),
    (lambda: GaussianNoise(1, std=1.0, rng="mt"), "rng="),
    (lambda: WienerProcess(-1.0, n=2), "nu="),
    # the controller
    (lambda: _mppi(num_samples=0), "num_samples="),
    (lambda: _mppi(num_samples=1.5), "num_samples="),
    (lambda: _mppi(horizon=0), "horizon="),
    (lambda: _mppi(dt=0.0), "dt="),
    (lambda: _mppi(dt=nan), "dt="),
    (lambda: _mppi(lambda_=0.0), "lambda_="),
    (lambda: _mppi(lambda_=-1.0), "lambda_="),
    (lambda: _mppi(interpolation="quintic"), "interpolation="),
    (lambda: _mppi(integrator="midpoint"), "integrator="),
    (lambda: _mppi(temperature="hot"), "temperature="),
    (lambda: _mppi(control_dt=1.0), "control_dt="),
    (lambda: _mppi(substeps=0), "substeps="),
    (lambda: _mppi(noise=GaussianNoise(2, std=1.0)), "nu=2"),  # noise of the wrong size
    (lambda: _mppi(u_min=5.0, u_max=1.0), "u_min="),
    (lambda: _mppi(u_max=inf), "u_max="),
    (lambda: CEM(TwoLinkArm(), swingup_cost(TwoLinkArm()), GaussianNoise(2, factor=torch.ones(2, 1))),
     "noise factor of shape (2, 1) is not accepted with CEM"),  # fewer normals than controls
    # state of the wrong size, dtype or type
    (lambda: _command(torch.zeros(3)), "x has shape (3,)"),
    (lambda: _command(torch.zeros(4, dtype=torch.float64)), "x has dtype torch.float64"),  # model is float32
    (lambda: _command(torch.zeros(4, dtype=torch.int64)), "x has dtype torch.int64"),
    (lambda: _command([0.0, 0.0, 0.0, 0.0]), "x must be a torch.Tensor"),
    # the closed loop
    (lambda: _simulate(torch.tensor([0.0, nan, 0.0, 0.0])), "x0="),
    (lambda: _simulate(torch.tensor([inf, 0.0, 0.0, 0.0])), "x0="),
    (lambda: _simulate(torch.zeros(5)), "x0 has shape (5,)"),
    (lambda: _simulate(torch.zeros(4), plant=Pendulum()), "x0 has shape (4,)"),  # a plant of another size
    (lambda: _simulate(torch.zeros(4), duration=0.0), "duration="),
    (lambda: _simulate(torch.zeros(4), dt=-1.0), "dt="),
    (lambda: _simulate(torch.zeros(4), control_noise_std=-1.0), "control_noise_std="),
    (lambda: _simulate(torch.zeros(4), substeps=0), "substeps="),
    (lambda: mismatched(CartPole(), 1.5, mode="uniform"), "relative="),
    (lambda: mismatched(CartPole(), -0.1), "relative="),
    (lambda: mismatched(CartPole(), 0.1, names=["m3"]), "'m3'"),
    (lambda: mismatched(CartPole(), 0.1, mode="normal"), "mode="),
    # costs, integrators, rollouts, recordings
    (lambda: QuadraticState(CartPole(), [1.0, 2.0]), "weights have shape"),
    (lambda: ControlQuadratic(1, [1.0, 2.0]), "weights have shape"),
    (lambda: swingup_cost(CartPole(), energy=-1.0), "energy="),
    (lambda: swingup_cost(CartPole(), cap=0.0), "cap="),
    (lambda: get_integrator("midpoint"), "integrator="),
    (lambda: rollout(CartPole(), "rk4", torch.zeros(4), torch.zeros(8, 5, 2), _cartpole_parts()[1], 0.05),
     "controls has shape (8, 5, 2)"),
    (lambda: rollout(CartPole(), "rk4", torch.zeros(3), torch.zeros(8, 5, 1), _cartpole_parts()[1], 0.05),
     "x0 has shape (3,)"),
    (lambda: Recorder(CartPole(), "/nonexistent/never.rrd", plan="best"), "plan="),
    (lambda: Recorder(CartPole(), "/nonexistent/never.rrd", send_every=0), "send_every="),
]


@pytest.mark.parametrize("index", range(len(API)))
def test_the_api_refuses(index):
    call, named = API[index]
    with pytest.raises(ValueError) as err:
        call()
    message = str(err.value)
    assert "\n" not in message and named in message, message
    assert any(word in message for word in ("accepted", "required", "must")), message


# what Hydra refuses while composing, through the entry point: one line with the closest valid names, exit 2
COMPOSING = [
    (["controller.num_sample=256"], "config error: controller.num_sample=256 is not accepted: controller (MPPIConfig) "
                                    "has no key 'num_sample'; did you mean controller.num_samples=256?"),
    (["controler=cem"], "config error: controler=cem is not accepted: the config has no key or group 'controler'; "
                        "did you mean controller=cem?"),
    (["controller=cemm"], "config error: controller=cemm is not accepted: controller has no option 'cemm'; did you "
                          "mean controller=cem? (its options: cem, log_mppi, mppi, predictive_sampling, smooth_mppi, "
                          "system_noise_mppi, tsallis_mppi)"),
    (["controller=cem", "controller.num_elite=5"], "did you mean controller.num_elites=5 or"),  # the chosen option's
    (["sim.mismatch.relativ=0.1"], "sim.mismatch (MismatchConfig) has no key 'relativ'; did you mean "
                                   "sim.mismatch.relative=0.1?"),
    (["experiment=acrobot_swingupp"], "did you mean experiment=acrobot_swingup"),  # the closest first
    (["+task=acrobt10"], "config error: +task=acrobt10 is not accepted: task has no option 'acrobt10'; did you mean "
                         "task=acrobot10 or task=acrobot20?"),
    (["system.m3=1"], "system (AcrobotConfig) has no key 'm3'; its keys: name, u_max, u_min, m1, m2,"),  # none close
    (["controller.num_samples=abc"], "config error: controller.num_samples=abc is not accepted: Value 'abc' of type "
                                     "'str' could not be converted to Integer"),
    (["controller.num_samples=[1,"], "config error: controller.num_samples=[1, is not accepted: it does not parse"),
    (["+controller.num_sample=1"], "config error: controller.num_sample=1 is not accepted: MPPIConfig has no key "
                                   "'num_sample'; did you mean controller.num_samples?"),  # added with +: build's
    (["noise.std=-1"], "config error: noise.std=-1.0 is not accepted: it must be a finite number > 0"),  # a scalar
    (["noise=colored", "noise.std=-1"], "config error: noise.std=-1.0 is not accepted: it must be a finite number > 0"),
    (["+task=gates", "controller=smooth_mppi", "tuned=smooth_mppi_gates_optuna"],  # the preset brings its task
     "config error: +task=gates and tuned=smooth_mppi_gates_optuna is not accepted: task is chosen twice, once by a "
     "preset that brings it itself; give the preset alone (without +task=gates)"),
]


@pytest.mark.cli
def test_what_hydra_refuses_is_one_line_with_the_closest_names(tmp_path):
    jobs = [(o, str(tmp_path / f"run{i}")) for i, (o, _) in enumerate(COMPOSING)]
    for (overrides, expected), result in zip(COMPOSING, run_app_calls(jobs, tmp_path, timeout=300)):
        stderr = result["stderr"]
        assert result["code"] == 2 and stderr.count("\n") == 1, (overrides, stderr)
        assert stderr.startswith("config error: ") and expected in stderr, (overrides, stderr)
        assert "HYDRA_FULL_ERROR" not in stderr and "To append" not in stderr and "full_key" not in stderr


@pytest.mark.cli
def test_the_console_script_says_the_same(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "torch_mppi.run", "controler=cem"], capture_output=True, text=True,
                          env=env(), cwd=tmp_path, timeout=120)  # fmt: skip
    assert proc.returncode == 2 and proc.stdout == "" and list(tmp_path.iterdir()) == []
    assert proc.stderr == ("config error: controler=cem is not accepted: the config has no key or group 'controler'; "
                           "did you mean controller=cem?\n")  # fmt: skip
    full = subprocess.run([sys.executable, "-m", "torch_mppi.run", "controler=cem"], capture_output=True, text=True,
                          env={**env(), "HYDRA_FULL_ERROR": "1"}, cwd=tmp_path, timeout=120)  # fmt: skip
    assert full.returncode == 1 and "Traceback" in full.stderr  # asked for: Hydra's own full error, as it was


@pytest.mark.slow
@pytest.mark.cli
def test_a_sweep_ends_with_its_own_note_of_a_refused_job(tmp_path):
    sweep = tmp_path / "sweep"
    proc = subprocess.run([sys.executable, "-m", "torch_mppi.run", "-m", "noise.std=-1,3", *TINY, "threads=1",
                           "recording.enabled=false", f"hydra.sweep.dir={sweep}"], capture_output=True, text=True,
                          env=env(), cwd=tmp_path, timeout=300)  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert "[noise.std=-1] config error: noise.std=-1.0 is not accepted: it must be a finite number > 0" in lines
    assert lines[-1].startswith("sweep: job [noise.std=-1] refused a value (its metrics.json has the error")
    assert "HYDRA_FULL_ERROR" not in proc.stderr and "Traceback" not in proc.stderr
    assert json.loads((sweep / "1" / "metrics.json").read_text())["status"] == "ok"  # the other job ran
