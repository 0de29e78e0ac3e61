"""The library's store: one xarray dataset on Zarr, written point by point, never torn.

``DIR/library.zarr`` has dimensions ``(*axes, manoeuvre, breakpoint)``, one Zarr chunk per
(grid point, manoeuvre). It is created complete (every point ``pending``) in a temporary
folder and renamed into place; each finished point is then a region write of its data,
followed by a write of its ``status`` (the commit mark; Zarr's local store renames every
chunk into place). An interrupted run leaves finished points and pending ones, never a torn
store.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import os
import shutil
import uuid
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...analysis.metrics import DEFINITIONS
from ...errors import ProblemError
from ..engine import ProblemSource
from .grid import GridAxis

STORE = "library.zarr"
#: Metric name suffix -> unit (the metrics' own naming rule).
UNITS = {"_Nm": "N m", "_rad": "rad", "_s": "s", "_W": "W", "_J": "J"}
STATUSES = PENDING, SOLVED, INFEASIBLE, FAILED = "pending", "solved", "infeasible", "failed"
#: The store's layout version (part of the fingerprint: an older store is not reused).
FORMAT = 2
#: Per point, beside the metrics: name -> (dtype, fill, attributes).
POINT_FIELDS = {
    "iterations": (np.int32, -1, {"long_name": "IPOPT iterations of the long solve"}),
    "reason": (object, "", {"long_name": "why not solved"}),
    "shortest_time_s": (float, np.nan, {"units": "s", "long_name": "screened shortest time"}),
    "path": (object, "", {"long_name": "screen only, or the long solve and its start"}),
    "solve_time_s": (float, np.nan, {"units": "s", "long_name": "wall time on the worker"}),
}


def library_fingerprint(sources: dict[str, ProblemSource], axes: Sequence[GridAxis]) -> str:
    """What the store holds: the manoeuvres' problems and the grid."""
    data = {
        "manoeuvres": {k: s.key for k, s in sources.items()},
        "axes": axes_attrs(axes),
        "format": FORMAT,
    }
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def axes_attrs(axes: Sequence[GridAxis]) -> list[list]:
    return [[a.key, list(a.values)] for a in axes]


def template(sources: dict[str, ProblemSource], axes: Sequence[GridAxis]):
    """The empty store: every point ``pending``, every number NaN."""
    import xarray as xr

    shape = store_shape(sources, axes)
    n_knots = max(int(s.load().optimal.collocation.intervals) for s in sources.values()) + 1
    dims = tuple(a.name for a in axes) + ("manoeuvre",)
    knot_dims = (*dims, "breakpoint")
    knots = np.full((*shape, n_knots), np.nan)
    data = {
        "t": (knot_dims, knots.copy(), {"units": "s", "long_name": "knot time"}),
        "f1": (knot_dims, knots.copy(), {"units": "Hz", "long_name": "slewing reference"}),
        "f2": (knot_dims, knots.copy(), {"units": "Hz", "long_name": "hoisting reference"}),
        "status": (
            dims,
            np.full(shape, PENDING, dtype=object),
            {"long_name": " | ".join(STATUSES)},
        ),
    }
    for name, (dtype, fill, attrs) in POINT_FIELDS.items():
        data[name] = (dims, np.full(shape, fill, dtype=dtype), attrs)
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


def store_shape(sources: dict[str, ProblemSource], axes: Sequence[GridAxis]) -> tuple[int, ...]:
    """The points of the library: ``(*axis lengths, manoeuvres)``."""
    return tuple(len(a.values) for a in axes) + (len(sources),)


def open_store(out_dir: Path, sources: dict[str, ProblemSource], axes: Sequence[GridAxis]):
    """The store in ``out_dir``, checked to be this library's; ``None`` when there is none."""
    import xarray as xr

    store = Path(out_dir) / STORE
    if Path(out_dir).exists() and not Path(out_dir).is_dir():
        raise ProblemError("--out", f"{out_dir} exists and is not a folder")
    if not store.exists():
        return None
    ds = xr.open_zarr(store, consolidated=False, chunks=None)
    if ds.attrs.get("fingerprint") != library_fingerprint(sources, axes):
        raise ProblemError(
            "--out",
            f"{store} holds a library of another problem or grid; choose another folder",
        )
    return ds


