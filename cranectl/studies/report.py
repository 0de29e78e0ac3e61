"""The engineer's report of a comparison: every file ``cranectl compare`` writes.

Everything printed comes from :class:`cranectl.studies.compare.Comparison` (that is, from
the re-simulated trajectories through :mod:`cranectl.analysis.metrics`); definitions come
from :data:`cranectl.analysis.metrics.DEFINITIONS`. The words and units are
:mod:`.report_content`, the layouts :mod:`.report_md` and :mod:`.report_html`.
"""

from __future__ import annotations

from ..analysis.animation import build_animation
from ..analysis.commandability import commandability
from ..analysis.metrics import DEFINITIONS
from ..analysis.plots import build_figures, render_png
from ..io import json_text
from ..optimal import commands_csv
from ..problem import Problem
from . import report_content as rc
from .compare import LABELS, MAIN, TABLE_METRICS, Comparison
from .report_content import format_value
from .report_html import report_html
from .report_md import report_markdown

__all__ = [
    "FIGURE_GROUPS",
    "comparison_figures",
    "comparison_json",
    "comparison_outputs",
    "console_table",
    "format_value",
    "report_html",
    "report_markdown",
]


def comparison_json(problem: Problem, comp: Comparison) -> dict:
    """Content of ``comparison.json``: the table, machine-readable (SI units)."""
    return {
        "problem": problem.name,
        "strategies": list(comp.strategies),
        "labels": {k: LABELS[k] for k in comp.strategies},
        "final_time_s": comp.final_time,
        "hold_s": float(comp.trajectories["optimal"].t[-1] - comp.final_time),
        "design_rope_length_m": comp.design_rope_length,
        "metrics": comp.table(),
        "commandability": {
            k: commandability(comp.trajectories[k], problem) for k in comp.strategies
        },
        "definitions": {m: DEFINITIONS[m] for m in TABLE_METRICS},
        "verdict": " ".join(rc.verdict(comp)).replace("**", ""),
        "solver": comp.optimal.solver_summary(),
    }


#: Figure groups of a comparison: file prefix, strategies overlaid, figures (None: all).
FIGURE_GROUPS = (
    ("", ("dol", "ramp", "optimal", "robust_optimal"), None),
    (
        "shapers_",
        ("ramp", "s_curve", "zv", "zvd", "ei", "optimal"),
        ("fig6_rope_deviation", "fig7_torques"),
    ),
    (
        "slip_compensated_",
        ("s_curve+sc", "zv+sc", "zvd+sc", "ei+sc", "optimal"),
        ("fig6_rope_deviation", "fig7_torques"),
    ),
)


def comparison_figures(comp: Comparison):
    """``(prefix, label -> trajectory, figure names)`` per group, legible overlays: the
    paper's figures for the three main strategies, the sway and torques per family."""
    for prefix, keys, names in FIGURE_GROUPS:
        group = {LABELS[k]: comp.trajectories[k] for k in keys if k in comp.trajectories}
        if len(group) > 1:
            yield prefix, group, names


def comparison_outputs(problem: Problem, comp: Comparison, animate: bool = True) -> dict:
    """File name -> bytes of everything ``compare`` publishes: the figures (PNG), the
    animation of the main strategies (``load_motion.gif``), ``commands.csv`` (the optimal
    references as breakpoints), ``comparison.json``, ``report.md`` and ``report.html``."""
    files: dict[str, bytes] = {}
    for prefix, group, names in comparison_figures(comp):
        figures = build_figures(group, hold_start=comp.final_time, names=names)
        files.update({f"{prefix}{n}.png": render_png(fig) for n, fig in figures.items()})
    if animate:
        main = {LABELS[k]: comp.trajectories[k] for k in MAIN if k in comp.trajectories}
        files["load_motion.gif"] = build_animation(main, hold_start=comp.final_time)
    images = dict(files)
    files["commands.csv"] = commands_csv(comp.optimal, problem).encode()
    files["comparison.json"] = json_text(comparison_json(problem, comp)).encode()
    files["report.md"] = report_markdown(problem, comp, list(images)).encode()
    files["report.html"] = report_html(problem, comp, images).encode()
    return files


def console_table(comp: Comparison) -> str:
    """The results table for a terminal: plain labels, engineering units, best marked *."""
    rows = rc.table(comp)
    width = max(len(f"{row.label} [{row.unit}]") for row, _ in rows)
    cols = [max(len(k), 7) for k in comp.strategies]
    head = f"{'':{width}s}  " + "  ".join(f"{k:>{w}s}" for k, w in zip(
        comp.strategies, cols, strict=True))  # fmt: skip
    lines = [head]
    for row, cells in rows:
        text = "  ".join(
            f"{(c.text + ('*' if c.best else '')):>{w}s}" for c, w in zip(cells, cols, strict=True)
        )
        lines.append(f"{row.label + ' [' + row.unit + ']':{width}s}  {text}")
    return "\n".join([*lines, "(* best of the row)", "", *rc.verdict(comp)]).replace("**", "")
