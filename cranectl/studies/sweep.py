"""``cranectl sweep``: optimal start-up and linear ramp over a range of manoeuvre times.

Each final time is an independent point: the OCP is solved for it and the ramp of the same
length is simulated. Points run on Dask (:mod:`cranectl.studies.engine`: a local cluster,
one worker per core by default, or ``--scheduler``); the problem travels to the workers as
data. Each finished point is written to ``points/`` at once (atomically, by the client),
so an interrupted sweep keeps what it computed and a rerun resumes where it stopped,
recomputing nothing that is on disk for the same problem. A point whose worker crashed
twice is written as failed and recomputed by the next run.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..analysis import fronts
from ..errors import CraneError, OCPError, ProblemError
from ..io import atomic_write_text, json_text
from ..optimal import hold_duration, optimize
from ..problem import Problem, bind, load_problem
from .compare import LABELS, run_baselines
from .engine import EngineOptions, ProblemSource, TaskFailure, fingerprint, run_tasks
from .report_content import engineering

#: Metrics kept per point and strategy.
POINT_METRICS = (
    "peak_elastic_torque_slew_Nm",
    "residual_sway_rad",
    "peak_sway_rad",
    "calm_time_s",
    "peak_drive_torque_slew_Nm",
)
#: The metrics of a front point (``sweep.json``'s ``fronts``).
FRONT_METRICS = ("calm_time_s", "peak_elastic_torque_slew_Nm", "residual_sway_rad", "peak_sway_rad")


def point_name(T: float) -> str:
    return f"T_{T:08.3f}.json"


def simulate_baselines(problem: Problem, T: float) -> dict[str, dict]:
    """Metrics of every baseline of length ``T`` (then held for the hold phase)."""
    setup = bind(problem)
    dt = problem.simulation.dt
    grid = np.arange(int(np.ceil((T + hold_duration(problem)) / dt)) + 1) * dt
    return run_baselines(setup, grid, T)[1]


def solve_point(problem: str | Path | ProblemSource, overrides: Sequence[str], T: float) -> dict:
    """One sweep point (runs on a worker): optimal and ramp of length ``T``.

    ``problem`` is a problem file or, as the sweep ships it, a :class:`ProblemSource`.
    """
    point_set = [*overrides, f"optimal.final_time={T!r}"]
    if isinstance(problem, ProblemSource):
        problem = problem.load(point_set)
    else:
        with warnings.catch_warnings():  # the client has shown the file's warnings
            warnings.simplefilter("ignore")
            problem = load_problem(problem, point_set)
    point: dict = {"final_time_s": float(T)}
    try:
        result = optimize(problem, verbose=False)
        point["optimal"] = {
            "status": "solved",
            **{k: result.metrics[k] for k in POINT_METRICS},
            "solve_time_s": result.solve_time_s,
        }
    except CraneError as exc:
        # "infeasible" only where the solver showed it; an iteration limit proves nothing
        status = "infeasible" if isinstance(exc, OCPError) and exc.shown_infeasible else "failed"
        point["optimal"] = {"status": status, "message": str(exc)}
    try:
        for key, metrics in simulate_baselines(problem, float(T)).items():
            point[key] = {"status": "simulated", **{k: metrics[k] for k in POINT_METRICS}}
    except CraneError as exc:
        point["ramp"] = {"status": "failed", "message": str(exc)}
    return point


def run_sweep(
    problem_path: str | Path,
    overrides: Sequence[str],
    times: np.ndarray,
    out_dir: Path,
    jobs: int | None = None,
    progress: Callable[[dict], None] | None = None,
    scheduler: str | None = None,
    announce: Callable[[str], None] | None = None,
) -> list[dict]:
    """Compute (or reuse) every point; returns them sorted by final time.

    ``jobs`` sizes the local Dask cluster (default: the cores), ``scheduler`` uses an
    existing one instead (:class:`~cranectl.studies.engine.EngineOptions`).
    ``progress(point)`` is called once per final time, reused points first
    (``point["reused"]``), with ``point["total"]`` the number of final times.
    """
    problem = load_problem(problem_path, overrides)  # validate once, before any worker
    if problem.optimal is None:
        raise ProblemError("optimal", "missing: sweep needs the optimal control problem")
    # Points are reusable for the same problem whatever final time it was run with.
    key = fingerprint(problem.replace(optimal=dataclasses.replace(problem.optimal, final_time=0.0)))
    points_dir = Path(out_dir) / "points"
    _refuse_other_problem(points_dir, key)
    done: dict[float, dict] = {}
    todo = []
    for T in times:
        point = _reusable(points_dir / point_name(T), key)
        if point is None:
            todo.append(float(T))
        else:
            done[float(T)] = point
    total = len(times)
    if progress:
        for point in done.values():
            progress({**point, "reused": True, "total": total})
    source = ProblemSource.from_problem(problem)

    def finished(T: float, outcome) -> None:
        if isinstance(outcome, TaskFailure):
            failed = {"status": "failed", "message": outcome.reason}
            outcome = {"final_time_s": T, "optimal": failed, "ramp": failed, "crashed": True}
        point = {**outcome, "problem": key}
        atomic_write_text(points_dir / point_name(T), json_text(point))
        done[T] = point
        if progress:
            progress({**point, "total": total})

    tasks = {T: (source, [], T) for T in todo}
    run_tasks(solve_point, tasks, finished, EngineOptions(scheduler, jobs), announce)
    return [done[float(T)] for T in sorted(done)]


def _refuse_other_problem(points_dir: Path, key: str) -> None:
    """Refuse an output folder whose ``points/`` hold another problem's sweep: its points
    would be overwritten one by one while its ``sweep.json`` stayed the old one."""
    other = []
    for path in sorted(Path(points_dir).glob("T_*.json")):
        try:
            found = json.loads(path.read_text()).get("problem")
        except (OSError, json.JSONDecodeError, AttributeError):
            continue  # unreadable: recomputed like a missing point
        if found is not None and found != key:
            other.append(path.name)
    if other:
        raise ProblemError(
            "--out",
            f"{Path(points_dir).parent} holds a sweep of another problem ({len(other)} points "
            f"in points/, e.g. {other[0]}): choose another --out, or remove that folder",
        )


def _reusable(path: Path, key: str) -> dict | None:
    """The point on disk if it is this problem's and was computed (its task did not crash)."""
    try:
        point = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None  # missing or unreadable: recompute it
    return point if point.get("problem") == key and not point.get("crashed") else None


