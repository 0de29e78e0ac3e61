"""``cranectl library``: optimal commands over the crane's operating envelope, on Zarr.

For every point of a grid over problem keys (``--grid crane.m=500:4000:8 --grid
initial.u0=8:40:9``) and every manoeuvre (the start-up file and its braking sibling), the
OCP is solved on a worker (:mod:`cranectl.studies.engine`) and its converter references
are stored at the OCP's knots: the references are piecewise linear in time between the
grid times ``t_k`` of the transcription, so ``(t_k, f1_k, f2_k)`` is the whole command.
Every number of a point comes from the IDAS re-simulation of those commands.

The store, ``DIR/library.zarr``, is one xarray dataset, dimensions ``(*axes, manoeuvre,
breakpoint)``, one Zarr chunk per (grid point, manoeuvre). It is created complete (every
point ``pending``) in a temporary folder and renamed into place; each finished point is
then a region write of its data, followed by a write of its ``status`` (the commit mark;
Zarr's local store renames every chunk into place). An interrupted run leaves finished
points and pending ones, never a torn store; a rerun computes only the pending (and the
failed) points.

Which braking problem: ``--braking FILE``; by default the start-up file's sibling with
``startup`` replaced by ``braking`` in its name (``paper_startup.yaml`` ->
``paper_braking.yaml``); ``--braking none`` stores the start-up only. The ``--set``
overrides and the grid apply to every manoeuvre.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import product
from pathlib import Path

import numpy as np

from ...analysis.metrics import DEFINITIONS
from ...errors import CraneError, OCPError, ProblemError
from ..engine import EngineOptions, ProblemSource, TaskFailure, run_tasks, worker_cached

STORE = "library.zarr"
#: Metric name suffix -> unit (the metrics' own naming rule).
UNITS = {"_Nm": "N m", "_rad": "rad", "_s": "s", "_W": "W", "_J": "J"}
STATUSES = PENDING, SOLVED, INFEASIBLE, FAILED = "pending", "solved", "infeasible", "failed"


@dataclass(frozen=True)
class GridAxis:
    """One axis of the library: a dotted problem key and its increasing values."""

    key: str
    values: tuple[float, ...]

    @property
    def name(self) -> str:
        """The dimension name: the key's last part (``crane.m`` -> ``m``)."""
        return self.key.rsplit(".", 1)[-1]


def parse_grid(items: Sequence[str]) -> tuple[GridAxis, ...]:
    """``KEY=SPEC`` strings -> axes. SPEC is ``START:STOP:COUNT`` (evenly spaced, both ends
    included), one value, or a list ``a,b,c`` (strictly increasing).

    Raises
    ------
    ProblemError
        Key ``--grid``, naming the offending item and what was expected.
    """
    axes: list[GridAxis] = []
    for item in items:
        key, sep, spec = (s.strip() for s in item.partition("="))
        if not sep or not key or not all(key.split(".")):
            raise ProblemError("--grid", f"{item!r}: expected KEY=SPEC, e.g. crane.m=500:4000:8")
        axis = GridAxis(key, _grid_values(item, spec))
        if any(a.key == key for a in axes):
            raise ProblemError("--grid", f"{item!r}: {key} is given twice")
        if any(a.name == axis.name for a in axes):
            raise ProblemError("--grid", f"{item!r}: two axes would be named {axis.name!r}")
        axes.append(axis)
    if not axes:
        raise ProblemError("--grid", "missing: give at least one axis, e.g. crane.m=500:4000:8")
    return tuple(axes)


def _grid_values(item: str, spec: str) -> tuple[float, ...]:
    try:
        if spec.count(":") == 2:
            start, stop, count = spec.split(":")
            a, b, n = float(start), float(stop), int(count)
            if n < 1 or (n == 1 and a != b) or (n > 1 and not a < b):
                raise ProblemError("--grid", f"{item!r}: need START < STOP and COUNT >= 2")
            values = np.linspace(a, b, n)
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        expected = "START:STOP:COUNT, a value or a list a,b,c of numbers"
        raise ProblemError("--grid", f"{item!r}: expected {expected}") from None
    if not np.all(np.isfinite(values)) or np.any(np.diff(values) <= 0):
        raise ProblemError("--grid", f"{item!r}: values must be finite and strictly increasing")
    return tuple(float(v) for v in values)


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


def point_overrides(axes: Sequence[GridAxis], values: Sequence[float]) -> tuple[str, ...]:
    """``--set`` strings of one grid point (``repr``: the exact float)."""
    return tuple(f"{a.key}={float(v)!r}" for a, v in zip(axes, values, strict=True))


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


def library_fingerprint(sources: dict[str, ProblemSource], axes: Sequence[GridAxis]) -> str:
    """What the store holds: the manoeuvres' problems and the grid."""
    data = {"manoeuvres": {k: s.key for k, s in sources.items()}, "axes": axes_attrs(axes)}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def axes_attrs(axes: Sequence[GridAxis]) -> list[list]:
    return [[a.key, list(a.values)] for a in axes]


