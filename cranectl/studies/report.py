"""The engineer's report of a comparison: every file ``cranectl compare`` writes.

Everything printed comes from :class:`cranectl.studies.compare.Comparison` (that is, from
the re-simulated trajectories through :mod:`cranectl.analysis.metrics`); definitions come
from :data:`cranectl.analysis.metrics.DEFINITIONS`. The words and units are
:mod:`.report_content`, the layouts :mod:`.report_md` and :mod:`.report_html`.
"""

from __future__ import annotations

from ..analysis.animation import build_animation
from ..analysis.plots import build_figures, render_png
from ..io import json_text
from ..optimal import commands_csv
from ..problem import Problem
from ..simulation import strategies as registry
from . import report_content as rc
from . import verdict as vd
from .compare import DEFINITIONS, LABELS, MAIN, TABLE_METRICS, Comparison
from .report_content import format_value
from .report_html import report_html
from .report_md import report_markdown

__all__ = [
    "figure_groups",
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
        "shaper_design": vd.shaper_design(comp, problem),
        "slip_sensitivity": comp.slip,
        "left_out": dict(comp.left_out),
        "design_notes": dict(comp.notes),
        "metrics": comp.table(),
        "commandability": {k: comp.commandability[k] for k in comp.strategies},
        "best_baseline": comp.best_baseline,
        "definitions": {m: DEFINITIONS[m] for m in TABLE_METRICS},
        "verdict": " ".join(vd.verdict(comp)).replace("**", ""),
        "recommendation": vd.recommendation(comp).replace("**", ""),
        "solver": comp.optimal.solver_summary(),
    }


#: The figures the shaper families get (the main group gets all).
FAMILY_FIGURES = ("fig6_rope_deviation", "fig7_torques")


def figure_groups(keys) -> tuple[tuple[str, tuple[str, ...], tuple[str, ...] | None], ...]:
    """Figure groups of the strategies ``keys``, from their registered families: file prefix,
    keys overlaid, figures (None: all). Main group: switch, ramp and optimal strategies;
    ``shapers_``: the shapers against the linear ramp and optimal; ``slip_compensated_``:
    every twin against optimal. Every key lands in at least one group."""
    family = {k: registry.spec(k).family for k in keys}
    twins = tuple(k for k in keys if registry.is_twin(k))
    plain = [k for k in keys if k not in twins]
    optimal = tuple(k for k in plain if family[k] == "optimal")
    main = tuple(k for k in plain if family[k] in ("switch", "ramp", "optimal"))
    ramps = tuple(k for k in plain if family[k] == "ramp")
    shaped = tuple(k for k in plain if family[k] == "shaper")
    return (
        ("", main, None),
        ("shapers_", ramps + shaped + optimal[:1], FAMILY_FIGURES),
        ("slip_compensated_", twins + optimal[:1], FAMILY_FIGURES),
    )


def comparison_figures(comp: Comparison):
    """``(prefix, label -> trajectory, figure names)`` per group, legible overlays: the
    paper's figures for the main strategies, the sway and torques per family."""
    for prefix, keys, names in figure_groups(comp.strategies):
        group = {LABELS[k]: comp.trajectories[k] for k in keys}
        if len(group) > 1 or (group and not prefix):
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
    words = [*vd.verdict(comp), "", vd.recommendation(comp)]
    return "\n".join([*lines, "(* best of the row)", "", *words]).replace("**", "")