def optimal_state(point: dict) -> str:
    """What became of a point's OCP when it has no numbers: ``infeasible`` or ``failed``."""
    status = (point.get("optimal") or {}).get("status")
    return "infeasible" if status == "infeasible" else "failed"


def interrupted_note(points_dir: Path) -> str:
    """What an interrupted sweep kept (the command line's last line after Ctrl-C)."""
    done = len(list(Path(points_dir).glob("T_*.json")))
    if not done:
        return "no point had finished; nothing was written"
    return (
        f"kept the {done} finished point(s) in {points_dir} (a rerun resumes from them); "
        "nothing else was written"
    )


def no_solution_message(times: str, points: list[dict] | None = None) -> str:
    """The error of a sweep in which no optimal point was solved (exit code 4): infeasible
    at every final time, or how many failed otherwise (their messages are in sweep.json)."""
    states = [optimal_state(p) for p in points or []]
    failed = states.count("failed")
    if not failed:
        return (
            f"the optimal start-up is infeasible at every final time of {times} (sweep.md and "
            "sweep.json say so per point); try longer times: cranectl optimize with --set "
            "optimal.free_final_time=true finds the shortest"
        )
    return (
        f"no optimal start-up was solved at the final times {times}: {failed} of "
        f"{len(states)} failed, {states.count('infeasible')} infeasible (sweep.json gives "
        "each point's message)"
    )


