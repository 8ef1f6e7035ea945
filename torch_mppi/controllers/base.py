"""The shared machinery of sampling controllers: the plan as knots, sampling, clamping, the rollout, the shift.

A variant implements two methods (after hydrax's design): :meth:`SamplingController.perturb`, which draws
the perturbations of the plan's knots, and :meth:`SamplingController.update`, which turns the rolled-out
costs into a new plan. Everything else (receding horizon, bounds, diagnostics) lives here once.

One command runs in three stages of plain tensor code: :meth:`~SamplingController.sample` (noise, clamping,
the controls laid out ``(T, nu, ..., K)``), :meth:`~SamplingController.advance` (the rollout, on components
whose inner dimension is the sample) and :meth:`~SamplingController.finish` (terminal cost, update, shift).
With ``compile=True`` :mod:`torch_mppi.compiled` compiles each stage, the rollout in chunks of steps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import torch
from torch import Tensor

from torch_mppi import _checks
from torch_mppi.compiled import CommandEngine, k_inside
from torch_mppi.components import Components
from torch_mppi.controllers.gain import path_integral_gain
from torch_mppi.costs import Cost, as_cost
from torch_mppi.inductor import untraced
from torch_mppi.integrators import get_integrator, get_step
from torch_mppi.noise import GaussianNoise
from torch_mppi.rollout import accumulate, finite_or_inf, rollout, rollout_of
from torch_mppi.systems.base import ControlAffineSystem


@dataclass
class Diagnostics:
    """What one command did; every entry has the batch shape of the state (``()`` for one episode).

    ``ess``: effective sample size ``1 / sum w_k^2``; ``free_energy``: ``-lambda log mean_k exp(-S_k/lambda)``;
    ``min_cost``, ``mean_cost``: over the finite samples; ``clamped``: share of sampled knot values that hit a
    bound; ``temperature``: the lambda used; ``nonfinite``: samples with a non-finite rollout; ``kept_plan``:
    1 where every sample was non-finite and the previous plan was kept; ``wall_time``: seconds (a float).
    """

    ess: Tensor
    free_energy: Tensor
    min_cost: Tensor
    mean_cost: Tensor
    clamped: Tensor
    temperature: Tensor
    nonfinite: Tensor
    kept_plan: Tensor
    wall_time: float = 0.0

    def as_dict(self) -> dict[str, Tensor | float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class Samples:
    """One command's samples: ``knots (..., K, N, nu)`` (clamped), ``eps`` = knots - plan, and the rollout.

    ``cost (..., K)``: the state part of S; ``states (..., K, T + 1, nx)`` when kept; ``clamped (...)``: share of
    sampled knot values that hit a bound. ``eps`` is computed from ``knots`` and ``plan`` when first asked for.
    """

    def __init__(
        self,
        knots: Tensor,
        cost: Tensor,
        states: Tensor | None,
        clamped: Tensor,
        plan: Tensor | None = None,
        eps: Tensor | None = None,
    ) -> None:
        if eps is None and plan is None:
            raise ValueError("Samples needs the plan or eps")
        self.knots, self.cost, self.states, self.clamped, self.plan, self._eps = knots, cost, states, clamped, plan, eps

    @property
    def eps(self) -> Tensor:
        """``knots - plan``, ``(..., K, N, nu)``."""
        if self._eps is None:
            self._eps = self.knots - self.plan.unsqueeze(-3)
        return self._eps


class SamplingController:
    """Receding-horizon sampling control over a plan of ``horizon`` knots spaced ``dt`` apart.

    Args:
        model: the controller's model of the system.
        cost: running and terminal cost.
        noise: the distribution of the knot perturbations, ``N(0, Sigma)``.
        num_samples: K, rollouts per command.
        horizon: N, knots in the plan (the horizon spans ``horizon * dt`` seconds).
        dt: planning step, the time between knots (s).
        control_dt: the time between commands (s); the plan is shifted by this much after each command.
            Defaults to ``dt``; may be shorter (knots coarser than the control period).
        substeps: model integration steps per knot.
        interpolation: ``"hold"`` (knots held) or ``"linear"`` (interpolated between knots).
        integrator: ``"euler"`` (Algorithm 1), ``"semi_implicit_euler"`` or ``"rk4"``.
        u_min, u_max: control bounds (default: the model's); sampled controls are clamped to them.
        u_init: value given to knots that enter the horizon at its end.
        keep_nominal, keep_zero: make sample 0 the current plan and sample 1 the zero control.
        keep_states: keep the sampled state trajectories (for recording) in :attr:`last_samples`.
        noise_channel: ``"control"`` (the perturbation is added to the controls, ``B = G``) or ``"system"``
            (the noise ``z ~ N(0, Sigma)``, ``(nw,)`` per knot, enters the state through ``B(x) z sqrt(dt)``
            with ``B`` evaluated at the current state, and the plan moves by ``H^-1 calG sum_k w_k z_k / sqrt(dt)``,
            eq. 2.16-2.17; needs ``substeps=1``; ``keep_zero`` does not apply).
        seed: seed of the controller's own ``torch.Generator``.
        compile: run the command compiled by TorchInductor (:mod:`torch_mppi.compiled`): the same numbers as
            the eager command, much faster for many samples. Where compiling fails, a warning is given once
            and the command runs eagerly. Time spent compiling is in :attr:`compile_seconds`.
        compile_chunk: model steps per compiled piece of the rollout (default: chosen from the integrator).
    """

    #: attributes :meth:`update` sets for recording (e.g. the weights); a compiled command returns them from its
    #: last graph and sets them after each command, as the eager update does
    kept_by_update: tuple[str, ...] = ()

    def __init__(
        self,
        model: ControlAffineSystem,
        cost: Cost,
        noise: GaussianNoise,
        num_samples: int = 1024,
        horizon: int = 10,
        dt: float = 0.05,
        control_dt: float | None = None,
        substeps: int = 1,
        interpolation: str = "hold",
        integrator: str = "rk4",
        u_min: Tensor | float | None = None,
        u_max: Tensor | float | None = None,
        u_init: float = 0.0,
        keep_nominal: bool = True,
        keep_zero: bool = True,
        keep_states: bool = False,
        noise_channel: str = "control",
        seed: int = 0,
        compile: bool = False,
        compile_chunk: int | None = None,
    ) -> None:
        self.num_samples = _checks.at_least("num_samples", num_samples, 1)
        self.horizon = _checks.at_least("horizon", horizon, 1)
        self.dt = _checks.positive("dt", dt)
        self.control_dt = _checks.positive("control_dt", self.dt if control_dt is None else control_dt)
        if self.control_dt > self.horizon * self.dt:
            raise ValueError(
                f"control_dt={self.control_dt} is not accepted: it must be <= horizon * dt = {self.horizon * self.dt}"
            )
        self.substeps = _checks.at_least("substeps", substeps, 1)
        self.interpolation = _checks.one_of("interpolation", interpolation, ("hold", "linear"))
        self.integrator = get_integrator(integrator)
        self.integrator_name, self.step_of = integrator, get_step(integrator)
        self.noise_channel = _checks.one_of("noise_channel", noise_channel, ("control", "system"))
        nw = model.B(model.hanging()).shape[-1] if noise_channel == "system" else model.nu
        if noise.nu != nw:
            what = "the columns of the model's B(x)" if noise_channel == "system" else "the model's nu"
            raise ValueError(f"noise has nu={noise.nu}: {what}, {nw}, is required")
        if noise_channel == "system" and substeps != 1:
            raise ValueError(f"substeps={substeps} is not accepted with noise_channel='system': it must be 1")
        self.model, self.cost = model, as_cost(cost)
        self.noise = noise.to(device=model.device, dtype=model.dtype)

        def as_t(v, default):
            return default if v is None else torch.as_tensor(v, dtype=model.dtype, device=model.device).expand(model.nu)

        self.u_min, self.u_max = as_t(u_min, model.u_min), as_t(u_max, model.u_max)
        _checks.bounds("u_min", self.u_min, "u_max", self.u_max)
        self.u_init = float(u_init)
        self.keep_nominal, self.keep_zero, self.keep_states = keep_nominal, keep_zero, keep_states
        self.generator = torch.Generator(device=model.device).manual_seed(seed)
        self.step_dt = self.dt / self.substeps
        self.knot_to_step = self._interpolation_matrix()  # (N * substeps, N)
        self.shift_matrix = self._shift_matrix()  # (N, N + 1)
        self.plan: Tensor | None = None
        self.last_samples: Samples | None = None
        self.kept_plan_count = 0
        if compile_chunk is not None:
            _checks.at_least("compile_chunk", compile_chunk, 1)
        self.engine = CommandEngine(self, compile=bool(compile), chunk=compile_chunk)

    @property
    def compile_seconds(self) -> float:
        """Seconds spent compiling the command so far (0 when running eagerly)."""
        return self.engine.compile_seconds

    @property
    def compiled(self) -> bool:
        """Whether commands run compiled (``compile=True`` and compiling succeeded)."""
        return self.engine.active

    # -- the plan ---------------------------------------------------------------------------------
    def _interpolation_matrix(self) -> Tensor:
        n, s = self.horizon, self.substeps
        idx = torch.arange(n * s, dtype=torch.float64) / s  # time of each model step in knots
        W = torch.zeros(n * s, n, dtype=torch.float64)
        lo = idx.floor().long()
        if self.interpolation == "hold":
            W[torch.arange(n * s), lo] = 1.0
        else:
            frac = idx - lo
            hi = (lo + 1).clamp(max=n - 1)
            W[torch.arange(n * s), lo] += 1.0 - frac
            W[torch.arange(n * s), hi] += frac
        return W.to(dtype=self.model.dtype, device=self.model.device)

    def _shift_matrix(self) -> Tensor:
        """Linear resampling of the knots at ``i + control_dt / dt``; index ``N`` stands for ``u_init``."""
        n = self.horizon
        pos = torch.arange(n, dtype=torch.float64) + self.control_dt / self.dt
        lo = pos.floor().long().clamp(max=n)
        frac = pos - lo
        hi = (lo + 1).clamp(max=n)
        M = torch.zeros(n, n + 1, dtype=torch.float64)
        M[torch.arange(n), lo] += 1.0 - frac
        M[torch.arange(n), hi] += frac
        return M.to(dtype=self.model.dtype, device=self.model.device)

    def reset(self, batch_shape: tuple[int, ...] = (), plan: Tensor | None = None) -> None:
        """Start a new episode: the plan becomes ``plan`` or ``u_init`` everywhere, shape ``(*batch, N, nu)``."""
        shape = (*batch_shape, self.horizon, self.model.nu)
        if plan is None:
            plan = torch.full(shape, self.u_init, dtype=self.model.dtype, device=self.model.device)
        self.plan = torch.clamp(plan.expand(shape).clone(), self.u_min, self.u_max)
        self.kept_plan_count = 0

    def shifted(self, plan: Tensor) -> Tensor:
        """``plan`` advanced by ``control_dt`` (the warm start of the next command)."""
        tail = torch.full_like(plan[..., :1, :], self.u_init)
        return torch.einsum("nm,...mu->...nu", self.shift_matrix, torch.cat((plan, tail), dim=-2))

    def shift(self) -> None:
        """Advance the plan by ``control_dt``."""
        assert self.plan is not None
        self.plan = self.shifted(self.plan)

    def knots_to_controls(self, knots: Tensor) -> Tensor:
        """Controls at every model step, ``(..., N, nu)`` -> ``(..., N * substeps, nu)``."""
        if self.substeps == 1 and self.interpolation == "hold":
            return knots
        return torch.einsum("tn,...nu->...tu", self.knot_to_step, knots)

    # -- one command ------------------------------------------------------------------------------
    def noise_shape(self, plan: Tensor) -> tuple[int, ...]:
        """The shape in which one command's perturbations are drawn, before the control dimension (here
        ``(..., K, N)``; MPPI draws ``(N, ..., K)``, so that the sample index is innermost in memory)."""
        return (*plan.shape[:-2], self.num_samples, self.horizon)

    def draw(self, plan: Tensor) -> Tensor:
        """What one command takes from the controller's generator, drawn eagerly (never compiled)."""
        return self.noise.draw(self.noise_shape(plan), self.generator)

    def perturb(self, plan: Tensor, drawn: Tensor | None = None) -> Tensor:
        """Perturbations of the knots, ``(..., K, N, nu)``, before clamping, from :meth:`draw`'s ``drawn``."""
        raise NotImplementedError

    def update(self, plan: Tensor, samples: Samples) -> tuple[Tensor, dict[str, Tensor]]:
        """The new plan from the samples, and this variant's diagnostics."""
        raise NotImplementedError

    def sample(self, plan: Tensor, drawn: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Stage 1: perturb and clamp the knots, laid out with the sample innermost.

        Returns ``knots_t (N, nu, ..., K)`` (clamped; :func:`k_outside` gives the ``(..., K, N, nu)`` view), the
        clamped share ``(...)`` and the controls at every model step ``(T, nu, ..., K)`` (``knots_t`` itself when
        the knots are the controls). Computing in this layout keeps a compiled command from transposing the
        ``K x N`` knots (the perturbations of MPPI are drawn ``(N, ..., K)`` already)."""
        eps_t = k_inside(self.perturb(plan, drawn))  # (N, nu, ..., K), a view
        plan_t = k_inside(plan.unsqueeze(-3))  # (N, nu, ..., 1)
        if self.keep_nominal or self.keep_zero:
            # sample 0 the plan, sample 1 zero: plan * a_k + eps * b_k (an index test inside compiled code costs
            # more than reading a and b)
            a, b = self._sample_coefficients()
            wanted = plan_t * a + eps_t * b
        else:
            wanted = plan_t + eps_t
        shape = (1, self.model.nu) + (1,) * (wanted.ndim - 2)
        knots_t = torch.clamp(wanted, self.u_min.reshape(shape), self.u_max.reshape(shape)).contiguous()
        clamped = (knots_t != wanted).to(knots_t.dtype).mean(dim=(0, 1, -1))
        if self.substeps == 1 and self.interpolation == "hold":
            return knots_t, clamped, knots_t
        return knots_t, clamped, torch.einsum("tn,n...->t...", self.knot_to_step, knots_t).contiguous()

    def _sample_coefficients(self) -> tuple[Tensor, Tensor]:
        """``(a, b)``, each ``(K,)``: the plan's and the perturbation's share of each sample (1 and 1, except
        sample 0 with ``keep_nominal``: 1 and 0, and sample 1 with ``keep_zero``: 0 and 0)."""
        key = (self.num_samples, self.keep_nominal, self.keep_zero, self.model.dtype, self.model.device)
        if getattr(self, "_coefficients_key", None) != key:
            with untraced():  # constants of a traced graph, not operations in it
                a = torch.ones(self.num_samples, dtype=self.model.dtype, device=self.model.device)
                b = a.clone()
                if self.keep_nominal:
                    b[0] = 0.0
                if self.keep_zero and self.num_samples > 1:
                    a[1], b[1] = 0.0, 0.0
            self._coefficients_key, self._coefficients = key, (a, b)
        return self._coefficients

    def start(self, x: Tensor) -> Components:
        """The rollouts' initial state: ``x (..., nx)`` as components of shape ``(..., K)``."""
        return Components(c.unsqueeze(-1).expand(*x.shape[:-1], self.num_samples) for c in x.unbind(-1))

    def advance(
        self, x: Components, total: Tensor, controls: Tensor, states: list[Components] | None = None
    ) -> tuple[Components, Tensor]:
        """Stage 2: the rollout through ``controls (T', nu, ..., K)``, adding the running cost to ``total``."""
        return rollout_of(self.model, self.step_of, x, controls, self.cost, self.step_dt, total, states)

    def finish(
        self, x: Components, total: Tensor, plan: Tensor, knots: Tensor, clamped: Tensor
    ) -> tuple[Tensor, Tensor, Tensor, dict[str, Tensor]]:
        """Stage 3: terminal cost, update, bounds and shift. Returns the costs ``(..., K)``, the next plan
        (shifted), the control to apply ``(..., nu)`` and the variant's diagnostics."""
        cost = finite_or_inf(accumulate(total, self.cost.terminal_of(x), 1.0))
        samples = Samples(knots=knots, cost=cost, states=None, clamped=clamped, plan=plan)
        new_plan, info = self.update(plan, samples)
        new_plan = torch.clamp(new_plan, self.u_min, self.u_max)
        return cost, self.shifted(new_plan), new_plan[..., 0, :], info

    def compile_key(self) -> tuple:
        """What the compiled stages depend on besides shapes: they are rebuilt when any of it changes."""
        return (
            self.model, self.model.params, self.cost, self.noise, self.num_samples, self.horizon, self.dt,
            self.control_dt, self.substeps, self.interpolation, self.integrator_name, self.u_min, self.u_max,
            self.u_init, self.keep_nominal, self.keep_zero, self.keep_states,
        )

    def _sample_system_noise(self, x: Tensor) -> Samples:
        """Noise through ``B(x)``: every sample follows the plan, driven by its own ``B z sqrt(dt)``.

        ``eps`` is returned as the control-space step ``H^-1 calG z / sqrt(dt)``, so the variant's update
        ``sum_k w_k eps_k`` is eq. 2.16.
        """
        z = self.perturb(self.plan)  # (..., K, N, nw)
        if self.keep_nominal:
            z[..., 0, :, :] = 0.0
        Bx = self.model.B(x)  # (..., nx, nw)
        root_dt = self.dt**0.5
        state_noise = root_dt * torch.einsum("...xw,...knw->...knx", Bx, z)
        gain = path_integral_gain(self.model.G(x), Bx)  # (..., nu, nw)
        eps = torch.einsum("...uw,...knw->...knu", gain, z) / root_dt
        knots = self.plan.unsqueeze(-3).expand(eps.shape)
        result = rollout(
            self.model, self.integrator_name, x, knots, self.cost, self.step_dt, self.keep_states, state_noise
        )
        clamped = torch.zeros(x.shape[:-1], dtype=x.dtype, device=x.device)
        return Samples(knots=knots, eps=eps, cost=result.cost, states=result.states, clamped=clamped)

    def _command_system_noise(self, x: Tensor) -> tuple[Tensor, dict[str, Tensor], Samples]:
        """One eager command with ``noise_channel="system"``: sample, update, bound and shift the plan."""
        samples = self._sample_system_noise(x)
        new_plan, info = self.update(self.plan, samples)
        new_plan = torch.clamp(new_plan, self.u_min, self.u_max)
        self.plan = self.shifted(new_plan)
        return new_plan[..., 0, :], info, samples

    def command(self, x: Tensor) -> tuple[Tensor, Diagnostics]:
        """The control to apply now, ``(..., nu)``, for the state ``x (..., nx)``, and its diagnostics.

        Samples, rolls out, updates the plan, takes its first value and shifts the plan by ``control_dt``.
        """
        start = time.perf_counter()
        _checks.last_dim("x", x, self.model.nx)
        if x.dtype != self.model.dtype:
            raise ValueError(f"x has dtype {x.dtype}: the model's dtype {self.model.dtype} is required")
        if self.plan is None or self.plan.shape[:-2] != x.shape[:-1]:
            self.reset(tuple(x.shape[:-1]))
        if self.noise_channel == "system":  # eager: B(x) and the gain of eq. 2.16-2.17 at the current state
            with torch.no_grad():
                u, info, samples = self._command_system_noise(x)
            self.kept_plan_count += int(info["kept_plan"].sum())
            self.last_samples = samples
            return u, Diagnostics(clamped=samples.clamped, wall_time=time.perf_counter() - start, **info)
        with torch.no_grad():
            run = self.engine.run(x, self.plan, self.draw(self.plan))
        self.kept_plan_count += int(run.info["kept_plan"].sum())
        self.last_samples = Samples(run.knots, run.cost, run.states, run.clamped, plan=self.plan)
        self.plan = run.plan
        return run.u, Diagnostics(clamped=run.clamped, wall_time=time.perf_counter() - start, **run.info)