def template(sources: dict[str, ProblemSource], axes: Sequence[GridAxis]):
    """The empty store: every point ``pending``, every number NaN."""
    import xarray as xr

    shape = tuple(len(a.values) for a in axes) + (len(sources),)
    n_knots = max(int(s.load().optimal.collocation.intervals) for s in sources.values()) + 1
    dims = tuple(a.name for a in axes) + ("manoeuvre",)
    knot_dims = (*dims, "breakpoint")
    knots = np.full((*shape, n_knots), np.nan)
    data = {
        "t": (knot_dims, knots.copy(), {"units": "s", "long_name": "knot time"}),
        "f1": (knot_dims, knots.copy(), {"units": "Hz", "long_name": "slewing reference"}),
        "f2": (knot_dims, knots.copy(), {"units": "Hz", "long_name": "hoisting reference"}),
        "iterations": (dims, np.full(shape, -1, dtype=np.int32), {"long_name": "IPOPT iterations"}),
        "reason": (dims, np.full(shape, "", dtype=object), {"long_name": "why not solved"}),
        "status": (
            dims,
            np.full(shape, PENDING, dtype=object),
            {"long_name": " | ".join(STATUSES)},
        ),
    }
    for name, text in DEFINITIONS.items():
        unit = next((u for suffix, u in UNITS.items() if name.endswith(suffix)), "1")
        data[name] = (dims, np.full(shape, np.nan), {"units": unit, "long_name": text})
    coords = {a.name: (a.name, np.array(a.values), {"key": a.key}) for a in axes}
    coords["manoeuvre"] = ("manoeuvre", np.array(list(sources), dtype=object))
    attrs = {
        "title": "cranectl trajectory library",
        "fingerprint": library_fingerprint(sources, axes),
        "axes": json.dumps(axes_attrs(axes)),
        "problems": json.dumps({k: s.text for k, s in sources.items()}),
        "knots": "f1, f2 are piecewise linear in time between the knots t; held after the last",
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def open_or_create(out_dir: Path, sources: dict[str, ProblemSource], axes: Sequence[GridAxis]):
    """The store in ``out_dir`` (created atomically if absent), checked to be this library's."""
    import xarray as xr

    store = Path(out_dir) / STORE
    if Path(out_dir).exists() and not Path(out_dir).is_dir():
        raise ProblemError("--out", f"{out_dir} exists and is not a folder")
    if not store.exists():
        ds = template(sources, axes)
        store.parent.mkdir(parents=True, exist_ok=True)
        tmp = store.with_name(f".{STORE}.{uuid.uuid4().hex[:8]}.partial")
        chunks = {v: {"chunks": (1,) * ds[v].ndim} for v in ds.data_vars}
        for v in ds.data_vars:
            if "breakpoint" in ds[v].dims:
                chunks[v]["chunks"] = (1,) * (ds[v].ndim - 1) + (ds.sizes["breakpoint"],)
        try:
            ds.to_zarr(tmp, mode="w-", encoding=chunks, consolidated=False, zarr_format=3)
            os.rename(tmp, store)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    ds = xr.open_zarr(store, consolidated=False)
    if ds.attrs.get("fingerprint") != library_fingerprint(sources, axes):
        raise ProblemError(
            "--out",
            f"{store} holds a library of another problem or grid; choose another folder",
        )
    return ds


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


def write_point(store: Path, ds, index: tuple[int, ...], outcome: dict) -> None:
    """Region write of one (grid point, manoeuvre): its numbers, then its status."""
    import xarray as xr

    dims = ds["status"].dims
    region = {d: slice(i, i + 1) for d, i in zip(dims, index, strict=True)}
    one = (1,) * len(dims)
    n_knots = ds.sizes["breakpoint"]
    knots = np.full((3, n_knots), np.nan)
    if outcome["status"] == SOLVED:
        k = len(outcome["t"])
        knots[0, :k], knots[1:, :k] = outcome["t"], outcome["f"]
    metrics = outcome.get("metrics", {})
    data = {
        name: (
            (*dims, "breakpoint"),
            row.reshape(*one, n_knots),
        )
        for name, row in zip(("t", "f1", "f2"), knots, strict=True)
    }
    data["iterations"] = (dims, np.full(one, outcome.get("iterations", -1), dtype=np.int32))
    data["reason"] = (dims, np.full(one, outcome.get("reason", ""), dtype=object))
    for name in DEFINITIONS:
        value = metrics.get(name)
        data[name] = (dims, np.full(one, np.nan if value is None else float(value)))
    xr.Dataset(data).to_zarr(store, region=region, consolidated=False)
    status = np.full(one, outcome["status"], dtype=object)
    xr.Dataset({"status": (dims, status)}).to_zarr(store, region=region, consolidated=False)


def load(path: str | Path):
    """The library dataset in ``path`` (the folder or the ``.zarr`` store), in memory."""
    import xarray as xr

    store = Path(path)
    store = store if store.suffix == ".zarr" else store / STORE
    if not (store / "zarr.json").is_file():
        raise ProblemError("library", f"{store} is not a cranectl library (no zarr.json)")
    with xr.open_zarr(store, consolidated=False) as ds:
        return ds.load()


def summary(ds) -> dict:
    """Counts of the statuses per manoeuvre and the axes, for ``library.json``."""
    out = {"axes": json.loads(ds.attrs["axes"]), "manoeuvres": {}}
    for k, name in enumerate(ds["manoeuvre"].values):
        status = ds["status"].isel(manoeuvre=k).values.ravel()
        out["manoeuvres"][str(name)] = {s: int(np.sum(status == s)) for s in sorted(set(status))}
    return out
