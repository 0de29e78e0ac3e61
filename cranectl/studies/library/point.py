"""One library point on a worker: screened by a short free-time minimum, then solved.

A point whose manoeuvre cannot be made in its final time ``T`` used to cost a full IPOPT
run that wanders for hundreds of iterations before it gives up (60-70 s at N = 100,
against 5-9 s for a feasible point). So every point first gets a *screen*: the same OCP
with a free final time ``T_min ∈ [T/4, 3 T]``, the cost ``T_min`` alone (plus a 1e-6
smoothness regulariser, as :mod:`cranectl.optimal.minimum_time`'s first phase), on a
coarse grid of :data:`SCREEN_INTERVALS` intervals. Its optimum is the shortest feasible
manoeuvre time of the point, up to the coarse grid's error, which the store keeps
(``shortest_time_s``). Then

* ``T_min > (1 + SCREEN_MARGIN) T`` (or no free-time manoeuvre up to ``3 T``): the point is
  infeasible, with that reason, and no long solve is run;
* otherwise the long solve (the file's OCP), warm-started from a solved neighbour's
  optimum when the client passes one, with at most :data:`MAX_ITERATIONS` IPOPT
  iterations unless the file sets ``optimal.ipopt.max_iter``: a point the screen let
  through that still fails costs a bounded number of iterations.

A point's cost is thus the screen plus, if feasible, the long solve: an infeasible point
costs no more than a feasible one. What was done is the point's ``path``.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ...errors import CraneError, OCPError
from ...optimal import Optimizer, WarmStart
from ...problem import Problem
from ..engine import ProblemSource, worker_cached
from .store import FAILED, INFEASIBLE, SOLVED

#: Intervals of the screening free-time problem (the file's N is for the long solve).
SCREEN_INTERVALS = 20
#: A point is infeasible when its screened shortest time exceeds ``(1 + margin) T``: the
#: coarse grid's minimum time is an estimate, and a borderline point gets its long solve.
SCREEN_MARGIN = 0.05
#: IPOPT iterations of a long solve unless the file says otherwise (cold feasible points
#: take 20-50).
MAX_ITERATIONS = 200


def screen_problem(problem: Problem) -> Problem:
    """The screening problem of ``problem``: free final time in ``[T/4, 3 T]``, time-only
    cost, :data:`SCREEN_INTERVALS` intervals, IPOPT to 1e-6."""
    opt = problem.optimal
    weights = dataclasses.replace(
        opt.weights, sway_rate=0.0, elastic=0.0, torque=0.0, peak_torque=0.0,
        smoothness=1e-6, time=1.0,
    )  # fmt: skip
    free = dataclasses.replace(
        opt,
        free_final_time=True,
        final_time=3.0 * opt.final_time,
        min_final_time=0.25 * opt.final_time,
        weights=weights,
        collocation=dataclasses.replace(opt.collocation, intervals=SCREEN_INTERVALS),
        ipopt={**opt.ipopt, "max_iter": MAX_ITERATIONS, "tol": 1e-6},
    )
    return problem.replace(optimal=free)


def long_problem(problem: Problem) -> Problem:
    """``problem`` with its IPOPT iterations capped at :data:`MAX_ITERATIONS` (the file's
    ``optimal.ipopt.max_iter`` wins)."""
    opt = problem.optimal
    ipopt = {"max_iter": MAX_ITERATIONS, **opt.ipopt}
    return problem.replace(optimal=dataclasses.replace(opt, ipopt=ipopt))


def shortest_time(source: ProblemSource, problem: Problem) -> float | None:
    """The screened shortest manoeuvre time [s] of ``problem``, or ``None`` if the free-time
    problem has no solution up to ``3 T``."""
    screen = worker_cached(
        "screen", source.key,
        lambda: Optimizer(screen_problem(source.load()), verbose=False, threads=1),
    )  # fmt: skip
    try:
        return float(screen.solve(screen_problem(problem)).final_time)
    except OCPError:
        return None


def solve_point(
    source: ProblemSource, overrides: tuple[str, ...], warm: dict | None = None
) -> dict:
    """One library task: the screen, then (if it may be feasible) the long solve.

    ``warm``: ``{"start": WarmStart, "from": "m = 2000, u0 = 20"}`` of a solved neighbour.
    Returns the point's outcome for :func:`~.store.write_point`, and its optimum as
    ``warm_start`` for its neighbours (not stored).
    """
    start = time.perf_counter()
    out: dict = {"reason": "", "shortest_time_s": np.nan}
    try:
        problem = source.load(overrides)
        T = float(problem.optimal.final_time)
        T_min = shortest_time(source, problem)
        out["shortest_time_s"] = np.nan if T_min is None else T_min
        if T_min is None or T_min > (1.0 + SCREEN_MARGIN) * T:
            found = "none up to 3 T" if T_min is None else f"{T_min:.2f} s"
            reason = f"shortest feasible time {found} > T = {T:g} s (free-time screen)"
            return {**out, "status": INFEASIBLE, "reason": reason, "path": "screen",
                    "solve_time_s": time.perf_counter() - start}  # fmt: skip
        out.update(_long_solve(source, problem, warm))
    except OCPError as exc:
        out.update(status=INFEASIBLE, reason=str(exc), path=_path(warm) + ": failed")
    except CraneError as exc:
        out.update(status=FAILED, reason=f"{type(exc).__name__}: {exc}", path="")
    out["solve_time_s"] = time.perf_counter() - start
    return out


def _long_solve(source: ProblemSource, problem: Problem, warm: dict | None) -> dict:
    optimizer = worker_cached(
        "optimizer", source.key,
        lambda: Optimizer(long_problem(source.load()), verbose=False, threads=1),
    )  # fmt: skip
    result = optimizer.solve(long_problem(problem), warm_start=warm["start"] if warm else None)
    sol, tr = result.solution, result.trajectory
    t = np.asarray(sol.t_grid, dtype=float)
    # The references the re-simulation applied, at the knots (piecewise linear, so exact).
    return {
        "status": SOLVED,
        "t": t,
        "f": np.vstack([np.interp(t, tr.t, tr[name]) for name in ("f1", "f2")]),
        "iterations": int(sol.iterations),
        "metrics": dict(result.metrics),
        "path": _path(warm),
        "warm_start": WarmStart.from_result(sol, optimizer.transcription),
    }


def _path(warm: dict | None) -> str:
    """What the long solve was: the transcription and its start."""
    return "collocation, " + (f"warm from {warm['from']}" if warm else "cold")
