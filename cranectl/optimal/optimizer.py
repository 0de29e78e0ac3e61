"""``cranectl optimize``: solve the crane OCP, then re-simulate its commands.

Nobody sees the collocation polynomials: the optimal converter references are fed to the
frequency-converter-fed Kloss motors and integrated with IDAS, continued for a hold phase
with the final references held, and every reported number is computed from that
re-simulation by :mod:`cranectl.analysis.metrics`.
"""

from __future__ import annotations

import io
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from ..analysis.metrics import compute_metrics
from ..compiled import CompileError
from ..errors import OCPError, ProblemError
from ..model import STATES
from ..problem import Problem, bind
from ..simulation import SupplyProgram, Trajectory, run_program, simulator_for
from ..simulation.trajectory import breakpoint_csv
from ..transcription import MultipleShooting, OCPResult, Transcription
from ..transcription.shooting import RK4_REAL_LIMIT, rk4_step_ratio
from . import parameters
from .statement import CraneOCP, build_crane_ocp, hold_duration

#: Warm starts for another crane (load mass, rope length): the change moves the active
#: constraints (the peak torque most), so IPOPT must not start at its final barrier value.
#: Measured with ``python -m benchmarks.robustness --warm --N 100 [--warm-option ...]``
#: (from the paper's start-up to m = 2500 / u0 = 22 / m = 1500): 15 / 18 / 16 iterations
#: with these settings, 19 / 20 / 16 with 1e-3, 15 / 25 / 14 with 1e-6, against 21 / 22 / 19
#: cold. Adding mu_strategy adaptive gave 13 / 17 / 12, but over N = 25, 50, 200 it was
#: no faster (14.2 against 13.6 s of IPOPT for the nine re-solves).
CRANE_WARM_START = {
    "mu_init": 1e-4,
    "warm_start_bound_push": 1e-4,
    "warm_start_bound_frac": 1e-4,
    "warm_start_slack_bound_push": 1e-4,
    "warm_start_slack_bound_frac": 1e-4,
    "warm_start_mult_bound_push": 1e-4,
}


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
    solver, transcription
        Names of the solver backend and of the transcription (``solver.json``).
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

    def solver_summary(self) -> dict:
        """Content of ``solver.json``."""
        s = self.solution
        return {
            "solver": self.solver,
            "transcription": self.transcription,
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
            **self.stats,  # e.g. minimum time's rounds, a robust OCP's scenarios
        }


class Optimizer:
    """The transcription of one problem's OCP, built once, solved for many parameter sets.

    Parameters
    ----------
    problem
        A problem with an ``optimal:`` section.
    verbose
        Show IPOPT's progress (iteration, objective, infeasibility).
    threads
        Threads that evaluate the collocation intervals' derivatives (``Function.map``
        with ``"thread"``); default: the CPUs this process may use, at most 2. Measured
        at N = 100 on 2 cores (``python -m benchmarks.profile_ocp 100 --threads 1``, and
        without ``--threads``): Hessian 70 → 39 ms, Jacobian 28 → 19 ms a call.
    compile
        Compile the interval Function and its derivatives to C, cached on disk
        (:mod:`cranectl.compiled`): the first build for a model and grid compiles
        (~30 s), later builds load the library (``python -m benchmarks.profile_ocp 100
        --compile``: Hessian 4 ms, Jacobian 2 ms a call).

    Raises
    ------
    ProblemError
        With ``compile``, if no C compiler is found or it fails (key ``--compile``).
    """

    def __init__(
        self,
        problem: Problem,
        verbose: bool = True,
        threads: int | None = None,
        compile: bool = False,
    ):
        start = time.perf_counter()
        self.problem = problem
        self.crane_ocp: CraneOCP = build_crane_ocp(problem)
        opt = self.crane_ocp.settings
        ipopt = opt.solver == "ipopt"
        options = {"max_iter": 1000, "tol": 1e-8, **opt.ipopt} if ipopt else opt.solver_options
        method = self.crane_ocp.method
        if opt.transcription == "multiple_shooting":
            method = MultipleShooting(N=method.N, substeps=int(opt.shooting_substeps))
            _check_rk4_steps(self.crane_ocp, method, opt.final_time)
        try:
            self.transcription = Transcription(
                self.crane_ocp.ocp,
                method,
                options,
                verbose=verbose,
                warm_start_options=CRANE_WARM_START if ipopt else None,
                parallel=threads if threads is not None else _default_threads(),
                compile=compile,
                solver=opt.solver,
            )
        except CompileError as exc:
            raise ProblemError("--compile", str(exc)) from None
        self.build_time_s = time.perf_counter() - start

    def solve(
        self, problem: Problem | None = None, warm_start: OCPResult | WarmStart | None = None
    ) -> OptimalResult:
        """Solve (for ``problem``'s parameters, default the one built for) and re-simulate.

        A different ``problem`` must have the same structure (model options, OCP settings);
        only its numbers enter, as NLP parameters.

        Raises
        ------
        OCPError
            If IPOPT fails; the message lists the violated constraints and by how much.
        """
        problem = problem or self.problem
        cocp = self.crane_ocp if problem is self.problem else build_crane_ocp(problem)
        if isinstance(warm_start, WarmStart):
            warm_start.check(self.transcription)
        sol = self.transcription.solve(
            p=cocp.parameters, guess=None if warm_start else cocp.guess, warm_start=warm_start
        )
        if not sol.success:
            raise OCPError(_failure_message(cocp, sol))
        return resimulated(
            problem, cocp, sol, self.build_time_s,
            solver=self.transcription.backend.name,
            transcription=self.transcription.method.name,
        )  # fmt: skip

    def rti_step(
        self, previous: OCPResult, state: np.ndarray | None = None, shift: bool = True
    ) -> OCPResult:
        """One real-time iteration from ``previous`` (``optimal.solver: sqp``), no re-simulation.

        ``state``: the measured initial state with the converter references (model
        coordinates, 14 values) that replaces ``X_init`` in the OCP parameters; ``shift``
        moves the previous plan one interval earlier (receding horizon). The caller judges
        the iterate (:attr:`OCPResult.violations`); see
        :meth:`cranectl.transcription.Transcription.rti_step`.
        """
        P = np.array(self.crane_ocp.parameters, dtype=float)
        if state is not None:
            P[parameters._SLICES["X_init"]] = np.asarray(state, dtype=float).ravel()
        try:
            return self.transcription.rti_step(P, previous, shift=shift)
        except ValueError as exc:
            raise ProblemError("optimal.solver", str(exc)) from None


