r"""Gauss-Newton SQP to convergence on a multiple-shooting NLP, globalised by an l1 merit.

The offline twin of the real-time iteration (:mod:`.rti`): the same stage-structured
Gauss-Newton QP (:mod:`.rti_qp`: Hessian :math:`J^\top J` of the cost's residuals, exact
gradient, linearised gaps and rows, solved by HPIPM), repeated until the KKT conditions
hold, with a line search on the exact penalty

.. math::
    \phi_\mu(w) = f(w) + \mu\, v(w),\qquad
    v(w) = \sum_k \|\Phi_k(x_k, u_k) - x_{k+1}\|_1
         + \sum_i \max(0,\ g_i(w) - g^{ub}_i,\ g^{lb}_i - g_i(w))

(variable bounds are kept by every step: the QP's step bounds are
:math:`w_{lb} - w \le \Delta w \le w_{ub} - w`, and a convex combination stays inside).
For the QP step :math:`\Delta w` (which satisfies the linearised rows), the directional
derivative of :math:`\phi_\mu` is :math:`D = \nabla f^\top \Delta w - \mu\, v(w)`, negative
once :math:`\mu > \|\lambda_{QP}\|_\infty` and the Hessian is positive semi-definite; the step
:math:`\alpha \in \{1, \tfrac12, \dots\}` is the first with
:math:`\phi_\mu(w + \alpha\Delta w) \le \phi_\mu(w) + \eta\,\alpha D` (Armijo, Nocedal &
Wright §18.3), and the multipliers move the same fraction towards the QP's,
:math:`\lambda \leftarrow \lambda + \alpha(\lambda_{QP} - \lambda)`. The penalty only grows,
:math:`\mu \leftarrow \max(\mu, 1.1\,\|\lambda_{QP}\|_\infty + 10^{-6})`.

Far from a solution the linearised rows can be inconsistent with the bounds (the QP is
infeasible: the paper's braking from its ramp guess). Then the rows violated at :math:`w`
are relaxed (Powell's device): the step need only close the fraction :math:`\theta` of
their violation, :math:`\theta` from :data:`RELAXATIONS`, the first whose QP is solved; the
model derivative of the merit becomes :math:`D = \nabla f^\top\Delta w - \theta\mu\,v(w)`.

Convergence. At the QP's optimum :math:`H\Delta w + \nabla f + A^\top\lambda_{QP} +
\lambda_x = 0`, so :math:`\|H\Delta w\|_\infty` is the NLP's stationarity residual at
:math:`w` with the QP's multipliers. The iteration takes the full step and stops when
:math:`\|\Delta w\|_\infty \le` ``tol_step`` (scaled variables) with
:math:`v_\infty(w) \le 100\,` ``tol_pr``, or when :math:`v_\infty(w) \le` ``tol_pr`` and
:math:`\|H\Delta w\|_\infty \le` ``tol_du`` :math:`(1 + |f|)` (the KKT test; there the
line search's decrease test would only compare roundoff; so would it wherever the
predicted decrease :math:`-D` is below :math:`10^{-13}(1 + |\phi_\mu|)`: the full step is
taken there). Gauss-Newton converges linearly, at a rate set by the neglected curvature
(small where the residuals are): the step norm falls by a constant factor per iteration
near the solution.

The cost is :math:`\sum_k \tfrac12\|R_k\|^2 + \Phi` with the terminal cost's
Gauss-Newton form :class:`~.rti_qp.LeastSquares` (``terminal``: squares, plus the
``terminal_linear`` term, whose Hessian is zero, so nothing is neglected in it). The
``initial`` rows of the statement become rows of stage 0 (the real-time iteration has
none: its initial state is the feedback's bound).

Warm starts take the primal point only: the Gauss-Newton Hessian does not depend on the
multipliers, which the first QP supplies.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from .gauss_newton_qp import qp_and_values, row_bounds, stage_sizes
from .layout import Layout
from .qp import QP_SOLVERS
from .result import OCPResult, violations
from .rti_qp import LeastSquares, check_statement
from .schemes import MultipleShooting
from .statement import OCP, FloatArray, Guess, as_vector


@dataclass(frozen=True)
class SqpOptions:
    """Settings of :class:`GaussNewtonSqp` (keys of ``optimal.solver_options``).

    Attributes
    ----------
    max_iter
        SQP iterations at most.
    tol_step
        Converged when :math:`\\|\\Delta w\\|_\\infty` (scaled variables) is below this.
    tol_pr
        Primal infeasibility (largest row or gap violation, scaled rows) for the KKT test.
    tol_du
        Stationarity :math:`\\|H\\Delta w\\|_\\infty / (1 + |f|)` for the KKT test.
    armijo
        Sufficient-decrease fraction :math:`\\eta` of the merit line search.
    min_alpha
        Smallest step fraction tried; below it the iteration stops (``line search failed``).
    qp_solver, qp_options
        A key of :data:`~.qp.QP_SOLVERS` and its options (HPIPM's on top of
        :data:`~.qp.HPIPM_RTI_OPTIONS`).
    compile
        Compile the QP's Functions to C through the disk cache (:mod:`cranectl.compiled`):
        the first build of a statement compiles (~60 s), later ones load the library. The
        optimiser's default (``benchmarks.control_model``: the linearisation costs ~10×
        more on CasADi's virtual machine). ``False``: the virtual machine.
    """

    max_iter: int = 100
    tol_step: float = 1e-6
    tol_pr: float = 1e-8
    tol_du: float = 1e-9
    armijo: float = 1e-4
    min_alpha: float = 1e-4
    qp_solver: str = "hpipm"
    qp_options: Mapping[str, Any] = field(default_factory=dict)
    compile: bool = True

    @staticmethod
    def from_mapping(options: Mapping[str, Any] | None) -> SqpOptions:
        """Options from a mapping; an unknown key raises ``KeyError`` naming it."""
        known = {f.name for f in fields(SqpOptions)}
        unknown = sorted(set(options or {}) - known)
        if unknown:
            raise KeyError(f"unknown SQP option {unknown[0]!r} (known: {', '.join(sorted(known))})")
        return SqpOptions(**dict(options or {}))


#: Fractions :math:`\theta` of the violation a QP step must close, tried in turn while the
#: linearised rows are inconsistent with the bounds (far from a solution: the paper's
#: braking from its ramp guess). At :math:`\theta = 0` the step keeps every violation and
#: :math:`\Delta w = 0` is feasible, so a convex QP has a solution.
RELAXATIONS = (1.0, 0.3, 0.1, 0.01, 0.0)


class _Backend:
    """What a result records as its solver (``OCPResult``'s readers ask ``backend.name``)."""

    name = "sqp"
    order = "stages"


class GaussNewtonSqp:
    """The SQP of the module docstring on one OCP, built once, solved for many ``p``.

    It answers like :class:`~.transcription.Transcription` where the optimiser reads one
    (``layout``, ``method``, ``backend.name``, ``build_time_s``, :meth:`solve` returning an
    :class:`~.result.OCPResult`).

    Parameters
    ----------
    ocp
        The statement: fixed final time, no control-rate terms, terminal rows of the state
        alone; its costs equal to ``residuals``' Gauss-Newton form (checked).
    method
        The multiple-shooting grid.
    residuals
        The costs as residuals (and a linear terminal term).
    options
        :class:`SqpOptions`.
    compile
        Compile the QP's and the merit's Functions through the disk cache.
    violation_tol
        Tolerance of :attr:`OCPResult.violations` (physical units).
    """

    backend = _Backend()

    def __init__(
        self,
        ocp: OCP,
        method: MultipleShooting,
        residuals: LeastSquares,
        options: SqpOptions | None = None,
        *,
        compile: bool = False,
        violation_tol: float = 1e-6,
    ) -> None:
        start = time.perf_counter()
        ocp = _without_empty_control_rate(ocp)
        check_statement(ocp, method, residuals, initial_rows=True, who="the Gauss-Newton SQP")
        self.options = options = options or SqpOptions()
        if options.qp_solver not in QP_SOLVERS:
            raise ValueError(f"qp_solver must be one of {sorted(QP_SOLVERS)}")
        self.ocp, self.method, self.residuals = ocp, method, residuals
        self.violation_tol = violation_tol
        self.layout = layout = Layout(ocp, method, order="stages")
        self.sizes = sizes = stage_sizes(ocp, layout)
        (self._qp, self._values), self.compiled_from_cache = qp_and_values(
            ocp, method, layout, residuals, sizes, compile
        )
        self.lbw, self.ubw, self.w_rows = layout.variable_bounds()
        self.lba, self.uba, self.g_rows = row_bounds(ocp, layout, sizes)
        self.qp = QP_SOLVERS[options.qp_solver](
            self._qp.sparsity_out(0), self._qp.sparsity_out(2), sizes, dict(options.qp_options)
        )
        self.build_time_s = time.perf_counter() - start

    @property
    def n_w(self) -> int:
        return self.layout.n_w

    # ----------------------------------------------------------------- solving
    def solve(
        self,
        p: ArrayLike | None = None,
        guess: Guess | None = None,
        warm_start: Any = None,
    ) -> OCPResult:
        """Solve for ``p`` from ``guess``, or from ``warm_start``'s primal point (``.w``)."""
        # Long: the SQP loop with its line search and bookkeeping reads best in one piece.
        start = time.perf_counter()
        opt = self.options
        p_val = as_vector(p, self.ocp.n_p, 0.0, "p") if self.ocp.n_p else np.zeros(0)
        if warm_start is not None:
            w = np.asarray(warm_start.w, dtype=float).ravel()
            if w.size != self.n_w:
                raise ValueError("warm_start comes from a different transcription")
        else:
            w = self.layout.initial_point(guess if guess is not None else Guess())
        w = np.clip(w, self.lbw, self.ubw)
        lam_a, lam_x = np.zeros(self.lba.size), np.zeros(self.n_w)
        mu, history = 0.0, _History()
        status, t_qp, t_lin = "Maximum_Iterations_Exceeded", 0.0, 0.0
        f, a = self._evaluate(w, p_val)
        for _ in range(opt.max_iter):
            t0 = time.perf_counter()
            H, q, A, a, f = self._qp(w, p_val)
            a, f, q = np.asarray(a).ravel(), float(f), np.asarray(q).ravel()
            t_lin += time.perf_counter() - t0
            if not (np.all(np.isfinite(a)) and np.isfinite(f)):
                status = "non-finite linearisation"
                break
            t0 = time.perf_counter()
            sol, theta, tries = self._relaxed_qp(H, q, A, a, w, lam_a, lam_x)
            t_qp += time.perf_counter() - t0
            dw = sol.dw
            if not sol.success or not np.all(np.isfinite(dw)):
                status = f"QP failed: {sol.status}"
                history.add(f, _infeasibility(a, self.lba, self.uba), np.nan, 0.0, 0.0, mu,
                            tries, theta=0.0)  # fmt: skip
                break
            v = _infeasibility(a, self.lba, self.uba)
            stationarity = float(np.max(np.abs(np.asarray(ca.mtimes(H, ca.DM(dw)))), initial=0.0))
            mu = max(mu, 1.1 * float(np.max(np.abs(sol.lam_a), initial=0.0)) + 1e-6)
            merit = f + mu * v.l1
            slope = float(q @ dw) - mu * theta * v.l1
            step = float(np.max(np.abs(dw), initial=0.0))
            kkt = v.max <= opt.tol_pr and stationarity <= opt.tol_du * (1.0 + abs(f))
            small = step <= opt.tol_step and v.max <= 1e2 * opt.tol_pr
            if theta == 1.0 and (small or kkt):
                # Converged: the full (tiny) step, no line search (its test is roundoff here).
                history.add(f, v, stationarity, step, 1.0, mu, tries, merit, theta)
                w, lam_a, lam_x = w + dw, sol.lam_a, sol.lam_x
                status = "Solve_Succeeded"
                break
            alpha = 1.0
            # A predicted decrease below the merit's roundoff: the test would compare noise.
            resolvable = -slope > 1e-13 * (1.0 + abs(merit))
            while resolvable:
                f_t, a_t = self._evaluate(w + alpha * dw, p_val)
                merit_t = f_t + mu * _infeasibility(a_t, self.lba, self.uba).l1
                if np.isfinite(merit_t) and merit_t <= merit + opt.armijo * alpha * min(slope, 0.0):
                    break
                alpha *= 0.5
                if alpha < opt.min_alpha:
                    break
            history.add(f, v, stationarity, step, alpha, mu, tries, merit, theta)
            if alpha < opt.min_alpha:
                status = "line search failed"
                break
            w = w + alpha * dw
            lam_a = lam_a + alpha * (sol.lam_a - lam_a)
            lam_x = lam_x + alpha * (sol.lam_x - lam_x)
        f, a = self._evaluate(w, p_val)
        stats = {
            "solver_name": "the Gauss-Newton SQP",
            "success": status == "Solve_Succeeded",
            "return_status": status,
            "iter_count": len(history.cost),
            "t_wall_linearise": t_lin,
            "t_wall_qp": t_qp,
            **history.as_dict(),
        }
        if stats["success"] and _infeasibility(a, self.lba, self.uba).max > 100 * opt.tol_pr:
            stats.update(success=False, return_status="converged step, infeasible point")
        return self._result(w, f, a, lam_a, lam_x, p_val, stats, time.perf_counter() - start)

    def _relaxed_qp(self, H, q, A, a, w, lam_a, lam_x):
        """The QP, its violated rows relaxed by :data:`RELAXATIONS` until it is solved.

        Returns the solution, its :math:`\theta` and the QP iterations of every try.
        """
        lba, uba = self.lba - a, self.uba - a  # the rows' bounds on A Δw
        low, high = lba > 0, uba < 0  # violated rows: A Δw must close the violation
        sol, iterations = None, 0
        for theta in RELAXATIONS if (low.any() or high.any()) else (1.0,):
            lo = np.where(low, theta * lba, lba)
            hi = np.where(high, theta * uba, uba)
            sol = self.qp.solve(H, q, A, lo, hi, self.lbw - w, self.ubw - w, lam_a, lam_x)
            iterations += sol.iterations
            if sol.success and np.all(np.isfinite(sol.dw)):
                return sol, theta, iterations
        return sol, 0.0, iterations

    def _evaluate(self, w: FloatArray, p: FloatArray) -> tuple[float, FloatArray]:
        """The cost and the row values ``a`` (QP row order) at ``w``."""
        f, a = self._values(w, p)
        return float(f), np.asarray(a).ravel()

    def _result(self, w, f, a, lam_a, lam_x, p, stats, solve_time) -> OCPResult:
        layout, tol = self.layout, self.violation_tol
        x_grid, x_colloc, u, T = layout.unpack(w)
        t_grid, t_colloc = layout.times(T, all_nodes=True)
        found = violations(a, self.lba, self.uba, self.g_rows, tol)
        found += violations(w, self.lbw, self.ubw, self.w_rows, tol)
        status = stats["return_status"]
        if stats["success"]:
            message = f"{status}: cost {f:.6g}, T {T:.6g}"
        elif found:
            message = f"{status}: " + "; ".join(str(v) for v in found)
        else:
            message = f"{status}: feasible within {tol:g} but not optimal"
        return OCPResult(
            success=bool(stats["success"]), status=status, message=message,
            iterations=int(stats["iter_count"]), cost=f, T=T, t_grid=t_grid, x_grid=x_grid,
            u=u, t_colloc=t_colloc, x_colloc=x_colloc, tau=self.method.tau, violations=found,
            stats=stats, build_time_s=self.build_time_s, solve_time_s=solve_time, w=w,
            lam_x=lam_x, lam_g=lam_a, p=p,
        )  # fmt: skip


@dataclass
class _Infeasibility:
    l1: float
    max: float


def _infeasibility(a: FloatArray, lb: FloatArray, ub: FloatArray) -> _Infeasibility:
    """:math:`v` of the module docstring (l1 and largest entry) of the row values ``a``."""
    excess = np.maximum(np.maximum(a - ub, lb - a), 0.0)
    if not np.all(np.isfinite(excess)):
        return _Infeasibility(np.inf, np.inf)
    return _Infeasibility(float(np.sum(excess)), float(np.max(excess, initial=0.0)))


@dataclass
class _History:
    """Per iteration: cost, infeasibility, stationarity, step, step fraction, penalty, QP
    iterations, merit, the QP's relaxation :math:`\theta`."""

    cost: list = field(default_factory=list)
    infeasibility: list = field(default_factory=list)
    stationarity: list = field(default_factory=list)
    step: list = field(default_factory=list)
    alpha: list = field(default_factory=list)
    penalty: list = field(default_factory=list)
    qp_iterations: list = field(default_factory=list)
    merit: list = field(default_factory=list)
    theta: list = field(default_factory=list)

    def add(self, f, v, stationarity, step, alpha, mu, qp_iterations, merit=np.nan, theta=1.0):
        values = (f, v.max, stationarity, step, alpha, mu, qp_iterations, merit, theta)
        for name, value in zip(self.__dataclass_fields__, values, strict=True):
            getattr(self, name).append(float(value))

    def as_dict(self) -> dict[str, list[float]]:
        return {name: list(getattr(self, name)) for name in self.__dataclass_fields__}


def _without_empty_control_rate(ocp: OCP) -> OCP:
    """``ocp`` without a :class:`~.statement.ControlRate` that has neither weight nor bounds."""
    rate = ocp.control_rate
    if rate is not None and rate.weight is None and rate.lb is None and rate.ub is None:
        import dataclasses

        return dataclasses.replace(ocp, control_rate=None)
    return ocp
