"""The closed loop: a controller, with its model, against the perturbed plant, one control period at a time.

The plant is the true system with the report's perturbations: additive Gaussian noise on the applied control
(eq. 3.1, standard deviation ``control_noise_std``), physical parameters that differ from the controller's
model (:func:`mismatched`), and optional process noise; it is integrated with RK4 at the control period
(``substeps`` finer steps allowed), or stepped by an independent simulator (a plant with a ``step(x, u, dt)``
and the ``system`` it stands for: :class:`torch_mppi.plants.mujoco.MujocoPlant`). A leading batch dimension of
the initial state runs E episodes together.
By default the simulated clock stops while a command is computed; with a ``latency`` it does not: the plant goes
on under the control it holds until the command takes effect (:mod:`torch_mppi.latency`).
"""

from __future__ import annotations

import time
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import torch
from torch import Tensor

from torch_mppi import _checks
from torch_mppi.compiled import CompiledFunction
from torch_mppi.controllers.base import Diagnostics, SamplingController
from torch_mppi.costs import Cost
from torch_mppi.integrators import euler, rk4
from torch_mppi.latency import DelayedLoop, Latency, as_latency
from torch_mppi.noise import WienerProcess
from torch_mppi.systems.base import ControlAffineSystem

Observer = Callable[[int, Tensor, Tensor, Diagnostics, SamplingController], None]


@dataclass
class Episode:
    """Arrays of one closed-loop episode (``...`` is the episode batch shape, ``()`` for one episode).

    ``time (T + 1,)`` s; ``states (..., T + 1, nx)``; ``commands (..., T, nu)`` what the controller sent;
    ``applied (..., T, nu)`` what reached the plant (command + perturbation; with a latency, over the step's last
    plant step: the command then held, perhaps an earlier step's); ``costs (..., T)`` the controller's running cost
    ``q(x_{t+1}, u_t)`` (``u_t`` the command held at the step's end); ``diagnostics``: name -> ``(..., T)``;
    ``compute_time (T,)`` seconds per command, compiling excluded; ``delay (T,)`` seconds from the state each
    command was planned from to the command reaching the plant (0 without a latency; it takes effect at the first
    plant step at or after it); ``dt`` the control period; ``compile_seconds``: seconds spent compiling during the
    episode (the controller's command and the plant's step; 0 when nothing compiled).
    """

    time: Tensor
    states: Tensor
    commands: Tensor
    applied: Tensor
    costs: Tensor
    diagnostics: dict[str, Tensor] = field(default_factory=dict)
    compute_time: Tensor = field(default_factory=lambda: torch.zeros(0))
    delay: Tensor = field(default_factory=lambda: torch.zeros(0, dtype=torch.float64))
    dt: float = 0.01
    kept_plan_count: int = 0
    compile_seconds: float = 0.0
    diverged: bool = False  # the plant's state became non-finite: the episode stopped at that step


class Steps:
    """Per-step tensors of one shape, kept as a few stacked chunks instead of one small tensor per step.

    A long episode's arrays then take the memory of their values (a 0-d tensor object costs about 500 bytes
    beside its 4), and what a step's tensor may hold alive (a view into a command's buffers) is freed.
    """

    def __init__(self, chunk: int = 256) -> None:
        self.chunk, self.chunks, self.pending, self.count = chunk, [], [], 0

    def append(self, value: Tensor) -> None:
        self.pending.append(value.detach())
        self.count += 1
        if len(self.pending) >= self.chunk:
            self.chunks.append(torch.stack(self.pending))
            self.pending = []

    def __len__(self) -> int:
        return self.count

    def stack(self, dim: int = 0, count: int | None = None) -> Tensor:
        """Every step (the first ``count``) stacked along ``dim`` (as ``torch.stack(steps, dim)`` would)."""
        parts = [*self.chunks, torch.stack(self.pending)] if self.pending else self.chunks
        return torch.cat(parts)[:count].movedim(0, dim)


