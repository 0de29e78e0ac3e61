"""The optimum's re-simulation on the full model, and the result a study sees.

Nobody sees the transcription's polynomials or shooting states: the optimal converter
references are fed to the frequency-converter-fed Kloss motors of the *full* model and
integrated with IDAS, continued for a hold phase with the final references held, and every
reported number is computed from that re-simulation by :mod:`cranectl.analysis.metrics`,
whichever model the OCP was solved on.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ..analysis.metrics import compute_metrics
from ..compiled import CompileError
from ..problem import Setup
from ..simulation import SupplyProgram, Trajectory, run_program, simulator_for
from ..transcription import OCPResult
from .statement import CraneOCP, hold_duration


@dataclass(frozen=True)
class OptimalResult:
    """The outcome of :func:`optimize`.

    Attributes
    ----------
    trajectory
        IDAS re-simulation of the optimal references, manoeuvre plus hold.
    metrics
        :func:`cranectl.analysis.metrics.compute_metrics` of ``trajectory``.
    final_time
        Duration of the manoeuvre [s] (the hold starts here).
    solution
        The transcription's result (controls, collocation states, solver statistics).
    deviation
        Per state: max |collocation − re-simulation| over the manoeuvre / range of the state.
    build_time_s, solve_time_s, resimulation_time_s
        Wall times.
    solver, transcription, model
        Names of the solver backend, of the transcription and of the model the OCP was
        solved on (``solver.json``); the trajectory and metrics are the full model's always.
    references
        The optimal converter references on the OCP grid [Hz], (2, N + 1).
    plan
        The OCP's states and references on its grid by name, in model coordinates
        (:meth:`sample`).
    """

    trajectory: Trajectory
    metrics: dict
    final_time: float
    solution: OCPResult
    deviation: dict[str, float]
    build_time_s: float
    solve_time_s: float
    resimulation_time_s: float
    stats: dict = field(default_factory=dict)
    solver: str = "ipopt"
    transcription: str = "collocation"
    references: np.ndarray | None = None
    model: str = "full"
    plan: dict[str, np.ndarray] = field(default_factory=dict)

    def sample(self, name: str) -> np.ndarray:
        """The optimal plan's ``name`` (a model state or ``f1``, ``f2``) on the OCP grid."""
        try:
            return self.plan[name]
        except KeyError:
            raise KeyError(f"{name!r} is not in the plan; known: {sorted(self.plan)}") from None

    def solver_summary(self) -> dict:
        """Content of ``solver.json``."""
        s = self.solution
        return {
            "solver": self.solver,
            "transcription": self.transcription,
            "model": self.model,
            "success": s.success,
            "status": s.status,
            "iterations": s.iterations,
            "cost": s.cost,
            "final_time_s": self.final_time,
            "intervals": s.N,
            "build_time_s": self.build_time_s,
            "solve_time_s": self.solve_time_s,
            "resimulation_time_s": self.resimulation_time_s,
            "max_relative_deviation": max(self.deviation.values()),
            "relative_deviation_per_state": self.deviation,
            **_iterations(s.stats),
            **self.stats,  # e.g. minimum time's rounds, a robust OCP's scenarios
        }


#: Per-iteration records of the Gauss-Newton SQP (:mod:`cranectl.transcription.gauss_newton`).
_SQP_HISTORY = ("merit", "cost", "infeasibility", "stationarity", "step", "alpha", "theta",
                "penalty", "qp_iterations")  # fmt: skip


def _iterations(stats: dict) -> dict:
    """The SQP's iteration history for ``solver.json`` (``sqp_iterations``), if it has one."""
    if "merit" not in stats:
        return {}
    return {"sqp_iterations": {k: list(stats[k]) for k in _SQP_HISTORY if k in stats}}


