"""``cranectl optimize``: solve the crane OCP, then re-simulate its commands.

Nobody sees the collocation polynomials: the optimal converter references are fed to the
frequency-converter-fed Kloss motors and integrated with IDAS, continued for a hold phase
with the final references held, and every reported number is computed from that
re-simulation by :mod:`cranectl.analysis.metrics`.
"""

from __future__ import annotations

import io
import logging
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from ..compiled import CompileError
from ..errors import OCPError, ProblemError
from ..problem import Problem, Setup, bind
from ..simulation.trajectory import breakpoint_csv
from ..transcription import MultipleShooting, OCPResult, Transcription
from ..transcription.gauss_newton import GaussNewtonSqp, SqpOptions
from ..transcription.shooting import RK4_REAL_LIMIT, rk4_step_ratio
from .blocks import REFERENCES
from .polish import polished
from .resimulation import OptimalResult, resimulate, resimulated
from .statement import CraneNumbers, CraneOCP, build_crane_ocp
from .terminal import settings

LOG = logging.getLogger(__name__)

__all__ = [
    "CRANE_WARM_START", "OptimalResult", "Optimizer", "WarmStart", "commands_csv",
    "controls_csv", "optimize", "resimulate", "resimulated", "state_ocp",
]  # fmt: skip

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


