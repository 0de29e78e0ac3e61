"""``cranectl library``: optimal commands over the crane's operating envelope, on Zarr.

For every point of a grid over problem keys (``--grid crane.m=500:4000:8 --grid
initial.u0=8:40:9``) and every manoeuvre (the start-up file and its braking sibling), the
OCP is solved on a worker (:mod:`cranectl.studies.engine`) and its converter references
are stored at the OCP's knots: the references are piecewise linear in time between the
grid times ``t_k`` of the transcription, so ``(t_k, f1_k, f2_k)`` is the whole command.
Every number of a point comes from the IDAS re-simulation of those commands.

The store (:mod:`.store`) is written point by point as the points finish; a rerun
computes only the pending (and the failed) points.

Which braking problem: ``--braking FILE``; by default the start-up file's sibling with
``startup`` replaced by ``braking`` in its name (``paper_startup.yaml`` ->
``paper_braking.yaml``); ``--braking none`` stores the start-up only. The ``--set``
overrides and the grid apply to every manoeuvre.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import product
from pathlib import Path

import numpy as np

from ...errors import CraneError, OCPError, ProblemError
from ..engine import EngineOptions, ProblemSource, TaskFailure, run_tasks, worker_cached
from .grid import GridAxis, parse_grid, point_overrides
from .store import (
    FAILED,
    INFEASIBLE,
    PENDING,
    SOLVED,
    STORE,
    load,
    open_or_create,
    summary,
    write_point,
)

__all__ = ["load", "manoeuvre_sources", "parse_grid", "run_library", "solve_manoeuvre", "summary"]


def manoeuvre_sources(
    problem_path: str | Path, overrides: Sequence[str], braking: str | Path | None = None
) -> dict[str, ProblemSource]:
    """Manoeuvre name (the file's ``optimal.kind``) -> problem, in the library's order."""
    path = Path(problem_path)
    paths = [path]
    if braking is None:
        sibling = path.with_name(path.name.replace("startup", "braking"))
        if sibling == path or not sibling.is_file():
            raise ProblemError(
                "--braking",
                f"no braking sibling of {path} ({sibling.name} not found); "
                "pass --braking FILE, or --braking none for the start-up only",
            )
        paths.append(sibling)
    elif str(braking) != "none":
        paths.append(Path(braking))
    out: dict[str, ProblemSource] = {}
    for p in paths:
        source = ProblemSource.from_file(p, tuple(overrides))
        problem = source.load()
        if problem.optimal is None:
            raise ProblemError("optimal", f"missing in {p}: the library needs the OCP")
        if problem.optimal.kind in out:
            raise ProblemError("--braking", f"{p} is a second '{problem.optimal.kind}' problem")
        out[problem.optimal.kind] = source
    return out


def solve_manoeuvre(source: ProblemSource, overrides: tuple[str, ...]) -> dict:
    """One library task (runs on a worker): solve the OCP at one grid point, re-simulated.

    The :class:`~cranectl.optimal.Optimizer` is built once per worker and problem (the grid
    values are NLP parameters, no rebuild) and solved cold, so a point's result does not
    depend on which points the worker solved before it.
    """
    from ...optimal import Optimizer

    optimizer = worker_cached(
        "optimizer", source.key, lambda: Optimizer(source.load(), verbose=False, threads=1)
    )
    try:
        result = optimizer.solve(source.load(overrides))
    except OCPError as exc:
        return {"status": INFEASIBLE, "reason": str(exc)}
    except CraneError as exc:
        return {"status": FAILED, "reason": f"{type(exc).__name__}: {exc}"}
    sol = result.solution
    return {
        "status": SOLVED,
        "reason": "",
        "t": np.asarray(sol.t_grid, dtype=float),
        "f": np.asarray(sol.x_grid[12:14], dtype=float),
        "iterations": int(sol.iterations),
        "metrics": dict(result.metrics),
    }


def run_library(
    problem_path: str | Path,
    overrides: Sequence[str],
    axes: Sequence[GridAxis],
    out_dir: str | Path,
    braking: str | Path | None = None,
    options: EngineOptions | None = None,
    progress: Callable[[dict], None] | None = None,
    announce: Callable[[str], None] | None = None,
):
    """Compute every pending point of the library in ``out_dir``; returns the loaded dataset.

    ``progress(entry)`` is called once per (grid point, manoeuvre), reused ones first
    (``entry["reused"]``), then as each finishes.
    """
    sources = manoeuvre_sources(problem_path, overrides, braking)
    for values in product(*(sorted({a.values[0], a.values[-1]}) for a in axes)):
        for source in sources.values():
            source.load(point_overrides(axes, values))  # grid keys and ends are valid
    ds = open_or_create(Path(out_dir), sources, axes)
    status = ds["status"].values
    names = list(sources)
    tasks = {}
    for index in np.ndindex(status.shape):
        values = [a.values[i] for a, i in zip(axes, index[:-1], strict=True)]
        if status[index] in (PENDING, FAILED):
            tasks[index] = (sources[names[index[-1]]], point_overrides(axes, values))
        elif progress:
            progress({"status": status[index], "reused": True, "total": status.size})
    store = Path(out_dir) / STORE

    def finished(index, outcome) -> None:
        if isinstance(outcome, TaskFailure):
            outcome = {"status": FAILED, "reason": outcome.reason}
        write_point(store, ds, index, outcome)
        if progress:
            progress({**outcome, "manoeuvre": names[index[-1]], "total": status.size})

    run_tasks(solve_manoeuvre, tasks, finished, options or EngineOptions(), announce)
    return load(store)