class EpisodeStore:
    """The steps of an episode as :func:`simulate` runs it, readable while it runs (a checkpoint) and after it
    stopped midway (an exception): what becomes the :class:`Episode`, kept once."""

    def __init__(self) -> None:
        self.states, self.commands, self.applied, self.costs = Steps(), Steps(), Steps(), Steps()
        self.times = array("d")  # seconds per command, compiling excluded
        self.delays = array("d")  # seconds from each command's state to its taking effect
        self.diagnostics: dict[str, Steps] = {}

    @property
    def steps(self) -> int:
        """Control steps complete in every array (a step cut short is left out)."""
        lengths = [len(self.commands), len(self.applied), len(self.costs), len(self.times), len(self.delays),
                   len(self.states) - 1]
        return max(0, min(lengths + [len(v) for v in self.diagnostics.values()]))

    def episode(self, dt: float, kept_plan_count: int = 0, compile_seconds: float = 0.0) -> Episode:
        """The :class:`Episode` of the steps so far (at least one)."""
        n = self.steps
        return Episode(
            time=torch.arange(n + 1, dtype=torch.float64) * dt,
            states=self.states.stack(-2, n + 1),
            commands=self.commands.stack(-2, n),
            applied=self.applied.stack(-2, n),
            costs=self.costs.stack(-1, n),
            diagnostics={name: v.stack(-1, n) for name, v in self.diagnostics.items()},
            compute_time=torch.tensor(self.times[:n], dtype=torch.float64),
            delay=torch.tensor(self.delays[:n], dtype=torch.float64),
            dt=dt,
            kept_plan_count=kept_plan_count,
            compile_seconds=compile_seconds,
        )


def mismatched(
    system: ControlAffineSystem,
    relative: float,
    names: Sequence[str] | None = None,
    mode: str = "fixed",
    batch_shape: tuple[int, ...] = (),
    generator: torch.Generator | None = None,
) -> ControlAffineSystem:
    """A plant whose parameters ``names`` (default: every mass) differ from ``system``'s by ``relative``.

    A mass carries the parameters of its ``system.mass_groups`` entry along (a 10% heavier acrobot link also
    has a 10% larger inertia). ``mode="fixed"``: each named parameter is multiplied by ``1 + relative``.
    ``mode="uniform"``: by ``1 + relative * U(-1, 1)``, drawn for each name and each episode of ``batch_shape``;
    there ``relative`` must be in [0, 1), so that every factor is positive.
    """
    _checks.nonnegative("relative", relative)
    _checks.one_of("mode", mode, ("fixed", "uniform"))
    if mode == "uniform" and relative >= 1:  # 1 + relative * U(-1, 1) would reach 0 or below
        raise ValueError(
            f"relative={relative!r} is not accepted with mode='uniform': it must be in [0, 1) (a factor "
            "1 + relative U(-1, 1) <= 0 would make a mass or a length non-positive)"
        )
    names = list(system.mass_groups) if names is None else list(names)
    replaced = {}
    for name in names:
        if name not in system.params:
            raise ValueError(
                f"mismatch parameter {name!r} is not accepted: {type(system).__name__} has {sorted(system.params)}"
            )
        if mode == "fixed":
            factor = torch.full(batch_shape, 1.0 + relative, dtype=system.dtype)
        else:
            u = torch.rand(batch_shape, generator=generator, dtype=system.dtype)
            factor = 1.0 + relative * (2.0 * u - 1.0)
        for member in system.mass_groups.get(name, (name,)):
            replaced[member] = system.params[member] * factor.to(system.device)
    return system.replace(**replaced)


def _plant_step(plant: ControlAffineSystem, cost: Cost, substeps: int, h: float) -> Callable[..., tuple[Tensor, ...]]:
    """``(x, u, u_plant, w) -> (x_next, q(x_next, u), finite)``: RK4 substeps of the plant under ``u_plant``
    (``(..., nu)`` held over the period, or ``(substeps, ..., nu)``, a control per plant step), process noise ``w``
    on the velocities (an empty ``w`` for none); ``finite``: whether every entry of ``x_next`` is finite (0-d; in
    the compiled step, no operation of its own)."""
    integrate = rk4 if plant.discrete_dt is None else euler  # (a discrete model: its own step, checked in simulate)
    return _period(lambda x, u: integrate(plant, x, u, h), plant, cost, substeps)


def _simulator_step(simulator, cost: Cost, substeps: int, h: float) -> Callable[..., tuple[Tensor, ...]]:
    """:func:`_plant_step` of a plant that steps itself (``simulator.step(x, u, h)``, ``substeps`` times a
    period)."""
    return _period(lambda x, u: simulator.step(x, u, h), simulator.system, cost, substeps)