def open_or_create(out_dir: Path, sources: dict[str, ProblemSource], axes: Sequence[GridAxis]):
    """The store in ``out_dir`` (created atomically if absent), checked to be this library's."""
    ds = open_store(out_dir, sources, axes)
    if ds is not None:
        return ds
    store = Path(out_dir) / STORE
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
    return open_store(out_dir, sources, axes)


class PointWriter:
    """Point writes into a store created by :func:`open_or_create`: each (grid point,
    manoeuvre) as region writes of its numbers, then of its ``status`` (the commit mark).

    The Zarr arrays are opened once per build and a point's numbers written concurrently
    through Zarr's asynchronous arrays (one event-loop run per point), not through an xarray
    dataset per point: the writes run in the client, beside the scheduler, on the cores the
    workers solve on. Measured on the 72-OCP store (loaded machine, CPU per point):
    ``xarray.to_zarr(region=...)`` 0.19 s wall, one synchronous Zarr write per array
    0.085 s CPU, concurrent 0.043 s CPU.
    """

    def __init__(self, store: Path, ds):
        import zarr

        self.n_knots = ds.sizes["breakpoint"]
        group = zarr.open_group(Path(store), mode="r+", zarr_format=3)
        names = ("t", "f1", "f2", *POINT_FIELDS, *DEFINITIONS, "status")
        self.arrays = {name: group[name] for name in names}

    def write(self, index: tuple[int, ...], outcome: dict) -> None:
        """Write one point: its knots, fields and metrics, then its status."""
        knots = np.full((3, self.n_knots), np.nan)
        if outcome["status"] == SOLVED:
            k = len(outcome["t"])
            knots[0, :k], knots[1:, :k] = outcome["t"], outcome["f"]
        row = (*index, slice(None))
        numbers = [(name, row, knots[k]) for k, name in enumerate(("t", "f1", "f2"))]
        for name, (dtype, fill, _) in POINT_FIELDS.items():
            numbers.append((name, index, np.asarray(outcome.get(name, fill), dtype=dtype)))
        metrics = outcome.get("metrics", {})
        for name in DEFINITIONS:
            value = metrics.get(name)
            numbers.append((name, index, np.nan if value is None else float(value)))
        status = [("status", index, np.asarray(outcome["status"], dtype=object))]
        try:
            asyncio.get_running_loop()
        except RuntimeError:  # no event loop in this thread (the CLI): one run per point
            asyncio.run(self._write_async(numbers, status))
            return
        for name, where, value in [*numbers, *status]:  # inside a running loop (a notebook)
            self.arrays[name][where] = value

    async def _write_async(self, numbers: list, status: list) -> None:
        await asyncio.gather(*(self.arrays[n].async_array.setitem(w, v) for n, w, v in numbers))
        for name, where, value in status:  # after the numbers: the commit mark
            await self.arrays[name].async_array.setitem(where, value)


def load(path: str | Path):
    """The library dataset in ``path`` (the folder or the ``.zarr`` store), in memory."""
    import xarray as xr

    store = Path(path)
    store = store if store.suffix == ".zarr" else store / STORE
    if not (store / "zarr.json").is_file():
        raise ProblemError("library", f"{store} is not a cranectl library (no zarr.json)")
    # chunks=None: read by Zarr into numpy, not through a dask graph of one task per chunk
    # (one chunk per point and variable: 10.4 s against 1.7 s for the 72-OCP store, loaded).
    with xr.open_zarr(store, consolidated=False, chunks=None) as ds:
        return ds.load()


def summary(ds) -> dict:
    """Counts of the statuses per manoeuvre and the axes, for ``library.json``."""
    out = {"axes": json.loads(ds.attrs["axes"]), "manoeuvres": {}}
    for k, name in enumerate(ds["manoeuvre"].values):
        status = ds["status"].isel(manoeuvre=k).values.ravel()
        out["manoeuvres"][str(name)] = {s: int(np.sum(status == s)) for s in sorted(set(status))}
    return out
