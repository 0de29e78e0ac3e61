"""The library's store: one xarray dataset on Zarr, written point by point, never torn.

``DIR/library.zarr`` has dimensions ``(*axes, manoeuvre, breakpoint)``, one Zarr chunk per
(grid point, manoeuvre). It is created complete (every point ``pending``) in a temporary
folder and renamed into place; each finished point is then a region write of its data,
followed by a write of its ``status`` (the commit mark; Zarr's local store renames every
chunk into place). An interrupted run leaves finished points and pending ones, never a torn
store.
"""

from __future__ import annotations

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

    shape = tuple(len(a.values) for a in axes) + (len(sources),)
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
    for name, (dtype, fill, _) in POINT_FIELDS.items():
        data[name] = (dims, np.full(one, outcome.get(name, fill), dtype=dtype))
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
