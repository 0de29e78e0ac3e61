"""The simulated crane of a closed loop: true parameters, wind on the load, one sample a step.

Wind enters by virtual work through the load's position: the model's ``f_disturbed``
(:mod:`cranectl.model.wind`). :class:`Plant` advances the crane one sample at a time under
given reference rates, with CasADi's integrator, and records its motion as a
:class:`~.trajectory.Trajectory`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import casadi as ca
import numpy as np

from ..model import CraneModel, Names
from ..model.drives import SlipCompensation
from ..problem import Problem
from ..problem.mpc_schema import Gust, Wind
from .simulator import call_with_arrays, integrated_names, signals_function, supply_of
from .trajectory import Trajectory


def plant_problem(problem: Problem) -> Problem:
    """The problem with the true crane and motors of its ``plant:`` section (if any)."""
    if problem.plant is None:
        return problem

    def merged(section, overrides):
        changes = {k: v for k, v in dataclasses.asdict(overrides).items() if v is not None}
        return dataclasses.replace(section, **changes)

    pl = problem.plant
    motors = dataclasses.replace(
        problem.motors,
        slew=merged(problem.motors.slew, pl.motors.slew),
        hoist=merged(problem.motors.hoist, pl.motors.hoist),
    )
    return problem.replace(crane=merged(problem.crane, pl.crane), motors=motors)


def gust_force(gust: Gust | None, t: np.ndarray) -> np.ndarray:
    r"""The 1-cosine gust :math:`\tfrac{F_p}{2}(1 - \cos 2\pi (t - t_0)/T_g)` on its window."""
    t = np.asarray(t, dtype=float)
    if gust is None:
        return np.zeros_like(t)
    s = (t - gust.start) / gust.duration
    inside = (s >= 0) & (s <= 1)
    return np.where(inside, 0.5 * gust.peak * (1 - np.cos(2 * np.pi * s)), 0.0)


def steady_wind(wind: Wind | None) -> np.ndarray:
    """``d = (F_r, F_t, 0)``: the constant part of the wind, without its gusts [N, N, N m]."""
    if wind is None:
        return np.zeros(3)
    return np.array([wind.radial, wind.tangential, 0.0])


def wind_disturbance(wind: Wind | None) -> Callable[[np.ndarray], np.ndarray]:
    """``t -> d (3, len(t))``: constant wind (:func:`steady_wind`) plus gusts, no column
    torque."""
    steady = steady_wind(wind)

    def d(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.tile(steady[:, None], (1, t.size))
        if wind is not None:
            out[0] += gust_force(wind.gust_radial, t)
            out[1] += gust_force(wind.gust_tangential, t)
        return out

    return d


class Plant:
    """The true crane, advanced one control sample at a time.

    Parameters
    ----------
    model, p
        The true crane's model and parameters (:func:`plant_problem` and ``bind``).
    sample_time
        Control sample time [s]; each :meth:`step` advances by it.
    substeps
        Output steps per sample (the recorded trajectory's resolution).
    disturbance
        ``t -> d (3, n)`` [N, N, N m] (:func:`wind_disturbance`); evaluated at the middle of
        each output step and held over it.
    method, rtol, atol
        The integrator (``"idas"`` or ``"cvodes"``) and its tolerances.
    compensation
        The converters' slip compensation, as in :class:`~.simulator.Simulator`.
    """

    def __init__(
        self,
        model: CraneModel,
        p: np.ndarray,
        sample_time: float,
        substeps: int = 10,
        disturbance: Callable[[np.ndarray], np.ndarray] | None = None,
        method: str = "idas",
        rtol: float = 1e-8,
        atol: float = 1e-10,
        compensation: tuple[SlipCompensation | None, SlipCompensation | None] = (None, None),
    ):
        self.model, self.p = model, np.asarray(p, dtype=float)
        self.sample_time, self.substeps = float(sample_time), int(substeps)
        self.disturbance = disturbance or wind_disturbance(None)
        self.compensated = any(c is not None for c in compensation)
        self.names = names = integrated_names(model, "converter", self.compensated)
        #: The integrator's input: the reference rates, then the disturbance.
        self.inputs = Names((*(f"{n}_dot" for n in model.input_names), *model.disturbance_names))
        X, u = ca.SX.sym("X", len(names)), ca.SX.sym("u", len(self.inputs))
        ps = ca.SX.sym("p", model.n_p)
        x, supply = names.take(X, model.state_names), supply_of(model, names, X)
        rates = self.inputs.take(u, self.inputs.names[: model.nu])
        ode = [
            model.f_disturbed(x, supply, ps, self.inputs.take(u, model.disturbance_names)),
            rates,
        ]
        if self.compensated:  # Δf of each converter follows its slip estimate
            tau = ca.vertsplit(model.drive_torques(x, supply, ps))
            comp = ca.vertsplit(names.take(X, [f"d{n}" for n in model.input_names]))
            ode += [
                0 if c is None else c.rate(dk, tk)
                for c, dk, tk in zip(compensation, comp, tau, strict=True)
            ]
        dt = self.sample_time / self.substeps
        grid = [dt * (k + 1) for k in range(self.substeps)]
        opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 20000}
        dae = {"x": X, "u": u, "p": ps, "ode": ca.vertcat(*ode)}
        self._integrator = ca.integrator("plant", method, dae, 0.0, grid, opts)
        self._signals = signals_function(model, X, ps, "converter", self.compensated)
        self._f_d = model.f_disturbed
        self._times: list[np.ndarray] = []
        self._states: list[np.ndarray] = []

    def reset(self, x0: np.ndarray, f0: np.ndarray, t0: float = 0.0) -> None:
        """Start at state ``x0`` with converter references ``f0`` [Hz] at time ``t0``."""
        X0 = np.concatenate([x0, f0] + ([np.zeros(self.model.nu)] if self.compensated else []))
        self.t = float(t0)
        self.X = X0.astype(float)
        self._times, self._states = [np.array([self.t])], [self.X[:, None].copy()]

    @property
    def state(self) -> np.ndarray:
        """The true state ``(x, f)`` now (:attr:`CraneModel.state_and_inputs`)."""
        head = self.names.names[: len(self.model.state_and_inputs)]
        return np.array(self.names.take(self.X, head))

    def step(self, rate: np.ndarray) -> np.ndarray:
        """Advance one sample with reference rates ``rate`` [Hz/s], (2,) or (2, substeps).

        Returns the true state ``(x, f)`` at the end of the sample.
        """
        rate = np.asarray(rate, dtype=float)
        rates = np.tile(rate[:, None], (1, self.substeps)) if rate.ndim == 1 else rate
        dt = self.sample_time / self.substeps
        mid = self.t + dt * (np.arange(self.substeps) + 0.5)
        u = np.vstack([rates, self.disturbance(mid)])
        (xf,) = call_with_arrays(self._integrator, {"x0": self.X, "p": self.p, "u": u}, ["xf"])
        self._times.append(self.t + dt * (np.arange(self.substeps) + 1))
        self._states.append(xf)
        self.X = xf[:, -1].copy()
        self.t = float(self._times[-1][-1])
        return self.state

    def trajectory(self) -> Trajectory:
        """The recorded motion with every model output (accelerations including the wind)."""
        t = np.concatenate(self._times)
        X = np.hstack(self._states)
        n = t.size
        signals_map = self._signals.map("signals_on_grid", "serial", n, [2], [])
        model = self.model
        (y,) = call_with_arrays(signals_map, [X, np.zeros((model.nu, n)), self.p], [0])
        signals = dict(zip(model.output_names, y, strict=True))
        for name in model.drive_state_names:  # the speed loops' states, by name
            signals[name] = self.names.take(X, name)
        supply = supply_of(model, self.names, X)
        d = self.disturbance(t)
        f_map = self._f_d.map("f_d_on_grid", "serial", n, [2], [])
        x = self.names.take(X, model.state_names)
        (xdot,) = call_with_arrays(f_map, [x, supply, self.p, d], [0])
        rates = model.state(xdot)
        for name in model.state_groups["qd"]:  # the accelerations, with the wind
            signals[name.replace("_dot", "_ddot")] = rates[name]
        refs = [f"{n}_ref" for n in model.input_names]
        signals.update(zip(model.input_names, supply, strict=True))
        signals.update(zip(refs, self.names.take(X, refs), strict=True))
        signals.update(model.disturbances.view(d).dict())
        return Trajectory(t, signals, {}, "plant")
