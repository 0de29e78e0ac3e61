"""``cranectl library-check``: how good are interpolated commands between grid points?

Random cranes inside the library's envelope (each axis uniform between its ends, so off
the grid with probability one) get the library's interpolated commands
(:meth:`Library.commands`), which are re-simulated on their own crane
(:func:`simulate_commands`, on the workers). Reported per manoeuvre: the distribution of
their residual sway and peak torques, next to the on-grid points' (the optimal ones), and
the ratio of each sample's peak torque to the on-grid value interpolated at the sample.
A sample whose grid cell has an unsolved corner is counted as ``uncovered``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ...analysis.metrics import compute_metrics
from ...errors import CraneError, OCPError
from ..engine import EngineOptions, ProblemSource, TaskFailure, run_tasks
from ..report_content import ROWS
from .read import Library, simulate_commands
from .store import SOLVED

#: The metrics compared (issue target: residual sway <= 2e-3 rad off the grid).
CHECK_METRICS = ("residual_sway_rad", "peak_elastic_torque_slew_Nm", "peak_drive_torque_slew_Nm")
TARGET_SWAY_RAD = 2e-3
QUANTILES = {"min": 0.0, "median": 0.5, "p90": 0.9, "max": 1.0}


def simulate_sample(source: ProblemSource, overrides: tuple[str, ...], t, f) -> dict:
    """One check task (runs on a worker): re-simulate commands on one crane, its metrics."""
    try:
        problem = source.load(overrides)
        tr = simulate_commands(problem, t, f)
    except CraneError as exc:
        return {"status": "failed", "reason": str(exc)}
    metrics = compute_metrics(tr, hold_start=float(t[-1]), manoeuvre_end=float(t[-1]))
    return {"status": "simulated", **{k: metrics[k] for k in CHECK_METRICS}}


def sample_points(library: Library, samples: int, seed: int) -> list[dict[str, float]]:
    """``samples`` cranes, each axis uniform over its range (fixed axes at their value)."""
    rng = np.random.default_rng(seed)
    axes = library.axes.items()
    return [{n: float(rng.uniform(v[0], v[-1])) for n, v in axes} for _ in range(samples)]


def check_library(
    library: Library,
    samples: int = 50,
    seed: int = 0,
    options: EngineOptions | None = None,
    progress: Callable[[dict], None] | None = None,
    announce: Callable[[str], None] | None = None,
) -> dict:
    """Re-simulate interpolated commands at random cranes; JSON-ready report (see module)."""
    points = sample_points(library, samples, seed)
    rows: dict[tuple[int, str], dict] = {}
    tasks = {}
    problems = library.sources()
    for i, point in enumerate(points):
        for man in library.manoeuvres:
            row = rows[(i, man)] = {"manoeuvre": man, "point": point}
            try:
                cmd = library.commands(man, **point)
                row["on_grid"] = {m: library.value(m, man, **point) for m in CHECK_METRICS}
            except OCPError as exc:
                row.update(status="uncovered", reason=str(exc))
                continue
            tasks[(i, man)] = (problems[man], library.overrides(point), cmd.t, cmd.f)

    def finished(key, outcome) -> None:
        if isinstance(outcome, TaskFailure):
            outcome = {"status": "failed", "reason": outcome.reason}
        rows[key].update(outcome)
        if progress:
            progress({**rows[key], "total": len(tasks)})

    run_tasks(simulate_sample, tasks, finished, options or EngineOptions(), announce)
    return {
        "samples": samples,
        "seed": seed,
        "target_residual_sway_rad": TARGET_SWAY_RAD,
        "summary": {man: summarise(library, rows, man) for man in library.manoeuvres},
        "points": [rows[k] for k in sorted(rows)],
    }


def _quantiles(values) -> dict[str, float | None]:
    values = np.asarray(values, dtype=float)
    if not values.size:
        return dict.fromkeys(QUANTILES)
    return {k: float(np.quantile(values, q)) for k, q in QUANTILES.items()}


def summarise(library: Library, rows: dict, manoeuvre: str) -> dict:
    """Distributions off the grid (samples) and on it (solved grid points)."""
    mine = [r for r in rows.values() if r["manoeuvre"] == manoeuvre]
    done = [r for r in mine if r.get("status") == "simulated"]
    ds = library.dataset.sel(manoeuvre=manoeuvre)
    solved = ds["status"].values == SOLVED
    out = {
        "simulated": len(done),
        "uncovered": sum(r.get("status") == "uncovered" for r in mine),
        "failed": sum(r.get("status") == "failed" for r in mine),
    }
    sway = [r["residual_sway_rad"] for r in done]
    out["within_target"] = int(sum(s <= TARGET_SWAY_RAD for s in sway))
    for m in CHECK_METRICS:
        out[m] = {
            "off_grid": _quantiles([r[m] for r in done]),
            "on_grid": _quantiles(ds[m].values[solved]),
        }
    for m in CHECK_METRICS[1:]:
        ratio = [r[m] / r["on_grid"][m] for r in done if r["on_grid"][m]]
        out[m]["off_over_interpolated_on_grid"] = _quantiles(ratio)
    return out


def check_markdown(report: dict) -> str:
    """Per manoeuvre and metric: min / median / p90 / max off and on the grid."""
    lines = [
        f"{report['samples']} random cranes (seed {report['seed']}); residual-sway target "
        f"{report['target_residual_sway_rad'] * 1e3:g} mrad",
        "",
        "| manoeuvre | metric | where | min | median | p90 | max |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    rows = {r.metric: r for r in ROWS}  # the comparison report's units (mrad, kN·m)
    for man, s in report["summary"].items():
        for m in CHECK_METRICS:
            for where, q in s[m].items():
                ratio = where == "off_over_interpolated_on_grid"
                scale, unit = (1.0, "–") if ratio else (rows[m].scale, rows[m].unit)
                cells = ["—" if v is None else f"{v * scale:.3g}" for v in q.values()]
                name = f"{rows[m].label} [{unit}]"
                lines.append(f"| {man} | {name} | {where} | " + " | ".join(cells) + " |")
        lines.append(
            f"| {man} | within target | {s['within_target']}/{s['simulated']} simulated "
            f"({s['uncovered']} uncovered, {s['failed']} failed) | | | | |"
        )
    return "\n".join(lines) + "\n"