def _check_rk4_steps(cocp: CraneOCP, method: MultipleShooting, T: float) -> None:
    """Refuse RK4 substeps beyond the stability limit of the stiffest mode at the start.

    The paper's crane has a decaying mode of |λ| ≈ 1214 1/s (rope-stretch coordinates),
    so RK4 needs steps below 2.3 ms: ~88 substeps per interval at N = 100, T = 20 s.
    """
    x, u = np.asarray(cocp.guess.x)[:, 0], np.zeros(2)
    ratio = rk4_step_ratio(cocp.ocp, x, u, cocp.parameters, T / method.N / method.substeps)
    if ratio > RK4_REAL_LIMIT:
        need = int(math.ceil(method.substeps * ratio / RK4_REAL_LIMIT))
        raise ProblemError(
            "optimal.shooting_substeps",
            f"is {method.substeps}: RK4 steps of {1e3 * T / method.N / method.substeps:.3g} ms "
            f"are unstable for the stiffest mode of the crane (|lambda| delta = {ratio:.3g} > "
            f"{RK4_REAL_LIMIT}); it needs >= {need} substeps per interval, or collocation",
        )


def _default_threads() -> int:
    """The CPUs this process may use, at most 2 (more do not pay at these sizes)."""
    usable = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    return min(2, len(usable) if usable else os.cpu_count() or 1)


@dataclass(frozen=True)
class WarmStart:
    """An earlier solution's primal and dual point (``solution.npz``), to warm-start IPOPT.

    ``layout`` is the fingerprint of the variable layout it was solved on
    (:attr:`cranectl.transcription.Layout.fingerprint`): a point from another layout
    (grid, degree, scheme, scaling, a free final time) is refused, not scrambled.
    """

    w: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    layout: str
    source: str = "the earlier solution"

    @staticmethod
    def from_result(sol: OCPResult, transcription: Transcription) -> WarmStart:
        return WarmStart(
            np.asarray(sol.w),
            np.asarray(sol.lam_x),
            np.asarray(sol.lam_g),
            transcription.layout.fingerprint,
        )

    def npz_bytes(self) -> bytes:
        buf = io.BytesIO()
        np.savez(buf, w=self.w, lam_x=self.lam_x, lam_g=self.lam_g, layout=np.array(self.layout))
        return buf.getvalue()

    @staticmethod
    def load(path) -> WarmStart:
        try:
            with np.load(path) as data:
                if "layout" not in data:
                    raise ProblemError(
                        "--warm-start",
                        f"{path} has no layout fingerprint (written before cranectl 0.2): "
                        "its variable order is unknown; solve once without --warm-start",
                    )
                return WarmStart(
                    data["w"], data["lam_x"], data["lam_g"], str(data["layout"]), str(path)
                )
        except (OSError, KeyError, ValueError) as exc:
            raise ProblemError("--warm-start", f"cannot read {path}: {exc}") from None

    def check(self, transcription: Transcription) -> None:
        """Refuse a point from another variable layout (exit code 2)."""
        layout = transcription.layout
        if self.layout != layout.fingerprint or self.w.size != layout.n_w:
            raise ProblemError(
                "--warm-start",
                f"{self.source} was solved on another variable layout (fingerprint "
                f"{self.layout}, {self.w.size} variables) than this problem's "
                f"({layout.describe()}: fingerprint {layout.fingerprint}, {layout.n_w} "
                "variables): another grid, degree, scheme or scaling",
            )


