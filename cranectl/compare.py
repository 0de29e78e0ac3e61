"""``cranectl compare``: direct-on-line, linear converter ramp and optimal, side by side.

All three start from the same state and are simulated by the same IDAS simulator on the
same grid over the manoeuvre plus the same hold phase; every number comes from
:func:`cranectl.metrics.compute_metrics` on those trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ProblemError
from .metrics import compute_metrics
from .model import build_model
from .ocp import reference_profile
from .optimal import OptimalResult, Optimizer
from .problem import Problem
from .simulate import Simulator, SupplyProgram
from .trajectory import Trajectory

DOL, RAMP, OPTIMAL = "direct-on-line", "linear ramp", "optimal"
STRATEGIES = (DOL, RAMP, OPTIMAL)

#: Rows of the comparison table, in order.
TABLE_METRICS = (
    "peak_sway_rad",
    "residual_sway_rad",
    "calm_time_s",
    "peak_elastic_torque_slew_Nm",
    "steady_elastic_torque_slew_Nm",
    "dynamic_factor_slew",
    "peak_drive_torque_slew_Nm",
    "peak_elastic_torque_hoist_Nm",
    "peak_power_slew_W",
    "energy_slew_J",
    "energy_hoist_J",
    "final_time_s",
)


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    trajectories
        Strategy -> re-simulated trajectory (manoeuvre and hold).
    metrics
        Strategy -> metrics.
    final_time
        Duration of the optimal manoeuvre, which the ramp also takes [s].
    optimal
        The optimiser's result (solver statistics).
    """

    trajectories: dict[str, Trajectory]
    metrics: dict[str, dict]
    final_time: float
    optimal: OptimalResult

    def table(self) -> dict[str, dict[str, float | None]]:
        """Metric -> strategy -> value (what ``comparison.json`` holds)."""
        return {m: {s: self.metrics[s][m] for s in STRATEGIES} for m in TABLE_METRICS}


def strategy_programs(
    problem: Problem, X_init: np.ndarray, grid: np.ndarray, T: float
) -> dict[str, SupplyProgram]:
    """Converter references of the two non-optimal strategies on ``grid``.

    Direct-on-line: the references jump to their final values at t = 0 (start-up: the motors
    are switched onto the mains, the paper's baseline; braking: onto 0 Hz). Linear ramp: a
    straight line from the initial to the final references over the optimal manoeuvre's
    duration ``T``, then held.
    """
    ramp = reference_profile(problem, X_init, grid, T)
    dol = SupplyProgram(ramp[:, -1].copy(), np.zeros((2, len(grid) - 1)))
    return {DOL: dol, RAMP: SupplyProgram.from_samples(grid, ramp)}


def compare(problem: Problem, verbose: bool = False, compile: bool = False) -> Comparison:
    """Solve the problem's OCP and simulate the three strategies on one grid.

    ``verbose`` shows IPOPT's progress; ``compile`` compiles the NLP's interval functions (see
    :class:`cranectl.optimal.Optimizer`).

    Raises
    ------
    ProblemError
        If the problem has no ``optimal`` section or is a rest-to-rest cycle (for which a
        direct-on-line switch or a single ramp is no strategy at all).
    OCPError, IntegrationError
        From the optimiser or the simulator.
    """
    if problem.optimal is None:
        raise ProblemError("optimal", "missing: compare needs the optimal control problem")
    if problem.optimal.kind == "cycle":
        raise ProblemError(
            "optimal.kind",
            "is 'cycle'; compare covers 'startup' and 'braking' (a rest-to-rest cycle has no "
            "direct-on-line or single-ramp counterpart): use cranectl optimize",
        )
    optimizer = Optimizer(problem, verbose=verbose, compile=compile)
    opt = optimizer.solve()
    tr_opt = opt.trajectory
    T = opt.final_time
    grid = tr_opt.t
    X_init = optimizer.crane_ocp.X_init
    model = build_model(problem.model)
    p = optimizer.crane_ocp.parameters[: len(model.parameter_names)]
    s = problem.simulation
    sim = Simulator(model, grid, "idas", s.rtol, s.atol)
    trajectories = {
        name: sim.run(X_init[:12], p, program)
        for name, program in strategy_programs(problem, X_init, grid, T).items()
    }
    trajectories[OPTIMAL] = tr_opt
    metrics = {
        DOL: compute_metrics(trajectories[DOL], hold_start=T),
        RAMP: compute_metrics(trajectories[RAMP], hold_start=T, manoeuvre_end=T),
        OPTIMAL: opt.metrics,
    }
    return Comparison(trajectories, metrics, T, opt)
