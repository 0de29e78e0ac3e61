"""The initial guess of the crane OCP: a simulation of linear converter ramps."""

from __future__ import annotations

import numpy as np

from ..problem import Setup
from ..simulation import Simulator, SupplyProgram
from ..simulation.programs import linear_ramp
from ..transcription import Guess
from .terminal import settings

#: A ramp over the whole horizon lags: the crane settles seconds after the references do.
_GUESS_RAMP_FRACTION = 0.6


def ramp_guess(setup: Setup, N: int, coords) -> Guess:
    """Initial guess: simulate the linear reference ramps and sample on the OCP grid
    (``coords``: the OCP's coordinates, :meth:`cranectl.model.CraneModel.coordinates`)."""
    problem = setup.problem
    opt = settings(problem)
    T = opt.final_time
    grid = np.linspace(0.0, T, N + 1)
    # A ramp over the whole horizon lags: the crane settles seconds after the references
    # do. Ramping over 60 % of it lets the simulated guess arrive near the end state.
    fraction = 1.0 if opt.kind == "cycle" else _GUESS_RAMP_FRACTION
    f = linear_ramp(problem, setup.f0, grid, fraction * T)
    return simulated_guess(setup, grid, f, coords)


def simulated_guess(setup: Setup, grid: np.ndarray, f: np.ndarray, coords) -> Guess:
    """A guess from simulating references ``f`` (2, N+1) on the OCP ``grid``."""
    problem, model, p, x0 = setup.problem, setup.model, setup.p, setup.x0
    opt = settings(problem)
    N, T = len(grid) - 1, float(grid[-1])
    f = np.clip(f, -opt.limits.frequency_max, opt.limits.frequency_max)
    sim = Simulator(model, grid, "idas", 1e-6, 1e-8)
    try:
        tr = sim.run(x0, p, SupplyProgram.from_samples(grid, f))
        x = np.vstack([tr[name] for name in model.state_names])
        peak = float(np.max(np.abs(tr["M_el1"])))
    except Exception:  # noqa: BLE001 - a guess that cannot be simulated is still a guess
        x = np.repeat(x0[:, None], N + 1, axis=1)
        peak = problem.motors.slew.torque_limit_axis
    rates = np.diff(f, axis=1) / np.diff(grid)
    X = np.vstack([x, f, np.full((1, N + 1), peak)])
    return Guess(x=coords.from_model(X), u=rates, T=T)