def _period(advance: Callable[[Tensor, Tensor], Tensor], system: ControlAffineSystem, cost: Cost,
            substeps: int) -> Callable[..., tuple[Tensor, ...]]:
    """One control period of ``substeps`` plant steps ``advance(x, u)`` (see :func:`_plant_step`)."""
    # made once: on a GPU a tensor from a list is a copy that waits for the device
    vel = torch.tensor(list(system.velocity_index), dtype=torch.int64, device=system.device)

    def step(x: Tensor, u: Tensor, u_plant: Tensor, w: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        x_next = x
        each = u_plant.ndim > x.ndim  # a control per plant step (a delayed command taking effect mid-period)
        for i in range(substeps):
            x_next = advance(x_next, u_plant[i] if each else u_plant)
        if w.numel():
            x_next = x_next.index_add(-1, vel, w)
        return x_next, cost.running(x_next, u), torch.isfinite(x_next).all()

    return step


_compiled_steps: list[tuple[ControlAffineSystem, Cost, int, float, CompiledFunction]] = []


def _compiled_plant_step(plant: ControlAffineSystem, cost: Cost, substeps: int, h: float) -> CompiledFunction:
    """The plant step of this plant and this cost, compiled (kept for the last few pairs, which it keeps alive).

    Every tensor of the plant and the cost is an input of the step's graph (``numbers=False``), so a plant of
    the same kind and shapes (another mass, another function of the same code) shares the compiled graph
    (:func:`torch_mppi.compile_cache.lookup_or_compile`) and computes with its own values."""
    for kept in _compiled_steps:
        if kept[0] is plant and kept[1] is cost and kept[2:4] == (substeps, h):
            return kept[4]
    found = CompiledFunction(_plant_step(plant, cost, substeps, h), numbers=False)
    _compiled_steps.append((plant, cost, substeps, h, found))
    del _compiled_steps[:-16]
    return found


def simulate(
    controller: SamplingController,
    plant: ControlAffineSystem,
    x0: Tensor,
    duration: float,
    dt: float | None = None,
    control_noise_std: float = 0.0,
    process_noise_std: float = 0.0,
    substeps: int = 1,
    seed: int = 0,
    observers: Sequence[Observer] = (),
    progress: Callable[[int, int], None] | None = None,
    compile: bool | None = None,
    store: EpisodeStore | None = None,
    learner: Callable[[int, Tensor, Tensor, Tensor], None] | None = None,
    latency: float | str | Sequence[float] | Tensor | Latency = 0.0,
    compute_scale: float = 1.0,
) -> Episode:
    """Run one (or a batch of) closed-loop episode(s) of ``duration`` seconds at control period ``dt``.

    Args:
        controller: plans with its own model; ``controller.control_dt`` is the default period.
        plant: the true system; its parameters may carry the episode batch shape. Or a simulator of it: an
            object with ``step(x, u, dt) -> x_next`` and ``system``, the system it simulates (never compiled).
        x0: initial state ``(..., nx)``.
        control_noise_std: std of the Gaussian noise added to every applied control (the report's eq. 3.1).
        process_noise_std: a Wiener process on the velocities, increments ``N(0, std^2 dt)`` per step.
        substeps: RK4 steps of the plant per control period.
        seed: seed of the plant's perturbations (the controller has its own generator).
        observers: called after each step as ``observer(step, x_next, u, diagnostics, controller)``; they
            watch the loop and never steer it (a recorder, a progress bar).
        progress: called as ``progress(step, total)`` after each step.
        compile: compile the plant's step and the episode's cost (:mod:`torch_mppi.compiled`); by default
            when the controller's command is compiled. The plant's tensors are inputs of the compiled
            step, so one compilation serves every plant of the same kind and shapes. Time spent compiling during the
            episode (the command's and the step's) is the episode's ``compile_seconds``, and is left out of
            its ``compute_time``.
        store: where the steps are kept as the episode runs (default: a new one); a caller that gives its own
            can read the steps so far from it, also when the episode raised midway.
        learner: called after each step, before the observers, as ``learner(step, x, u_plant, x_next)``: the one
            party that may change the controller's model between commands (a learning loop that refits its
            network in place, :func:`torch_mppi.learning.learn_and_control`); its time is not the command's.
        latency: the time each command takes to reach the plant (:mod:`torch_mppi.latency`): 0 (the clock stops
            while the controller computes), a fixed delay in seconds (shorter than the episode), ``"measured"``
            (each command's compute time, compiling excluded, times ``compute_scale``; one command is computed
            and discarded before the episode, a warm-up that leaves the episode as it was), or the ``delay`` array of
            an earlier episode of the same length (a replay). Until a command takes effect (at the first plant
            step at or after its delay) the plant holds the control before it; with the controller's
            ``delay_compensation`` the command is planned for its delay. The episode's ``delay`` holds the delays.
        compute_scale: measured delays are the compute times times this (> 0): 4 stands for a computer 4 times
            slower.
    """
    dt = controller.control_dt if dt is None else _checks.positive("dt", dt)
    _checks.positive("duration", duration)
    _checks.nonnegative("control_noise_std", control_noise_std)
    _checks.nonnegative("process_noise_std", process_noise_std)
    _checks.at_least("substeps", substeps, 1)
    simulator = None if isinstance(plant, ControlAffineSystem) else plant
    if simulator is not None:
        plant = simulator.system
    _checks.finite("x0", _checks.last_dim("x0", x0, plant.nx))
    steps = int(round(duration / dt))
    if steps < 1:
        raise ValueError(f"duration={duration} is not accepted: it must be at least one control period dt={dt}")
    lag = as_latency(latency, compute_scale).check(duration, steps)
    if learner is not None and not lag.zero:
        raise ValueError(f"latency={lag} is not accepted with a learner: a step's transition would run under two "
                         "controls")
    if plant.discrete_dt is not None and abs(dt / substeps - plant.discrete_dt) > 1e-9 * plant.discrete_dt:
        raise ValueError(f"dt / substeps = {dt / substeps:g} is not accepted for the plant {plant!r}: a model of one "
                         f"step of {plant.discrete_dt:g} s is stepped at that step")
    for system in (plant, controller.model):  # a user's model: its shape, dtype and finiteness at the start
        system.check_at(x0.to(dtype=system.dtype))
    gen = torch.Generator(device=x0.device).manual_seed(seed)
    controller.reset(tuple(x0.shape[:-1]))
    x = x0.to(dtype=controller.model.dtype)
    store = EpisodeStore() if store is None else store
    store.states.append(x)
    diags = store.diagnostics
    h = dt / substeps
    vel = list(plant.velocity_index)
    wiener = None
    if process_noise_std > 0 and vel:
        wiener = WienerProcess(process_noise_std**2, n=len(vel), dtype=x.dtype, device=x.device)
    if simulator is None:
        plant_step = _plant_step(plant, controller.cost, substeps, h)
    else:
        plant_step = _simulator_step(simulator, controller.cost, substeps, h)
    if compile is None:
        compile = bool(getattr(controller, "compiled", False))
    compiled_step = None
    if compile and simulator is None:  # (a simulator's steps are its own)
        compiled_step = _compiled_plant_step(plant, controller.cost, substeps, h)
    delayed = None
    if not lag.zero:  # (no latency: the loop as it always was)
        initial = x.new_zeros((*x.shape[:-1], controller.model.nu))
        compensate = bool(getattr(controller, "delay_compensation", False))
        delayed = DelayedLoop(lag, controller, dt, substeps, initial, compensate, steps, compile)

    def compiled_so_far() -> float:  # seconds the controller, the plant's step and the prediction spent compiling
        step = compiled_step.compile_seconds if compiled_step is not None else 0.0
        predicting = delayed.compile_seconds if delayed is not None else 0.0
        return float(getattr(controller, "compile_seconds", 0.0)) + step + predicting

    compile_start = compiled_so_far()
    if delayed is not None and lag.mode == "measured":
        delayed.warm_up(x)
    no_noise = x.new_zeros(0)
    on_gpu = x.device.type == "cuda"
    for k in range(steps):
        x_plan, predicting = (x, 0.0) if delayed is None else delayed.plan_from(k, x)
        before = compiled_so_far()
        start = time.perf_counter()
        u, info = controller.command(x_plan)
        if on_gpu:  # a GPU runs the command after it returned: its time is until the device is done with it
            torch.cuda.synchronize(x.device)
            info.wall_time = time.perf_counter() - start
        compiling = compiled_so_far() - before  # inside the command's wall time
        compute = predicting + info.wall_time - compiling
        delay = 0.0 if delayed is None else delayed.send(k, u, compute)
        info.delay = delay
        noise = control_noise_std * torch.randn(u.shape, generator=gen, dtype=u.dtype, device=u.device)
        held, u_plant = u, u + noise
        if delayed is not None:  # the control held at each plant step of this period, perturbed
            held_steps = delayed.controls(k)
            held, u_plant = held_steps[-1], held_steps + noise
        w = no_noise
        if wiener is not None:
            w = wiener.increments(tuple(x.shape[:-1]), dt, gen)
        if compiled_step is not None:
            x_next, cost, finite = compiled_step(x, held, u_plant, w)
        else:
            x_next, cost, finite = plant_step(x, held, u_plant, w)
        if delayed is not None:
            u_plant = u_plant[-1]
        store.costs.append(cost)
        store.commands.append(u)
        store.applied.append(u_plant)
        store.times.append(compute)
        store.delays.append(delay)
        for name, value in info.as_dict().items():
            if name != "wall_time":
                kept = diags.get(name)
                if kept is None:
                    kept = diags[name] = Steps()
                kept.append(torch.as_tensor(value))
        if learner is not None:
            learner(k, x, u_plant, x_next)
        x = x_next
        store.states.append(x)
        for observer in observers:
            observer(k, x, u, info, controller)
        if progress is not None:
            progress(k + 1, steps)
        if not bool(finite):  # the plant diverged: every step up to here is kept
            episode = store.episode(dt, controller.kept_plan_count, compiled_so_far() - compile_start)
            episode.diverged = True
            return episode
    return store.episode(dt, controller.kept_plan_count, compiled_so_far() - compile_start)