def controls_csv(result: OptimalResult, dt: float | None = None) -> str:
    """``t [s], M1 [N·m], M2 [N·m], f1 [Hz], f2 [Hz]``: drive torques at the axes and
    converter references, manoeuvre and hold, on the re-simulation grid (every ``dt``
    seconds if given, :meth:`Trajectory.resampled`)."""
    return result.trajectory.csv_text(("t", "M1", "M2", "f1", "f2"), dt=dt)


def commands_csv(result: OptimalResult, problem: Problem) -> str:
    """``commands.csv``: the optimal converter references as breakpoints (the OCP grid's
    knots, linear in between, then the hold's end), in Hz, motor rpm and % of rated
    (:func:`cranectl.simulation.trajectory.breakpoint_csv`)."""
    sol, tr = result.solution, result.trajectory
    t = np.append(np.asarray(sol.t_grid, dtype=float), tr.t[-1])
    refs = np.asarray(sol.x_grid)[12:14]
    refs = np.hstack([refs, refs[:, -1:]])
    motors = (problem.motors.slew, problem.motors.hoist)
    return breakpoint_csv(t, refs, tuple((m.f_n, m.omega_0) for m in motors))


def optimize(
    problem: Problem, verbose: bool = True, warm_start: OCPResult | WarmStart | None = None
) -> OptimalResult:
    """Build, solve and re-simulate the problem's OCP (see :class:`Optimizer`)."""
    return Optimizer(problem, verbose=verbose).solve(warm_start=warm_start)


def resimulated(
    problem: Problem, cocp: CraneOCP, sol: OCPResult, build_time_s: float, **fields
) -> OptimalResult:
    """The OptimalResult of a solved OCP: re-simulated (:func:`resimulate`), measured."""
    start = time.perf_counter()
    tr, T = resimulate(problem, cocp, sol)
    return OptimalResult(
        trajectory=tr,
        metrics=compute_metrics(tr, hold_start=T, manoeuvre_end=T),
        final_time=T,
        solution=sol,
        deviation=_deviation(cocp, sol, tr, T),
        build_time_s=build_time_s,
        solve_time_s=sol.solve_time_s,
        resimulation_time_s=time.perf_counter() - start,
        **fields,
    )


def resimulate(problem: Problem, cocp: CraneOCP, sol: OCPResult) -> tuple[Trajectory, float]:
    """Integrate the optimal references with IDAS, then hold them for the hold phase.

    The integrator is the problem's (``simulation.method``). The output grid refines the
    OCP grid (a whole number of steps per interval, about ``simulation.dt``), so the
    piecewise-linear references are reproduced exactly.
    """
    T = float(sol.T)
    h = T / sol.N
    substeps = max(1, int(math.ceil(h / problem.simulation.dt - 1e-9)))
    dt = h / substeps
    n_hold = int(math.ceil(hold_duration(problem) / dt))
    n = sol.N * substeps + n_hold
    grid = np.arange(n + 1) * dt
    rates = np.hstack([np.repeat(sol.u, substeps, axis=1), np.zeros((2, n_hold))])
    supply = SupplyProgram(f0=sol.x_grid[12:14, 0].copy(), rate=rates)
    setup = bind(problem)
    # The optimal references are the supply frequencies: no slip compensation on top.
    sim = simulator_for(setup, grid, slip_compensation=False)
    tr = run_program(setup, supply, grid, cocp.X_init[:12], sim)
    return tr, T


def _deviation(cocp: CraneOCP, sol: OCPResult, tr: Trajectory, T: float) -> dict[str, float]:
    """Per state: max |collocation − re-simulation| at the NLP's nodes / range over [0, T].

    Compared at the nodes (grid and collocation points), where the NLP has values; between
    them the polynomial cannot follow sub-interval transients such as the rope's 1 ms
    overdamped mode at a slack-rope start, which both solutions pass through correctly.
    """
    t_nodes = np.concatenate([sol.t_grid, sol.t_colloc])
    x_nodes = cocp.model_states(np.hstack([sol.x_grid, sol.x_colloc]))
    keep = tr.t <= T + 1e-9
    out = {}
    for k, name in enumerate(STATES):
        resim = tr[name][keep]
        span = float(np.ptp(resim))
        at_nodes = np.interp(t_nodes, tr.t[keep], resim)
        err = float(np.max(np.abs(x_nodes[k] - at_nodes)))
        out[name] = err / span if span > 0 else err
    return out


def _failure_message(cocp: CraneOCP, sol: OCPResult) -> str:
    """IPOPT's status and the largest violations, each named by what it constrains."""
    worst = []
    for v in sol.violations[:6]:
        where = "" if v.interval is None else f" at t = {sol.t_grid[v.interval]:.3g} s"
        name = cocp.row_name(v.group, v.index)
        name = {"dynamics": f"dynamics of {name}", "x_bound": f"bound on {name}"}.get(v.group, name)
        worst.append(f"{name} violated by {v.max_violation:.3g}{where}")
    text = "; ".join(worst) or "no constraint violated"
    return (
        f"the optimal control problem was not solved: IPOPT says {sol.status} after "
        f"{sol.iterations} iterations. Largest violations (units of each constraint): {text}"
    )