def solved_count(points: list[dict]) -> int:
    """Points whose optimal start-up was solved."""
    return sum(succeeded(p.get("optimal")) for p in points)


def succeeded(entry: dict | None) -> bool:
    return entry is not None and entry.get("status") in ("solved", "simulated")


def trade_off_rows(points: list[dict], keys: tuple[str, ...] = ("optimal", "ramp")) -> list[dict]:
    """Flat rows (final time, strategy label, metrics) for the trade-off figure and table."""
    rows = []
    for point in points:
        for key in keys:
            entry = point.get(key)
            if succeeded(entry):
                rows.append(
                    {"final_time_s": point["final_time_s"], "strategy": LABELS[key], **entry}
                )
    return rows


def pareto_fronts(points: list[dict]) -> dict[str, list[dict]]:
    """Strategy key -> its points (calm time, peak torque, sways) over the final times, and
    each front's non-dominated subset is what the figure draws."""
    out: dict[str, list[dict]] = {}
    for key in LABELS:
        rows = [
            {"final_time_s": p["final_time_s"], **{m: p[key][m] for m in FRONT_METRICS}}
            for p in points
            if succeeded(p.get(key))
        ]
        if rows:
            out[key] = rows
    return out


def dominance_words(check: dict) -> str:
    """``holds``, or why not: the baseline point the optimal front misses and by how much."""
    if check.get("holds"):
        return f"holds ({check.get('checked', 0)} baseline points checked)"
    if "reason" in check:
        return f"does not hold: {check['reason']}"
    misses = check.get("uncovered") or []
    if not misses:
        return "does not hold"
    first = misses[0]
    margin = {k: v for k, v in first["best_margin"].items() if v is None or v > 0}
    worse = ", ".join(
        f"{k} {'(never reached)' if v is None else f'+{100 * v:.1f} %'}" for k, v in margin.items()
    )
    T = first["point"].get("final_time_s")
    at = f" at T = {T:.3g} s" if T is not None else ""
    return (
        f"does not hold: {len(misses)} of {check.get('checked', len(misses))} baseline points "
        f"are not dominated; e.g. {LABELS[first['strategy']]}{at}, where the closest optimal "
        f"point is worse in {worse}"
    )


def dominance(front: dict[str, list[dict]], window=(15.0, 40.0)) -> dict:
    """Whether the optimal front dominates every baseline point with a calm time in
    ``window`` (:func:`cranectl.analysis.fronts.check_dominance`), JSON-ready."""
    if "optimal" not in front:
        return {"holds": False, "reason": "no optimal point was solved"}
    baselines = {k: v for k, v in front.items() if k != "optimal"}
    check = fronts.check_dominance({"optimal": front["optimal"], **baselines}, window=window)
    return {"window_s": list(window), **check.to_dict()}


def sweep_markdown(points: list[dict]) -> str:
    """Table of the sweep: per final time, both strategies' peak torque [kN·m] and residual
    sway [mrad] (the report's units)."""
    lines = [
        "| T [s] | optimal: peak M_el1 [kN·m] | optimal: residual sway [mrad] "
        "| ramp: peak M_el1 [kN·m] | ramp: residual sway [mrad] |",
        "|---:|---:|---:|---:|---:|",
    ]
    for point in points:
        cells = []
        for strategy in ("optimal", "ramp"):
            e = point.get(strategy) or {}
            if succeeded(e):
                cells += [
                    f"{e['peak_elastic_torque_slew_Nm'] / 1e3:.1f}",
                    engineering(e["residual_sway_rad"] * 1e3),
                ]
            else:
                cells += [optimal_state(point) if strategy == "optimal" else "failed", "—"]
        lines.append(f"| {point['final_time_s']:.2f} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
