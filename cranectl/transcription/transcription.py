"""``Transcription``: an OCP's collocation NLP, built once and solved many times.

It composes the pieces, each of which holds only what it owns: the :class:`~.layout.Layout`
(variable order, scaling, bounds), the interval Function and its derivatives
(:mod:`.interval`, :mod:`.derivatives`), the assembled :class:`~.nlp.NLP`, and a solver
backend (:mod:`.solvers`). The OCP parameter ``p`` is the NLP parameter: :meth:`solve`
with another ``p`` reuses everything.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .derivatives import interval_functions, structured_derivatives
from .interval import interval_function
from .layout import Layout, shift_intervals
from .nlp import build_nlp
from .result import OCPResult, violations
from .schemes import Collocation, MultipleShooting
from .shooting import shooting_interval_function
from .solvers import SOLVERS, strip_prefix
from .statement import OCP, FloatArray, Guess, as_vector


class Transcription:
    """Direct-collocation NLP of an :class:`OCP`, built once and solved many times.

    Parameters
    ----------
    ocp
        Problem statement.
    method
        Collocation settings, or :class:`~.schemes.MultipleShooting`.
    ipopt_options
        Options of the solver backend: IPOPT's (e.g. ``{"max_iter": 200, "tol": 1e-10}``;
        an ``ipopt.`` prefix is accepted and stripped), or Fatrop's, or sqpmethod's.
    verbose
        IPOPT progress output (print_level 5) if true, silent otherwise.
    warm_start_options
        IPOPT options for warm starts, on top of :data:`~.solvers.WARM_START_OPTIONS`.
    violation_tol
        Absolute tolerance (physical units) above which a constraint is reported
        in :attr:`OCPResult.violations`.
    parallel
        Threads that evaluate the mapped interval Function and its derivatives.
    compile
        Compile the interval Function and its derivatives to C
        (:mod:`cranectl.compiled`): the first build for a model compiles (tens of
        seconds), later builds load the cached library.
    solver
        Backend name, a key of :data:`~.solvers.SOLVERS`.

    Attributes
    ----------
    layout, nlp, derivatives
        The variable layout, the assembled NLP and its structured derivatives.
    backend
        The solver backend.
    build_time_s
        Time to build the NLP and the cold-start solver.
    compiled_from_cache
        With ``compile``: whether the compiled library came from the cache.
    """

    def __init__(
        self,
        ocp: OCP,
        method: Collocation | MultipleShooting | None = None,
        ipopt_options: Mapping[str, Any] | None = None,
        verbose: bool = True,
        *,
        warm_start_options: Mapping[str, Any] | None = None,
        violation_tol: float = 1e-6,
        parallel: int = 1,
        compile: bool = False,
        solver: str = "ipopt",
    ) -> None:
        start = time.perf_counter()
        if parallel < 1:
            raise ValueError("parallel must be >= 1")
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {sorted(SOLVERS)}, got {solver!r}")
        self.ocp = ocp
        self.method = method if method is not None else Collocation()
        self.violation_tol = violation_tol
        backend = SOLVERS[solver]
        self.layout = Layout(ocp, self.method, order=backend.order)
        map_options = ("thread", int(parallel)) if parallel > 1 else ()
        shooting = self.method.name == "multiple_shooting"
        build_interval = shooting_interval_function if shooting else interval_function
        # IPOPT with a limited-memory Hessian never asks for the exact one: not built.
        approximated = strip_prefix(ipopt_options).get("hessian_approximation", "exact")
        hessian = solver != "ipopt" or approximated == "exact"
        functions, self.compiled_from_cache = interval_functions(
            build_interval(ocp, self.method, self.layout), compile, hessian
        )
        # The NLP evaluates the interval through the compiled copy when there is one.
        self.nlp = build_nlp(ocp, self.method, self.layout, functions[0], map_options)
        self.derivatives = structured_derivatives(self.nlp, self.layout, functions, map_options)
        self.backend = backend(
            self.nlp, self.derivatives, ipopt_options, verbose, warm_start_options
        )
        self.build_time_s = time.perf_counter() - start

    @property
    def n_w(self) -> int:
        """Number of NLP variables."""
        return self.layout.n_w

    @property
    def n_g(self) -> int:
        """Number of NLP constraints."""
        return self.nlp.n_g

    @property
    def solver(self):
        """The cold-start solver Function of the backend (built in the constructor)."""
        return self.backend.cold

    @property
    def warm_build_time_s(self) -> float:
        """Time to build the warm-start solver (0 until the first warm start)."""
        return self.backend.warm_build_time_s

    def initial_point(self, guess: Guess | None = None) -> FloatArray:
        """The scaled NLP point of a guess (see :meth:`Layout.initial_point`)."""
        return self.layout.initial_point(guess if guess is not None else Guess())

    def solve(
        self,
        p: ArrayLike | None = None,
        guess: Guess | None = None,
        warm_start: OCPResult | None = None,
    ) -> OCPResult:
        """Solve for parameter ``p``, from ``guess`` or warm-started from an earlier result.

        ``warm_start`` reuses that result's primal point and multipliers (and then
        ``guess`` is ignored). Never raises on solver failure: check
        :attr:`OCPResult.success` and :attr:`OCPResult.violations`.
        """
        p_val = self._parameter(p)
        nlp = self.nlp
        args: dict[str, Any] = {
            "p": p_val,
            "lbx": nlp.lbw,
            "ubx": nlp.ubw,
            "lbg": nlp.lbg,
            "ubg": nlp.ubg,
        }
        if warm_start is not None:
            if warm_start.w.size != self.n_w or warm_start.lam_g.size != self.n_g:
                raise ValueError("warm_start comes from a different transcription")
            args.update(x0=warm_start.w, lam_x0=warm_start.lam_x, lam_g0=warm_start.lam_g)
        else:
            args["x0"] = self.initial_point(guess)
        sol, stats, solve_time = self.backend.solve(args, warm=warm_start is not None)
        return self._result(sol, stats, p_val, solve_time)

    def rti_step(self, p: ArrayLike | None, previous: OCPResult, shift: bool = False) -> OCPResult:
        r"""One real-time iteration: a single SQP step from ``previous`` (backend ``sqp``).

        The QP is linearised at ``previous``'s primal point (moved one interval earlier with
        ``shift``, for a receding horizon: :func:`~.layout.shift_intervals`) with its
        multipliers, for the parameter ``p`` (e.g. a new initial state). Repeated on a
        fixed problem, the iterates are those of the full SQP.
        """
        if self.backend.name != "sqp":
            raise ValueError("rti_step needs the 'sqp' solver backend")
        if previous.w.size != self.n_w:
            raise ValueError("previous comes from a different transcription")
        p_val = self._parameter(p)
        w0 = shift_intervals(self.layout, previous.w) if shift else previous.w
        nlp = self.nlp
        args = {"p": p_val, "lbx": nlp.lbw, "ubx": nlp.ubw, "lbg": nlp.lbg, "ubg": nlp.ubg}
        args.update(x0=w0, lam_x0=previous.lam_x, lam_g0=previous.lam_g)
        solver = self.backend.rti()
        start = time.perf_counter()
        sol = solver(**args)
        return self._result(sol, dict(solver.stats()), p_val, time.perf_counter() - start)

    def _parameter(self, p: ArrayLike | None) -> FloatArray:
        n_p = self.ocp.n_p
        if p is None:
            if n_p:
                raise ValueError(f"the OCP has {n_p} parameters: pass p")
            return np.zeros(0)
        return as_vector(p, n_p, 0.0, "p")

    def _result(self, sol: dict, stats: dict, p: FloatArray, solve_time: float) -> OCPResult:
        w = np.asarray(sol["x"], dtype=float).ravel()
        g = np.asarray(sol["g"], dtype=float).ravel()
        x_grid, x_colloc, u, T = self.layout.unpack(w)
        t_grid, t_colloc = self.layout.times(T, all_nodes=True)
        nlp, tol = self.nlp, self.violation_tol
        found = violations(g, nlp.lbg, nlp.ubg, nlp.g_rows, tol)
        found += violations(w, nlp.lbw, nlp.ubw, nlp.w_rows, tol)
        success = bool(stats.get("success", False))
        status = stats.get("return_status", "unknown")
        if not isinstance(status, str):  # Fatrop's is a number
            status = str(stats.get("unified_return_status", status))
        cost = float(sol["f"])
        if success:
            message = f"{status}: cost {cost:.6g}, T {T:.6g}"
        elif found:
            message = f"{status}: " + "; ".join(str(v) for v in found)
        else:
            message = f"{status}: feasible within {tol:g} but not optimal"
        return OCPResult(
            success=success,
            status=status,
            message=message,
            iterations=int(stats.get("iter_count", -1)),
            cost=cost,
            T=T,
            t_grid=t_grid,
            x_grid=x_grid,
            u=u,
            t_colloc=t_colloc,
            x_colloc=x_colloc,
            tau=self.method.tau,
            violations=found,
            stats=stats,
            build_time_s=self.build_time_s,
            solve_time_s=solve_time,
            w=w,
            lam_x=np.asarray(sol["lam_x"], dtype=float).ravel(),
            lam_g=np.asarray(sol["lam_g"], dtype=float).ravel(),
            p=p,
        )
