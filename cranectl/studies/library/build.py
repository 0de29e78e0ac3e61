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

from ...errors import ProblemError
from ..engine import EngineOptions, ProblemSource, TaskFailure, run_tasks
from .grid import GridAxis, parse_grid, point_overrides
from .point import solve_point, warm_worker
from .store import (
    FAILED,
    PENDING,
    STORE,
    PointWriter,
    load,
    open_or_create,
    open_store,
    store_shape,
    summary,
)

__all__ = ["load", "manoeuvre_sources", "parse_grid", "run_library", "summary"]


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


def run_library(
    problem_path: str | Path,
    overrides: Sequence[str],
    axes: Sequence[GridAxis],
    out_dir: str | Path,
    braking: str | Path | None = None,
    options: EngineOptions | None = None,
    progress: Callable[[dict], None] | None = None,
    announce: Callable[[str], None] | None = None,
    warm: bool = True,
    model: str = "control",
):
    """Compute every pending point of the library in ``out_dir``; returns the loaded dataset.

    ``model``: ``control`` (the default, the fast path: each point solved on the control
    model by the Gauss-Newton SQP on multiple shooting, compiled once per machine and loaded
    by every worker from the disk cache, re-simulated on the full model and polished by a
    full-model collocation solve where the re-simulated residual sway exceeds
    ``optimal.residual_sway``; see :mod:`.point` for its statuses) or ``full`` (full-model
    collocation by IPOPT, every point screened first), set as ``--set`` overrides, so the
    store's problems say it.

    With ``warm`` a point starts from a solved grid neighbour's optimum: the grid is solved
    outward from one seed per manoeuvre (its centre), each finished point submitting its
    pending neighbours (:class:`Frontier`); without, every point starts cold and all are
    submitted at once. ``progress(entry)`` is called once per (grid point, manoeuvre),
    reused ones first (``entry["reused"]``), then as each finishes.
    """
    sources = manoeuvre_sources(problem_path, [*overrides, *MODELS[model]], braking)
    for values in product(*(sorted({a.values[0], a.values[-1]}) for a in axes)):
        for source in sources.values():
            source.load(point_overrides(axes, values))  # grid keys and ends are valid
    out = Path(out_dir)
    ds = open_store(out, sources, axes)  # a store to resume; a new one is made below
    shape = store_shape(sources, axes)
    status = np.full(shape, PENDING, dtype=object) if ds is None else ds["status"].values
    names = list(sources)
    todo = [index for index in np.ndindex(status.shape) if status[index] in (PENDING, FAILED)]
    if progress:
        for index in np.ndindex(status.shape):
            if status[index] not in (PENDING, FAILED):
                progress({"status": status[index], "reused": True, "total": status.size})
    writer: PointWriter | None = None

    def prepare() -> None:  # the store is made while the workers load their Functions
        nonlocal writer
        writer = PointWriter(out / STORE, open_or_create(out, sources, axes))

    def task(index: tuple[int, ...], start: tuple | None = None) -> tuple:
        values = [a.values[i] for a, i in zip(axes, index[:-1], strict=True)]
        hint = None
        if start is not None:
            hint = {**start[1], "from": describe(axes, start[0])}
        return (sources[names[index[-1]]], point_overrides(axes, values), hint)

    frontier = Frontier(status.shape, todo) if warm else None

    def finished(index, outcome) -> dict:
        if isinstance(outcome, TaskFailure):
            outcome = {"status": FAILED, "reason": outcome.reason}
        optimum = outcome.pop("warm_start", None)  # the point's optima, for its neighbours
        writer.write(index, outcome)
        if progress:
            progress({**outcome, "manoeuvre": names[index[-1]], "total": status.size})
        if frontier is None:
            return {}
        start = (index, optimum) if optimum and any(optimum.values()) else None
        return {n: task(n, start) for n in frontier.after(index)}

    first = frontier.seeds() if frontier else todo
    tasks = {index: task(index) for index in first}
    setup = (warm_worker, (tuple(sources.values()),))
    options = options or EngineOptions()
    run_tasks(solve_point, tasks, finished, options, announce, setup=setup, prepare=prepare)
    return load(out / STORE)  # nothing pending: the store was there


#: The long solve's model -> its ``--set`` overrides.
MODELS = {
    "control": ("optimal.model=control", "optimal.transcription=multiple_shooting"),
    "full": ("optimal.model=full", "optimal.transcription=collocation"),
}


def describe(axes: Sequence[GridAxis], index: tuple[int, ...]) -> str:
    """``m = 2000, u0 = 20``: the grid point of ``index``."""
    return ", ".join(f"{a.name} = {a.values[i]:g}" for a, i in zip(axes, index, strict=False))


class Frontier:
    """The order of a warm-started library: outward from seeds, neighbour by neighbour.

    ``todo``: the (grid index..., manoeuvre) points to compute. :meth:`seeds` gives one
    point per manoeuvre (the pending point nearest the grid's centre); :meth:`after` the
    pending neighbours (one step along one axis, same manoeuvre) of a finished point, or,
    when nothing is left running and no neighbour is pending, the next pending point of a
    part of the grid the others do not reach (a resumed store).
    """

    def __init__(self, shape: tuple[int, ...], todo: Sequence[tuple[int, ...]]):
        self.shape, self.waiting, self.running = shape, set(todo), 0

    def _take(self, points) -> list[tuple[int, ...]]:
        points = [p for p in dict.fromkeys(points) if p in self.waiting]
        self.waiting.difference_update(points)
        self.running += len(points)
        return points

    def seeds(self) -> list[tuple[int, ...]]:
        centre = np.array([(n - 1) / 2 for n in self.shape[:-1]])
        seeds = []
        for k in range(self.shape[-1]):
            mine = [pt for pt in self.waiting if pt[-1] == k]
            if mine:
                seeds.append(
                    min(mine, key=lambda pt: (np.sum((np.array(pt[:-1]) - centre) ** 2), pt))
                )
        return self._take(seeds)

    def after(self, index: tuple[int, ...]) -> list[tuple[int, ...]]:
        self.running -= 1
        near = []
        for axis in range(len(self.shape) - 1):
            for step in (-1, 1):
                n = list(index)
                n[axis] += step
                if 0 <= n[axis] < self.shape[axis]:
                    near.append(tuple(n))
        taken = self._take(near)
        if not taken and not self.running and self.waiting:
            taken = self._take([min(self.waiting)])
        return taken
