"""Using a trajectory library: interpolated commands, their re-simulation, breakpoint tables.

``Library.open(DIR).commands(m=2300, u0=17)`` interpolates the stored knots multilinearly
in the grid axes: in the grid cell ``x_i <= x < x_{i+1}`` of every axis, with
``w = (x − x_i)/(x_{i+1} − x_i)``, the command is ``Σ_corners Π_axes (1 − w or w) · f_corner``
(knot by knot, times and references alike). At a grid point the only corner with a non-zero
weight is the point itself, weight 1.0: the stored command exactly. Corners of weight 0
are not read, so an infeasible neighbour matters only inside its cells.

A drive's breakpoint table (:func:`breakpoint_table`) is the command at the knots:
``t [s], f1 [Hz], f2 [Hz]`` (``commands.csv``'s header and precision), linear between rows,
the last row held.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

import numpy as np

from ...errors import OCPError, ProblemError
from ...optimal import hold_duration
from ...problem import Problem, bind
from ...simulation import SupplyProgram, Trajectory, run_program, simulator_for
from ..engine import ProblemSource
from .store import SOLVED, load

#: The breakpoint table's column header, with units.
HEADER = "t [s],f1 [Hz],f2 [Hz]"
#: The header the breakpoint tables of 0.2 had (still read).
OLD_HEADER = "time [s],f1 [Hz],f2 [Hz]"


@dataclass(frozen=True)
class Commands:
    """Converter references of one manoeuvre at one crane: piecewise linear between knots.

    Attributes
    ----------
    manoeuvre
        ``startup`` or ``braking`` (the problem's ``optimal.kind``).
    point
        Axis name -> value (the crane they are for).
    t : ndarray (K,)
        Knot times [s]; the last is the manoeuvre's end, after which ``f`` is held.
    f : ndarray (2, K)
        ``f1, f2`` at the knots [Hz].
    on_grid
        Whether ``point`` is a grid point (the stored command, not an interpolation).
    """

    manoeuvre: str
    point: dict[str, float]
    t: np.ndarray
    f: np.ndarray
    on_grid: bool = False
    keys: dict[str, str] = field(default_factory=dict)

    def table(self) -> str:
        """The drive breakpoint table (CSV, see :func:`breakpoint_table`)."""
        return breakpoint_table(self)


class Library:
    """A trajectory library computed by ``cranectl library`` (an xarray dataset on Zarr)."""

    def __init__(self, dataset):
        self.dataset = dataset
        axes = json.loads(dataset.attrs["axes"])
        self.keys = {key.rsplit(".", 1)[-1]: key for key, _ in axes}
        self.axes = {name: np.asarray(dataset[name].values, dtype=float) for name in self.keys}
        self.manoeuvres = tuple(str(m) for m in dataset["manoeuvre"].values)

    @staticmethod
    def open(path: str | Path) -> Library:
        """Read the library in folder ``path`` (or its ``library.zarr``)."""
        return Library(load(path))

    def sources(self) -> dict[str, ProblemSource]:
        """Manoeuvre -> the stored problem (the library is self-contained: no file needed)."""
        texts = json.loads(self.dataset.attrs["problems"])
        return {name: ProblemSource(text, "") for name, text in texts.items()}

    def overrides(self, point: dict[str, float]) -> tuple[str, ...]:
        """``--set`` strings of the crane at ``point``."""
        return tuple(f"{self.keys[n]}={float(v)!r}" for n, v in self._point(point).items())

    def problem(self, manoeuvre: str = "startup", **point: float) -> Problem:
        """The stored problem of ``manoeuvre`` for the crane at ``point``."""
        return self.sources()[self._manoeuvre(manoeuvre)].load(self.overrides(point))

    def commands(self, manoeuvre: str = "startup", **point: float) -> Commands:
        """Interpolated converter references at ``point`` (axis name -> value).

        Raises
        ------
        ProblemError
            An unknown or missing axis, or a value outside the grid (no extrapolation).
        OCPError
            A grid point the interpolation needs is not solved (infeasible or failed).
        """
        k = self.manoeuvres.index(self._manoeuvre(manoeuvre))
        point = self._point(point)
        t = f = None
        for index, w in self._corners(point):
            data = self._knots((*index, k), manoeuvre)
            t = w * data[0] if t is None else t + w * data[0]
            f = w * data[1:] if f is None else f + w * data[1:]
        on_grid = len(self._corners(point)) == 1
        return Commands(self.manoeuvres[k], point, t, f, on_grid, dict(self.keys))

    def value(self, name: str, manoeuvre: str = "startup", **point: float) -> float:
        """A stored metric (``residual_sway_rad``, ...) interpolated like the commands."""
        k = self.manoeuvres.index(self._manoeuvre(manoeuvre))
        point = self._point(point)
        total = 0.0
        for index, w in self._corners(point):
            self._knots((*index, k), manoeuvre)  # raises for an unsolved corner
            total += w * float(self.dataset[name].values[(*index, k)])
        return total

    def _corners(self, point: dict[str, float]) -> list[tuple[tuple[int, ...], float]]:
        """Grid indices and weights of the corners of ``point``'s cell with weight > 0."""
        cells = [_cell(name, self.axes[name], v) for name, v in point.items()]
        out = []
        for corner in product(*cells):
            w = math.prod(c[1] for c in corner)
            if w != 0.0:
                out.append((tuple(c[0] for c in corner), w))
        return out

    def _knots(self, index: tuple[int, ...], manoeuvre: str) -> np.ndarray:
        ds = self.dataset
        status = ds["status"].values[index]
        if status != SOLVED:
            where = ", ".join(
                f"{n} = {self.axes[n][i]:g}" for n, i in zip(self.keys, index, strict=False)
            )
            reason = ds["reason"].values[index]
            raise OCPError(f"library: {manoeuvre} at {where} is {status}: {reason}"[:400])
        rows = np.stack([ds[v].values[index] for v in ("t", "f1", "f2")])
        return rows[:, np.isfinite(rows[0])]

    def _manoeuvre(self, manoeuvre: str) -> str:
        if manoeuvre not in self.manoeuvres:
            raise ProblemError("manoeuvre", f"is {manoeuvre!r}; the library has {self.manoeuvres}")
        return manoeuvre

    def _point(self, point: dict[str, float]) -> dict[str, float]:
        """Axis name -> value; each axis may be named as in ``--grid`` (``crane.m``) or by
        its dimension (``m``), not both."""
        by_key = {key: name for name, key in self.keys.items()}
        named: dict[str, float] = {}
        for given, value in point.items():
            name = by_key.get(given, given)
            if name not in self.keys:
                axes = ", ".join(f"{n} ({k})" for n, k in self.keys.items())
                raise ProblemError(given, f"is not an axis of the library: {axes}")
            if name in named:
                raise ProblemError(given, f"is given twice (as {name} and {self.keys[name]})")
            named[name] = value
        point = named
        out = {}
        for name, values in self.axes.items():
            if name not in point and len(values) > 1:
                raise ProblemError(
                    name, f"missing: the library spans {values[0]:g}..{values[-1]:g}"
                )
            out[name] = float(point.get(name, values[0]))
        return out


def _cell(name: str, grid: np.ndarray, value: float) -> list[tuple[int, float]]:
    """``[(i, 1 − w), (i + 1, w)]`` of ``value`` in ``grid`` (exact at grid points)."""
    if not grid[0] <= value <= grid[-1]:
        raise ProblemError(name, f"is {value:g}, outside the library's {grid[0]:g}..{grid[-1]:g}")
    hit = np.flatnonzero(grid == value)
    if hit.size:
        return [(int(hit[0]), 1.0)]
    i = int(np.searchsorted(grid, value)) - 1
    w = (value - grid[i]) / (grid[i + 1] - grid[i])
    return [(i, 1.0 - w), (i + 1, w)]


def simulate_commands(problem: Problem, t: np.ndarray, f: np.ndarray) -> Trajectory:
    """Re-simulate knot commands on ``problem``'s crane, then hold them.

    The output grid refines every knot interval into a whole number of steps of about
    ``simulation.dt`` (the references are linear on each step, so they are reproduced
    exactly), followed by the problem's hold phase; the integrator is the problem's, the
    references are supply frequencies (no slip compensation), from the problem's initial
    state (as :func:`cranectl.optimal.resimulate`).
    """
    t, f = np.asarray(t, dtype=float), np.asarray(f, dtype=float)
    dt = problem.simulation.dt
    pieces, rates = [], []
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        n = max(1, int(math.ceil(h / dt - 1e-9)))
        pieces.append(t[k] + np.arange(n) * (h / n))
        rates.append(np.repeat(((f[:, k + 1] - f[:, k]) / h)[:, None], n, axis=1))
    step = t[-1] - pieces[-1][-1]
    n_hold = int(math.ceil(hold_duration(problem) / step))
    grid = np.concatenate([*pieces, t[-1] + np.arange(n_hold + 1) * step])
    rate = np.hstack([*rates, np.zeros((2, n_hold))])
    setup = bind(problem)
    sim = simulator_for(setup, grid, slip_compensation=False)
    return run_program(setup, SupplyProgram(f0=f[:, 0].copy(), rate=rate), grid, setup.x0, sim)


def breakpoint_table(commands: Commands) -> str:
    """``t [s],f1 [Hz],f2 [Hz]`` at the knots (µs and µHz, as ``commands.csv``), with ``#``
    comment lines saying what it is."""
    where = ", ".join(f"{commands.keys.get(n, n)} = {v:g}" for n, v in commands.point.items())
    kind = "grid point" if commands.on_grid else "interpolated between grid points"
    buf = io.StringIO()
    buf.write(f"# cranectl drive breakpoint table: {commands.manoeuvre}, {where} ({kind})\n")
    buf.write("# f1 slewing, f2 hoisting converter reference; linear between rows, last row held\n")
    data = np.round(np.column_stack([commands.t, commands.f.T]), 6) + 0.0  # no "-0.000000"
    np.savetxt(buf, data, delimiter=",", header=HEADER, comments="", fmt="%.6f")
    return buf.getvalue()


def read_breakpoint_table(text: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t (K,), f (2, K))`` from :func:`breakpoint_table` text.

    Raises
    ------
    ProblemError
        If the header is not ``t [s],f1 [Hz],f2 [Hz]`` (or 0.2's ``time [s],...``) or the
        times do not increase.
    """
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if not lines or [c.strip() for c in lines[0].split(",")] not in (
        HEADER.split(","),
        OLD_HEADER.split(","),
    ):
        raise ProblemError("breakpoints", f"expected the header '{HEADER}'")
    try:
        data = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise ProblemError("breakpoints", f"not a table of numbers: {exc}") from None
    if data.shape[1] != 3 or data.shape[0] < 2 or np.any(np.diff(data[:, 0]) <= 0):
        raise ProblemError("breakpoints", "need >= 2 rows of 3 numbers, times increasing")
    return data[:, 0], data[:, 1:].T.copy()