def resimulated(
    setup: Setup, cocp: CraneOCP, sol: OCPResult, build_time_s: float, **fields
) -> OptimalResult:
    """The OptimalResult of a solved OCP: re-simulated (:func:`resimulate`), measured."""
    start = time.perf_counter()
    tr, T = resimulate(setup, cocp, sol)
    return OptimalResult(
        trajectory=tr,
        metrics=compute_metrics(tr, hold_start=T, manoeuvre_end=T),
        final_time=T,
        solution=sol,
        deviation=_deviation(cocp, sol, tr, T),
        references=cocp.references(sol.x_grid),
        build_time_s=build_time_s,
        solve_time_s=sol.solve_time_s,
        resimulation_time_s=time.perf_counter() - start,
        plan=cocp.plan(sol),
        **fields,
    )


def resimulate(setup: Setup, cocp: CraneOCP, sol: OCPResult) -> tuple[Trajectory, float]:
    """Integrate the optimal references with IDAS, then hold them for the hold phase.

    The integrator is the problem's (``simulation.method``). The output grid refines the
    OCP grid (a whole number of steps per interval, about ``simulation.dt``), so the
    piecewise-linear references are reproduced exactly.
    """
    problem = setup.problem
    T = float(sol.T)
    h = T / sol.N
    substeps = max(1, int(math.ceil(h / problem.simulation.dt - 1e-9)))
    dt = h / substeps
    n_hold = int(math.ceil(hold_duration(problem) / dt))
    n = sol.N * substeps + n_hold
    grid = np.arange(n + 1) * dt
    rates = np.hstack([np.repeat(sol.u, substeps, axis=1), np.zeros((2, n_hold))])
    supply = SupplyProgram(f0=cocp.references(sol.x_grid)[:, 0].copy(), rate=rates)
    # The optimal references are the supply frequencies: no slip compensation on top. The
    # 37 output signals on the grid by compiled code (disk cache): on CasADi's VM they cost
    # ~6x the integration (0.59 s against 0.09 s for a 42 s start-up at 2.5 ms, loaded
    # machine; compiled 0.17 s).
    sim = _simulator(setup, grid)
    tr = run_program(setup, supply, grid, setup.x0, sim)
    return tr, T


#: Simulators by (model, grid, integrator settings), per process: a library worker
#: re-simulates many cranes on the same grid (building one costs 0.3-0.6 s, about a
#: compiled SQP solve). Small: grids differ with the hold, i.e. with the rope length.
_SIMULATORS: OrderedDict = OrderedDict()


def _simulator(setup: Setup, grid: np.ndarray):
    """The re-simulation's integrator on ``grid`` (cached, see :data:`_SIMULATORS`)."""
    s = setup.problem.simulation
    key = (id(setup.model), grid.size, float(grid[1]), float(grid[-1]), s.method, s.rtol, s.atol)
    if key in _SIMULATORS:
        _SIMULATORS.move_to_end(key)
        return _SIMULATORS[key][1]
    try:
        sim = simulator_for(setup, grid, slip_compensation=False, compile_outputs=True)
    except CompileError:  # no C compiler: the virtual machine
        sim = simulator_for(setup, grid, slip_compensation=False)
    _SIMULATORS[key] = (setup.model, sim)  # the model kept: its id stays its own
    while len(_SIMULATORS) > 8:
        _SIMULATORS.popitem(last=False)
    return sim


def _deviation(cocp: CraneOCP, sol: OCPResult, tr: Trajectory, T: float) -> dict[str, float]:
    """Per state: max |collocation − re-simulation| at the NLP's nodes / range over [0, T].

    Compared at the nodes (grid and collocation points), where the NLP has values; between
    them the polynomial cannot follow sub-interval transients such as the rope's 1 ms
    overdamped mode at a slack-rope start, which both solutions pass through correctly.
    """
    t_nodes = np.concatenate([sol.t_grid, sol.t_colloc])
    x_nodes = cocp.named_states(np.hstack([sol.x_grid, sol.x_colloc]))
    keep = tr.t <= T + 1e-9
    out = {}
    for name, nodes in x_nodes.items():
        resim = tr[name][keep]
        span = float(np.ptp(resim))
        at_nodes = np.interp(t_nodes, tr.t[keep], resim)
        err = float(np.max(np.abs(nodes - at_nodes)))
        out[name] = err / span if span > 0 else err
    return out