class Optimizer:
    """The transcription of one problem's OCP, built once, solved for many parameter sets.

    Parameters
    ----------
    problem
        A problem with an ``optimal:`` section, or its :class:`~cranectl.problem.Setup`
        (bound once by the caller).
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
        setup: Setup,
        verbose: bool = True,
        threads: int | None = None,
        compile: bool = False,
    ):
        start = time.perf_counter()
        if setup.model.kind != "full":
            raise ValueError("Optimizer re-simulates on the full model: bind(problem) on it")
        self.setup = setup
        self.problem, self.compile = self.setup.problem, compile
        self.crane_ocp: CraneOCP = state_ocp(self.setup)
        self.numbers: CraneNumbers = self.crane_ocp.numbers(_statement_setup(self.crane_ocp, setup))
        opt = self.crane_ocp.settings
        solver = nlp_solver(opt)
        ipopt = solver == "ipopt"
        options = {"max_iter": 1000, "tol": 1e-8, **_model_defaults(self.crane_ocp, compile)}
        options = {**options, **opt.ipopt}
        options = options if ipopt else opt.solver_options
        method = self.crane_ocp.method
        if opt.transcription == "multiple_shooting":
            substeps = _substeps(self.crane_ocp, self.numbers)
            method = MultipleShooting(N=method.N, substeps=substeps)
            _check_rk4_steps(self.crane_ocp, self.numbers, method, opt.final_time)
        try:
            if solver == "sqp" and opt.transcription == "multiple_shooting":
                self.transcription = _gauss_newton(self.crane_ocp, method, compile)
            else:
                self.transcription = Transcription(
                    self.crane_ocp.ocp,
                    method,
                    options,
                    verbose=verbose,
                    warm_start_options=CRANE_WARM_START if ipopt else None,
                    parallel=threads if threads is not None else _default_threads(),
                    compile=compile,
                    solver=solver,
                )
        except CompileError as exc:
            raise ProblemError("--compile", str(exc)) from None
        self.build_time_s = time.perf_counter() - start

    def solve(
        self, problem: Problem | None = None, warm_start: OCPResult | WarmStart | None = None
    ) -> OptimalResult:
        """Solve (for ``problem``'s parameters, default the one built for) and re-simulate.

        A different ``problem`` must have the same structure (model options, OCP settings);
        only its numbers enter, as NLP parameters: nothing is rebuilt.

        Raises
        ------
        OCPError
            If IPOPT fails; the message lists the violated constraints and by how much.
        """
        other = problem is not None and problem is not self.problem
        setup = bind(problem) if other else self.setup
        cocp = self.crane_ocp
        numbers = cocp.numbers(_statement_setup(cocp, setup)) if other else self.numbers
        cocp = self.crane_ocp
        if isinstance(warm_start, WarmStart):
            warm_start.check(self.transcription)
        guess = None if warm_start else numbers.guess
        sol = self.transcription.solve(p=numbers.parameters, guess=guess, warm_start=warm_start)
        if not sol.success:
            raise OCPError(_failure_message(cocp, sol), status=str(sol.status))
        result = resimulated(
            setup, cocp, sol, self.build_time_s,
            solver=self.transcription.backend.name,
            transcription=self.transcription.method.name,
            model=cocp.ocp_model,
        )  # fmt: skip
        if cocp.ocp_model == "control":
            return polished(setup.problem, result, self.compile)
        return result


def nlp_solver(opt) -> str:
    """``optimal.solver``, or its default: the Gauss-Newton SQP on the control model's
    multiple shooting (``benchmarks.control_model``: 7 iterations against IPOPT's 17-21),
    IPOPT otherwise."""
    if opt.solver is not None:
        return opt.solver
    shooting = opt.model == "control" and opt.transcription == "multiple_shooting"
    return "sqp" if shooting else "ipopt"


def _gauss_newton(cocp: CraneOCP, method: MultipleShooting, compile: bool) -> GaussNewtonSqp:
    """The Gauss-Newton SQP (:mod:`cranectl.transcription.gauss_newton`) on the statement's
    least squares; ``optimal.solver_options`` are its :class:`SqpOptions`."""
    lsq = getattr(cocp, "least_squares", None)
    if lsq is None:
        raise ProblemError(
            "optimal.solver",
            "is 'sqp' on multiple shooting, a Gauss-Newton SQP: it needs the cost as least "
            "squares, which the control model's statement has (optimal.model: control)",
        )
    try:
        options = SqpOptions.from_mapping(cocp.settings.solver_options)
    except (KeyError, TypeError) as exc:
        raise ProblemError("optimal.solver_options", str(exc).strip("'\"")) from None
    if compile or not options.compile:
        return GaussNewtonSqp(cocp.ocp, method, lsq, options, compile=compile)
    try:  # compiled by default; without a compiler, CasADi's virtual machine
        return GaussNewtonSqp(cocp.ocp, method, lsq, options, compile=True)
    except CompileError as exc:
        LOG.warning("%s; the SQP runs on CasADi's virtual machine", exc)
        return GaussNewtonSqp(cocp.ocp, method, lsq, options, compile=False)


def state_ocp(setup: Setup) -> CraneOCP:
    """The problem's OCP on the model ``optimal.model`` names (full or control)."""
    return build_crane_ocp(_on_model(setup, settings(setup.problem).model))


def _on_model(setup: Setup, kind: str) -> Setup:
    return setup if setup.model.kind == kind else bind(setup.problem, model=kind)


def _statement_setup(cocp, setup: Setup) -> Setup:
    """``setup``'s problem bound to the model the OCP is stated on."""
    return _on_model(setup, cocp.ocp_model)


def largest_eigenvalue(cocp: CraneOCP, numbers: CraneNumbers) -> float:
    """max |λ| of the control model's Jacobian ``∂f/∂x`` along the OCP's guess [1/s]."""
    model, X = cocp.model, np.asarray(numbers.guess.x)
    x, f = (cocp.variables.states.take(X, names) for names in (model.state_names, REFERENCES))
    p = cocp.fields.get(numbers.parameters, "p")
    A = np.array(model.jacobian.map(X.shape[1])(x, f, p))
    A = A.reshape(model.nx, model.nx, -1, order="F")
    return max(float(np.max(np.abs(np.linalg.eigvals(A[:, :, k])))) for k in range(A.shape[2]))


def _model_defaults(cocp: CraneOCP, compile: bool) -> dict:
    """IPOPT options of the model's OCP: on the control model, uncompiled, L-BFGS.

    On CasADi's virtual machine the control model's exact shooting-interval Hessian (146k
    instructions a call) takes most of the solve (65 %, measured); with a limited-memory
    Hessian the paper's start-up converges to the same optimum in 17 iterations instead
    of 18, 15-20 % faster. Compiled, the exact Hessian is cheap to evaluate and IPOPT
    converges faster with it (measured side by side, loaded machine: 0.70-0.86 s against
    1.4-1.6 s with L-BFGS), so it stays. ``optimal.ipopt`` overrides either; the full
    model's collocation NLP keeps its exact Hessian.
    """
    if cocp.ocp_model == "control" and not compile:
        return {"hessian_approximation": "limited-memory"}
    return {}


def _substeps(cocp: CraneOCP, numbers: CraneNumbers) -> int:
    """RK4 steps per interval: ``optimal.shooting_substeps``, else chosen from |λ|.

    Default on the full model 8 (refused by :func:`_check_rk4_steps`: its stiff modes need
    ~88); on the control model the fewest steps ``δ`` with ``max|λ| δ`` at most half
    RK4's stability limit along the guess (:func:`largest_eigenvalue`).
    """
    opt = cocp.settings
    if opt.shooting_substeps is not None:
        return int(opt.shooting_substeps)
    if cocp.ocp_model != "control":
        return 8
    h = opt.final_time / cocp.method.N
    lam = largest_eigenvalue(cocp, numbers)
    return max(1, int(math.ceil(h * lam / (0.5 * RK4_REAL_LIMIT))))


def _check_rk4_steps(
    cocp: CraneOCP, numbers: CraneNumbers, method: MultipleShooting, T: float
) -> None:
    """Refuse RK4 substeps beyond the stability limit of the stiffest mode at the start.

    The paper's crane has a decaying mode of |λ| ≈ 1214 1/s (rope-stretch coordinates),
    so RK4 needs steps below 2.3 ms: ~88 substeps per interval at N = 100, T = 20 s.
    """
    x, u = np.asarray(numbers.guess.x)[:, 0], np.zeros(cocp.ocp.nu)
    ratio = rk4_step_ratio(cocp.ocp, x, u, numbers.parameters, T / method.N / method.substeps)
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
    knots, linear in between, then the hold's end), in Hz, motor rpm (a speed loop's
    reference: ``n_ref``) and % of rated
    (:func:`cranectl.simulation.trajectory.breakpoint_csv`)."""
    sol, tr = result.solution, result.trajectory
    t = np.append(np.asarray(sol.t_grid, dtype=float), tr.t[-1])
    refs = result.references
    refs = np.hstack([refs, refs[:, -1:]])
    motors = (problem.motors.slew, problem.motors.hoist)
    speed = tuple(m.control == "speed" for m in motors)  # a speed loop's reference in rpm
    return breakpoint_csv(t, refs, tuple((m.f_n, m.omega_0) for m in motors), speed)


def optimize(
    problem: Problem, verbose: bool = True, warm_start: OCPResult | WarmStart | None = None
) -> OptimalResult:
    """Build, solve and re-simulate the problem's OCP (see :class:`Optimizer`)."""
    return Optimizer(bind(problem), verbose=verbose).solve(warm_start=warm_start)


def _failure_message(cocp: CraneOCP, sol: OCPResult) -> str:
    """IPOPT's status and the largest violations, each named by what it constrains."""
    worst = []
    for v in sol.violations[:6]:
        where = "" if v.interval is None else f" at t = {sol.t_grid[v.interval]:.3g} s"
        name = cocp.row_name(v.group, v.index)
        name = {"dynamics": f"dynamics of {name}", "x_bound": f"bound on {name}"}.get(v.group, name)
        worst.append(f"{name} violated by {v.max_violation:.3g}{where}")
    text = "; ".join(worst) or "no constraint violated"
    who = sol.stats.get("solver_name", "IPOPT")
    return (
        f"the optimal control problem was not solved: {who} says {sol.status} after "
        f"{sol.iterations} iterations. Largest violations (units of each constraint): {text}"
    )
