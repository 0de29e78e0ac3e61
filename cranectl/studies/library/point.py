"""One library point on a worker: screened by a short free-time minimum, then solved.

A point whose manoeuvre cannot be made in its final time ``T`` used to cost a full IPOPT
run that wanders for hundreds of iterations before it gives up (60-70 s at N = 100,
against 5-9 s for a feasible point). So every point first gets a *screen*: the same OCP
with a free final time ``T_min ∈ [T/4, 3 T]``, the cost ``T_min`` alone (plus a 1e-6
smoothness regulariser, as :mod:`cranectl.optimal.minimum_time`'s first phase), on a
coarse grid of :data:`SCREEN_INTERVALS` intervals. Its optimum is the shortest feasible
manoeuvre time of the point, up to the coarse grid's error, which the store keeps
(``shortest_time_s``). Then

* ``T_min > (1 + SCREEN_MARGIN) T`` (or the solver shows no free-time manoeuvre up to
  ``3 T``): the point is infeasible, with that reason, and no long solve is run;
* a screen that fails without showing infeasibility (iteration limit, restoration failure),
  from a neighbour's start and then cold, proves nothing: the long solve runs;
* otherwise the long solve (the file's OCP), warm-started from a solved neighbour's
  optimum when the client passes one, with at most :data:`MAX_ITERATIONS` IPOPT
  iterations unless the file sets ``optimal.ipopt.max_iter``: a point the screen let
  through that still fails costs a bounded number of iterations.

A point's cost is thus the screen plus, if feasible, the long solve: an infeasible point
costs no more than a feasible one. What was done is the point's ``path``.

On the control model (``--model control``, the default: the fast path) the order is the
other way round, since a solve costs less than a screen there: the long solve is the
Gauss-Newton SQP on the control model (compiled once per machine, loaded by every worker
from the disk cache), warm from a solved neighbour when there is one, re-simulated on the
full model and polished where its residual exceeds the bound (:class:`~cranectl.optimal.
Optimizer`). A point is

* **solved** when an SQP converges: warm, else cold (a neighbour's start is a start, not a
  proof), else when the screen lets it through, by the full model's collocation (cold);
* **infeasible** only when the screen, run cold (its answer does not depend on the order
  in which the grid is solved), shows its shortest time beyond ``(1 + SCREEN_MARGIN) T``;
* **failed** when no solve converged and the screen did not show it infeasible; within
  :data:`BORDER` of ``T`` the collocation is not tried.

So the status of a point does not depend on which neighbour it started from, nor on the
number of workers: a converged solve is a certificate of feasibility, and infeasibility is
decided by the one cold screen.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time

import numpy as np

from ...errors import CraneError, OCPError
from ...optimal import Optimizer, WarmStart
from ...problem import Problem, bind
from ..engine import ProblemSource, worker_cached
from .store import FAILED, INFEASIBLE, SOLVED

#: Intervals of the screening free-time problem (the file's N is for the long solve).
SCREEN_INTERVALS = 20
#: A point is infeasible when its screened shortest time exceeds ``(1 + margin) T``. The
#: coarse grid's minimum time is an estimate (fewer controls: usually above the fine grid's),
#: so a point within that error of the border may be called either way; one called
#: feasible wrongly costs at most MAX_ITERATIONS. Measured on the paper's braking at 1 t,
#: 10 m: screen 15.06 s against T = 15 s, and the N = 100 solve infeasible after 508
#: iterations.
SCREEN_MARGIN = 0.0
#: IPOPT iterations of a long solve unless the file says otherwise (cold feasible points of
#: the paper's start-up and braking took 19-96 over the 1-4 t, 10-35 m corners).
MAX_ITERATIONS = 150
#: The border band of the fast path: a point no SQP solved whose screened shortest time is
#: within this fraction below ``T`` is "failed" without the full model's collocation, which
#: there fails too, at the cost of its iteration limit. Measured on the paper's braking
#: (T = 15 s, loaded machine): at 1 t, 10 m the screen's 14.68 s (2 % below T): SQP 7
#: iterations, IPOPT on the control NLP 1000 and collocation 150, none converged (271 s of
#: the 3 x 3 grid's 322 s); at 1 t, 15 m 14.05 s (6 % below): collocation failed after 150
#: iterations, 132 s of a 72-OCP build's 348 s of worker time. The 20-interval screen's own
#: error is of that order (its minimum is an estimate, see SCREEN_MARGIN).
BORDER = 0.10
#: SQP iterations of a control-model solve unless the file says otherwise (the paper's
#: start-up: 7 cold, its braking 12 from the ramp guess; an infeasible point stops here).
SQP_MAX_ITERATIONS = 40
#: Objects a worker keeps (:func:`~..engine.worker_cached`): the screen, the control
#: model's SQP and the full model's fallback, per manoeuvre.
_WORKER_OBJECTS = 8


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
        model="full",  # the control model's OCP has a fixed final time
        transcription="collocation",
        solver="ipopt",  # HPIPM's and Fatrop's stage-wise QPs cannot carry a free final time
        free_final_time=True,
        final_time=3.0 * opt.final_time,
        min_final_time=0.25 * opt.final_time,
        weights=weights,
        collocation=dataclasses.replace(opt.collocation, intervals=SCREEN_INTERVALS),
        ipopt={**opt.ipopt, "max_iter": MAX_ITERATIONS, "tol": 1e-6},
    )
    return problem.replace(optimal=free)


def long_problem(problem: Problem) -> Problem:
    """``problem`` with its IPOPT iterations capped at :data:`MAX_ITERATIONS` and its SQP's
    at :data:`SQP_MAX_ITERATIONS` (the file's ``optimal.ipopt.max_iter`` and
    ``optimal.solver_options.max_iter`` win)."""
    opt = problem.optimal
    ipopt = {"max_iter": MAX_ITERATIONS, **opt.ipopt}
    options = dict(opt.solver_options)
    if opt.model == "control":
        options = {"max_iter": SQP_MAX_ITERATIONS, **options}
    return problem.replace(optimal=dataclasses.replace(opt, ipopt=ipopt, solver_options=options))


def full_problem(problem: Problem) -> Problem:
    """The control-model ``problem`` on the full model by collocation, solved by IPOPT (the
    fast path's last resort)."""
    opt = dataclasses.replace(
        problem.optimal, model="full", transcription="collocation", solver=None
    )
    return long_problem(problem.replace(optimal=opt))


def shortest_time(
    source: ProblemSource, problem: Problem, start: WarmStart | None = None
) -> tuple[float | None, WarmStart | None, str]:
    """The screened shortest manoeuvre time [s] of ``problem``, its optimum (to start a
    neighbour's screen) and ``""``; ``(None, None, "")`` when the solver showed the
    free-time problem infeasible up to ``3 T``; ``(None, None, status)`` when it failed
    without showing that (e.g. ``Maximum_Iterations_Exceeded``), from cold as well."""
    screen = _optimizer(source, "screen")
    try:
        result = screen.solve(screen_problem(problem), warm_start=start)
    except OCPError as exc:
        if start is not None:  # a neighbour's optimum is a start, not a proof: from cold
            return shortest_time(source, problem)
        return None, None, "" if exc.shown_infeasible else (exc.status or "failed")
    start = WarmStart.from_result(result.solution, screen.transcription)
    return float(result.final_time), start, ""


def solve_point(
    source: ProblemSource, overrides: tuple[str, ...], warm: dict | None = None
) -> dict:
    """One library task: the screen, then (if it may be feasible) the long solve.

    ``warm``: a finished neighbour's optima, ``{"from": "m = 2000, u0 = 20", "screen":
    WarmStart | None, "long": WarmStart | None}``; each solve starts from its own.
    Returns the point's outcome for :func:`~.store.write_point`, and its optima as
    ``warm_start`` for its neighbours (not stored).

    "infeasible" only where it was shown: the screen's shortest time beyond ``T``, or a
    solver that reported the problem infeasible. A screen that fails otherwise (from a
    neighbour's start, then cold) does not stop the point: the long solve runs, retried
    cold if a warm one fails, and a point no solve converged on is "failed" with the
    solver's message.
    """
    start = time.perf_counter()
    warm = warm or {}
    out: dict = {"reason": "", "shortest_time_s": np.nan, "warm_start": {}}
    screen_note = ""
    try:
        problem = source.load(overrides)
        if problem.optimal.model == "control":
            out.update(_fast_point(source, problem, warm))
            out["solve_time_s"] = time.perf_counter() - start
            return out
        T = float(problem.optimal.final_time)
        T_min, screened, failure = shortest_time(source, problem, warm.get("screen"))
        out["warm_start"] = {"from": None, "screen": screened, "long": None}
        out["shortest_time_s"] = np.nan if T_min is None else T_min
        if failure:
            screen_note = f"screen failed ({failure}), "
        elif T_min is None or T_min > (1.0 + SCREEN_MARGIN) * T:
            found = "none up to 3 T" if T_min is None else f"{T_min:.2f} s"
            reason = f"shortest feasible time {found} > T = {T:g} s (free-time screen)"
            return {**out, "status": INFEASIBLE, "reason": reason, "path": "screen",
                    "solve_time_s": time.perf_counter() - start}  # fmt: skip
        try:
            out.update(_long_solve(source, problem, warm))
        except OCPError as exc:
            if exc.shown_infeasible or not warm.get("long"):
                raise
            out.update(_long_solve(source, problem, {}))  # a neighbour's start failed: cold
            out["path"] += f" (warm from {warm['from']} failed: {exc.status})"
        out["path"] = screen_note + out["path"]
        out["warm_start"]["long"] = out.pop("long_start")
    except OCPError as exc:
        status = INFEASIBLE if exc.shown_infeasible else FAILED
        path = screen_note + _path(problem, warm) + ": " + status
        out.update(status=status, reason=str(exc), path=path)
    except CraneError as exc:
        out.update(status=FAILED, reason=f"{type(exc).__name__}: {exc}", path="")
    out["solve_time_s"] = time.perf_counter() - start
    return out


def _fast_point(source: ProblemSource, problem: Problem, warm: dict) -> dict:
    """A point on the fast path (see the module docstring): SQP warm, SQP cold, then the
    cold screen decides between infeasible and the full model's collocation."""
    notes = []
    for start in ([warm] if warm.get("long") else []) + [{}]:
        try:
            out = _long_solve(source, problem, start)
            out["path"] = "; ".join([*notes, out["path"]])
            optimum = out.pop("long_start")
            return {**out, "warm_start": {"from": None, "screen": None, "long": optimum}}
        except OCPError as exc:
            notes.append(f"{_path(problem, start)} failed ({_status(exc)})")
    T = float(problem.optimal.final_time)
    T_min, _, failure = shortest_time(source, problem)
    screened = {"shortest_time_s": np.nan if T_min is None else T_min}
    if failure:  # the screen failed without showing infeasibility: the collocation decides
        notes.append(f"screen failed ({failure})")
        return {**screened, **_full_solve(source, problem, notes)}
    if T_min is None or T_min > (1.0 + SCREEN_MARGIN) * T:
        found = "none up to 3 T" if T_min is None else f"{T_min:.2f} s"
        reason = f"shortest feasible time {found} > T = {T:g} s (free-time screen)"
        path = "; ".join([*notes, "screen"])
        return {**screened, "status": INFEASIBLE, "reason": reason, "path": path}
    if T_min > (1.0 - BORDER) * T:
        reason = (
            f"no solve converged; the screen's shortest time {T_min:.2f} s is within "
            f"{BORDER:.0%} of T = {T:g} s (the border: feasibility not shown either way)"
        )
        path = "; ".join([*notes, f"screen {T_min:.2f} s (border)"])
        return {**screened, "status": FAILED, "reason": reason, "path": path}
    return {**screened, **_full_solve(source, problem, [*notes, f"screen {T_min:.2f} s"])}


def _full_solve(source: ProblemSource, problem: Problem, notes: list[str]) -> dict:
    """The fast path's last resort: the full model's collocation, cold; "infeasible" only
    where IPOPT showed it, else "failed"."""
    try:
        out = _long_solve(source, full_problem(problem), {}, kind="full")
    except OCPError as exc:
        status = INFEASIBLE if exc.shown_infeasible else FAILED
        path = "; ".join([*notes, f"collocation {status} ({_status(exc)})"])
        return {"status": status, "reason": str(exc), "path": path, "warm_start": {}}
    out["path"] = "; ".join([*notes, out["path"]])
    out.pop("long_start")
    return {**out, "warm_start": {}}


def _status(exc: OCPError) -> str:
    """The solver's status (``OCPError.status``, else from its message)."""
    if exc.status:
        return exc.status
    text = str(exc)
    if " says " in text and " after " in text:
        return text.split(" says ", 1)[1].split(" after ", 1)[0]
    return text[:60]


def _long_solve(
    source: ProblemSource, problem: Problem, warm: dict, kind: str = "optimizer"
) -> dict:
    """The long solve of ``problem`` by the worker's optimiser of ``kind`` (``optimizer``:
    the file's model; ``full``: :func:`full_problem`'s collocation)."""
    optimizer = _optimizer(source, kind)
    result = optimizer.solve(long_problem(problem), warm_start=warm.get("long"))
    sol, tr = result.solution, result.trajectory
    t = np.asarray(sol.t_grid, dtype=float)
    polished = result.model != problem.optimal.model  # "control + full polish"
    # A polished optimum is the full model's: no start for a neighbour's control solve.
    start = None if polished else WarmStart.from_result(sol, optimizer.transcription)
    # The references the re-simulation applied, at the knots (piecewise linear, so exact).
    return {
        "status": SOLVED,
        "t": t,
        "f": np.vstack([np.interp(t, tr.t, tr[name]) for name in ("f1", "f2")]),
        "iterations": int(sol.iterations),
        "metrics": dict(result.metrics),
        "path": _path(problem, warm) + (", polished by full collocation" if polished else ""),
        "long_start": start,
    }


def _optimizer(source: ProblemSource, kind: str) -> Optimizer:
    """This worker's optimiser of ``kind`` for ``source``'s problem, built once per process
    (its compiled Functions loaded from the disk cache): ``optimizer`` the long solve
    (:func:`long_problem`), ``full`` the fast path's collocation (:func:`full_problem`),
    ``screen`` the free-time screen (:func:`screen_problem`)."""
    problem = {"optimizer": long_problem, "full": full_problem, "screen": screen_problem}[kind]
    return worker_cached(
        kind, source.key,
        lambda: Optimizer(bind(problem(source.load())), verbose=False, threads=1),
        size=_WORKER_OBJECTS,
    )  # fmt: skip


def warm_worker(sources: tuple[ProblemSource, ...], rank: int = 0, size: int = 1) -> None:
    """A worker's start (:func:`~..engine.run_tasks`'s ``setup``, worker ``rank`` of
    ``size``): the optimiser the points of a manoeuvre begin with, built before the first
    point instead of by it (the control model's SQP on the fast path; the screen and the
    collocation on the full model). Worker ``rank`` builds those of the manoeuvres ``rank,
    rank + size, ...`` (one each on as many workers as manoeuvres): the grid starts from one
    seed per manoeuvre, so each seed can start as soon as one worker has its optimiser, and
    a worker builds another manoeuvre's with its first point of it (once, in the points'
    time, which splits over the workers). A build that fails is left to the points, which
    report it."""
    mine = sources[rank::size] or sources[rank % len(sources) :: len(sources)]
    for source in mine:
        fast = source.load().optimal.model == "control"
        for kind in ("optimizer",) if fast else ("screen", "optimizer"):
            with contextlib.suppress(CraneError):
                _optimizer(source, kind)


def _path(problem: Problem, warm: dict) -> str:
    """What the long solve was: its model and transcription, and its start."""
    how = {"control": "control SQP"}.get(problem.optimal.model, "collocation")
    return f"{how}, " + (f"warm from {warm['from']}" if warm.get("long") else "cold")
