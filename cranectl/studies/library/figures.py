"""The library's envelope figure: where the manoeuvres are feasible, and how good the
interpolated commands are between the grid points.

One row per manoeuvre, over the library's first two axes with more than one value:

* left, the grid points by status (solved, screened infeasible, infeasible after the long
  solve, failed) over filled contours of the screened shortest time ``shortest_time_s``,
  with the contour ``shortest time = T`` (the feasible region's border by the screen);
* right, the off-grid samples of ``library-check`` coloured by their re-simulated
  residual sway (log scale), the target's colour marked on the bar; uncovered samples
  (a cell with an unsolved corner) as crosses.
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from .read import Library
from .store import SOLVED

MARKERS = {
    "solved": ("o", "tab:green"),
    "infeasible (screen)": ("s", "tab:red"),
    "infeasible (long solve)": ("D", "tab:orange"),
    "failed": ("x", "black"),
}


def envelope_figure(library: Library, report: dict) -> Figure | None:
    """The figure of the module docstring; ``None`` for a library of fewer than two axes."""
    names = [n for n, v in library.axes.items() if len(v) > 1][:2]
    if len(names) < 2:
        return None
    manoeuvres = library.manoeuvres
    fig = Figure(figsize=(11, 4.2 * len(manoeuvres)), layout="constrained")
    axes = fig.subplots(len(manoeuvres), 2, squeeze=False)
    for row, man in zip(axes, manoeuvres, strict=True):
        _feasible_region(row[0], library, man, names)
        _interpolation_error(fig, row[1], report, man, names, library)
    return fig


def _status_label(status: str, path: str) -> str:
    if status == "infeasible":
        return "infeasible (screen)" if path == "screen" else "infeasible (long solve)"
    return status


def _feasible_region(ax, library: Library, manoeuvre: str, names: list[str]) -> None:
    ds = library.dataset.sel(manoeuvre=manoeuvre)
    other = [d for d in ds["status"].dims if d not in names]
    ds = ds.isel({d: 0 for d in other})
    x, y = (library.axes[n] for n in names)
    T_min = ds["shortest_time_s"].transpose(names[1], names[0]).values.astype(float)
    T = float(library.problem(manoeuvre, **_first_point(library)).optimal.final_time)
    if np.isfinite(T_min).sum() >= 4:
        filled = ax.contourf(x, y, T_min, levels=12, cmap="viridis", alpha=0.6)
        fig = ax.get_figure()
        fig.colorbar(filled, ax=ax, label="screened shortest time [s]")
        if np.nanmin(T_min) < T < np.nanmax(T_min):
            ax.contour(x, y, T_min, levels=[T], colors="red", linewidths=1.5)
    status = ds["status"].transpose(names[0], names[1]).values
    paths = ds["path"].transpose(names[0], names[1]).values
    for label, (marker, colour) in MARKERS.items():
        hit = [
            (x[i], y[j])
            for i in range(len(x))
            for j in range(len(y))
            if _status_label(str(status[i, j]), str(paths[i, j])) == label
        ]
        if hit:
            px, py = zip(*hit, strict=True)
            ax.scatter(px, py, marker=marker, color=colour, label=label, zorder=3)
    ax.set_xlabel(f"{names[0]} ({library.keys[names[0]]})")
    ax.set_ylabel(f"{names[1]} ({library.keys[names[1]]})")
    ax.set_title(f"{manoeuvre}, T = {T:g} s (red: shortest time = T)", fontsize=10)
    ax.legend(fontsize=8, loc="best")


def _interpolation_error(fig, ax, report: dict, manoeuvre, names, library: Library) -> None:
    rows = [r for r in report["points"] if r["manoeuvre"] == manoeuvre]
    done = [r for r in rows if r.get("status") == "simulated"]
    if done:
        sway = np.array([max(r["residual_sway_rad"], 1e-7) for r in done]) * 1e3  # mrad
        px = [r["point"][names[0]] for r in done]
        py = [r["point"][names[1]] for r in done]
        target = report["target_residual_sway_rad"] * 1e3
        norm = LogNorm(vmin=min(sway.min(), target / 10), vmax=max(sway.max(), target * 2))
        dots = ax.scatter(px, py, c=sway, norm=norm, cmap="plasma", edgecolor="k", zorder=3)
        bar = fig.colorbar(dots, ax=ax, label="off-grid residual sway [mrad]")
        bar.ax.axhline(target, color="red", linewidth=2)
    missed = [r for r in rows if r.get("status") == "uncovered"]
    if missed:
        ax.scatter([r["point"][names[0]] for r in missed], [r["point"][names[1]] for r in missed],
                   marker="x", color="grey", label="uncovered (unsolved corner)")  # fmt: skip
        ax.legend(fontsize=8, loc="best")
    solved = library.dataset["status"].sel(manoeuvre=manoeuvre).values == SOLVED
    ax.set_xlim(library.axes[names[0]][[0, -1]])
    ax.set_ylim(library.axes[names[1]][[0, -1]])
    for v in library.axes[names[0]]:
        ax.axvline(v, color="0.85", linewidth=0.5)
    for v in library.axes[names[1]]:
        ax.axhline(v, color="0.85", linewidth=0.5)
    ax.set_xlabel(f"{names[0]} ({library.keys[names[0]]})")
    ax.set_ylabel(f"{names[1]} ({library.keys[names[1]]})")
    ax.set_title(
        f"{manoeuvre}: {len(done)} off-grid cranes, {int(solved.sum())}/{solved.size} "
        "grid points solved (red: target)",
        fontsize=10,
    )


def _first_point(library: Library) -> dict[str, float]:
    return {n: float(v[0]) for n, v in library.axes.items()}
