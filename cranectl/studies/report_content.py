"""What the comparison report says, independent of its format (Markdown or HTML).

Every number comes from :class:`cranectl.studies.compare.Comparison` (the re-simulated
trajectories through :mod:`cranectl.analysis.metrics`); this module only chooses labels,
engineering units and words, and computes the verdict from the numbers.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from ..analysis.metrics import CALM_SWAY
from ..problem import Problem
from ..problem.reference import key_rows
from ..problem.validation import calibration_warning
from .compare import LABELS, MAIN, Comparison


class Row(NamedTuple):
    """A row of the results table: metric, plain label, unit, factor from SI, whether lower
    is better (``None``: not a figure of merit, no best marked)."""

    metric: str
    label: str
    unit: str
    scale: float
    lower_is_better: bool | None


#: The results table, in order (every metric of :data:`compare.TABLE_METRICS`).
ROWS: tuple[Row, ...] = (
    Row("residual_sway_rad", "residual sway in the hold", "mrad", 1e3, True),
    Row("calm_time_s", f"calm from (sway ≤ {CALM_SWAY * 1e3:g} mrad, speed steady)", "s", 1, True),
    Row("peak_sway_rad", "peak sway", "mrad", 1e3, True),
    Row("peak_elastic_torque_slew_Nm", "peak slewing elastic torque", "kN·m", 1e-3, True),
    Row("dynamic_factor_slew", "dynamic factor (elastic / rigid-link torque)", "–", 1, True),
    Row("peak_drive_torque_slew_Nm", "peak slewing drive torque", "kN·m", 1e-3, True),
    Row("steady_elastic_torque_slew_Nm", "steady slewing elastic torque", "kN·m", 1e-3, None),
    Row("peak_elastic_torque_hoist_Nm", "peak hoist rope torque at the drum", "kN·m", 1e-3, True),
    Row("peak_power_slew_W", "peak slewing power", "kW", 1e-3, True),
    Row("energy_slew_J", "slewing energy, whole run", "kJ", 1e-3, True),
    Row("energy_hoist_J", "hoist energy, whole run (negative: regenerated)", "kJ", 1e-3, None),
    Row("final_time_s", "end of the manoeuvre", "s", 1, None),
    Row("final_speed_slew_rad_s", "final column speed (the same manoeuvre)", "rad/s", 1, None),
    Row("max_slip_ratio_slew", "peak slewing slip / critical slip (≥ 1: not commandable)", "–", 1,
        None),
)  # fmt: skip


def format_value(value: float | None) -> str:
    """A cell in SI units: 4 significant digits, '—' for a time never reached."""
    if value is None:
        return "—"
    if value != 0 and (abs(value) >= 1e5 or abs(value) < 1e-3):
        return f"{value:.3e}"
    return f"{value:.4g}"


def engineering(value: float | None, digits: int = 3) -> str:
    """A value already in engineering units: ``digits`` significant digits, no exponent
    down to 1e-3, a true minus sign, '—' for None."""
    if value is None or not math.isfinite(value):
        return "—"
    if value == 0:
        return "0"
    magnitude = math.floor(math.log10(abs(float(f"{value:.{digits - 1}e}"))))  # 0.9996 -> 1.00
    if magnitude < -3:
        text = f"{value:.{digits - 1}e}"
    else:
        decimals = max(digits - 1 - magnitude, 0)
        text = f"{value:.{decimals}f}"
    return text.replace("-", "−")


class Cell(NamedTuple):
    text: str
    best: bool


def table(comp: Comparison) -> list[tuple[Row, list[Cell]]]:
    """Rows of the results table: cells in engineering units, the best per row marked
    only where one strategy is best (none where two or more tie within :data:`TIE`)."""
    out = []
    metrics = comp.table()
    for row in ROWS:
        values = [metrics[row.metric][s] for s in comp.strategies]
        texts = [engineering(_zeroed(v, values) * row.scale) if v is not None else "—"
                 for v in values]  # fmt: skip
        best = _best(values, texts, row.lower_is_better)
        out.append((row, [Cell(text, k in best) for k, text in enumerate(texts)]))
    return out


#: Values within this fraction of the best tie with it (below the printed 3 digits: noise).
TIE = 5e-3


#: A value below this fraction of its row's largest magnitude prints as 0 (rounding noise:
#: the braking's steady elastic torque, 3e-18 kN·m).
NOISE = 1e-6


def _zeroed(value: float, values: list[float | None]) -> float:
    scale = max(abs(v) for v in values if v is not None)
    return 0.0 if abs(value) < NOISE * scale else value


def _best(values: list[float | None], texts: list[str], lower: bool | None) -> set[int]:
    known = [k for k, v in enumerate(values) if v is not None]
    if lower is None or len(known) < 2:
        return set()
    if min(values[k] for k in known) < 0 < max(values[k] for k in known):
        return set()  # signs differ (energy fed back on braking): "lower" is not "better"
    pick = min if lower else max
    top = values[pick(known, key=lambda k: values[k])]
    best = {k for k in known if abs(values[k] - top) <= TIE * abs(top)}
    return best if len(best) == 1 else set()


def setup_lines(problem: Problem, comp: Comparison) -> list[str]:
    """The run's set-up in a few lines: manoeuvre, hold, crane, shaper design."""
    c, s, h = problem.crane, problem.motors.slew, problem.motors.hoist
    hold = float(comp.trajectories["optimal"].t[-1] - comp.final_time)
    word = comp.manoeuvre
    rated = (s.i * s.eta * s.M_n / 1e3, h.i * h.eta * h.M_n / 1e3)
    recalibrate = calibration_warning(problem)
    warning = [f"**Calibration warning**: {recalibrate}."] if recalibrate else []
    return warning + [
        f"**Manoeuvre**: {word} in {comp.final_time:g} s (every strategy but direct-on-line, "
        f"which switches at t = 0), then a hold of {hold:.1f} s "
        f"({hold / problem.pendulum_period:.1f} pendulum periods) with the references held; "
        f"run length {comp.final_time + hold:.1f} s.",
        f"**Crane**: load {c.m:g} kg on {problem.initial.u0:g} m of rope ({c.n:g} falls), "
        f"outreach {c.z:g} m, pendulum period {problem.pendulum_period:.2f} s; slewing motor "
        f"{rated[0]:.1f} kN·m rated at the column, hoist motor {rated[1]:.2f} kN·m at the drum.",
        f"**Baselines**: shapers and S-ramp designed on the sway mode identified on the "
        f"linearised crane at mid-manoeuvre (rope length {comp.design_rope_length:.2f} m, "
        f"ω = {comp.design.frequency:.3g} rad/s, ζ = {comp.design.damping_ratio:.2f}, drive "
        "coupling included); “+ slip comp.”: the converter's slip compensation on, the "
        "references rescaled so the crane ends at the same speed as the others; "
        + _commandable_words(comp),
        *[f"**{LABELS[k]}**: {note}." for k, note in comp.notes.items()],
        *[f"**Left out, {LABELS[k]}**: {why}." for k, why in comp.left_out.items()],
    ]


def footer(problem: Problem) -> str:
    """The report's last line: the problem and the drives as they were simulated (every
    strategy but direct-on-line runs on the converters; the file's own description may
    speak of the paper's direct-on-line start)."""
    drives = []
    for name, word in (("slew", "slewing"), ("hoist", "hoist")):
        m = getattr(problem.motors, name)
        feed = (
            "a speed-controlled converter"
            if getattr(m, "control", "") == "speed"
            else ("a V/f converter")
        )
        sc = f", slip compensation K = {m.slip_compensation:g}" if m.slip_compensation else ""
        drives.append(
            f"{word}: induction motor (Kloss, {m.M_n / 1e3:.3g} kN·m rated) on {feed}{sc}"
        )
    return (
        f"problem {problem.name}; drives: {'; '.join(drives)}; direct-on-line is the motors "
        "switched onto the mains, shown as the paper's baseline"
    )


def _commandable_words(comp: Comparison) -> str:
    bad = [LABELS[k] for k in comp.strategies if not comp.commandability[k]["commandable"]]
    text = "every strategy is commandable (stable Kloss branch, references in range)"
    if bad:
        text = f"not commandable: {', '.join(bad)}; the others are"
    return text + "."


def solver_line(comp: Comparison) -> str:
    s = comp.optimal.solver_summary()
    return (
        f"Optimal control problem: {s['status']} in {s['iterations']} iterations on "
        f"N = {s['intervals']} intervals (build {s['build_time_s']:.2f} s, solve "
        f"{s['solve_time_s']:.2f} s); its references re-simulated by the problem's integrator "
        f"agree with the collocation states to {s['max_relative_deviation']:.1e} of each "
        "state's range. Every number in this report comes from those re-simulations."
    )


#: Figure stem -> (title, what to see). Commands first: they are the deliverable.
CAPTIONS = {
    "commands": (
        "Drive commands",
        "converter references f1, f2 and the torques they produce at the axes. The optimal "
        "reference is piecewise linear (commands.csv lists its breakpoints); its last seconds "
        "carry the ripple that cancels the load's swing.",
    ),
    "load_motion": (
        "The load seen from above and from the side",
        "its offset from the boom tip in the boom's frame (left) and the rope seen along the "
        "boom (right), at 4× real time.",
    ),
    "fig6_rope_deviation": (
        "Sway of the load",
        "rope deviation ν and its rates. Look at the shaded hold: a flat curve is a calm load.",
    ),
    "fig7_torques": (
        "Slewing torques",
        "(a) drive torque M1, (b) elastic torque in the transmission. Direct-on-line peaks at "
        "the motor's breakdown torque; the optimal start-up holds a plateau instead.",
    ),
    "fig4_column": (
        "Slewing column",
        "column speed and acceleration (paper Fig. 4): how soon each reaches steady slewing.",
    ),
    "fig2_drive_speeds": (
        "Drive speeds",
        "paper Fig. 2: the slewing drive's oscillation and the hoist drum's rise.",
    ),
    "fig3_drive_accelerations": (
        "Drive accelerations",
        "paper Fig. 3. A curve off the scale is named in the panel.",
    ),
    "fig5_load_radial": ("Radial motion of the load", "paper Fig. 5: the centrifugal swing."),
    "fig8_power": ("Slewing drive power", "P1 = M1 α̇ (paper Fig. 8)."),
}

_GROUP_WORDS = {
    "shapers_": "shaped ramps (ZV, ZVD, EI, S-ramp) against the linear ramp and optimal",
    "slip_compensated_": "the same shapers with slip compensation, against optimal",
}


def figure_order(names: list[str]) -> list[str]:
    """Figure files in report order: the main group's in :data:`CAPTIONS` order, then the
    families."""
    stems = list(CAPTIONS)

    def rank(name: str) -> tuple[int, int]:
        stem = name.rsplit(".", 1)[0]
        prefix = next((p for p in _GROUP_WORDS if stem.startswith(p)), "")
        base = stem[len(prefix) :]
        group = 0 if not prefix else 1 + list(_GROUP_WORDS).index(prefix)
        return group, stems.index(base) if base in stems else len(stems)

    return sorted(names, key=rank)


def _calm_words(comp: Comparison) -> str:
    """When each animated strategy's load is calm, from the table (not a fixed sentence)."""
    calm = comp.table()["calm_time_s"]
    parts = [
        f"{LABELS[k]} {'never within the run' if calm[k] is None else f'from {calm[k]:.3g} s'}"
        for k in MAIN
        if k in calm
    ]
    return f" Calm (sway ≤ {CALM_SWAY * 1e3:g} mrad, speed steady): {'; '.join(parts)}."


def captions(names: list[str], comp: Comparison | None = None) -> list[tuple[str, str]]:
    """``(file, "Figure k. Title: what to see")`` in report order. A family's figure does
    not plot direct-on-line, so its caption does not mention it; the animation's caption
    says when each of its loads is calm (``comp``)."""
    out = []
    for k, name in enumerate(figure_order(names), start=1):
        stem = name.rsplit(".", 1)[0]
        prefix = next((p for p in _GROUP_WORDS if stem.startswith(p)), "")
        title, what = CAPTIONS.get(stem[len(prefix) :], (stem.replace("_", " "), ""))
        if stem == "load_motion" and comp is not None:
            what += _calm_words(comp)
        if prefix:
            what = ". ".join(s for s in what.split(". ") if "irect-on-line" not in s)
            what = what if what.endswith(".") else what + "."
            title = f"{title}, {_GROUP_WORDS[prefix]}"
        elif stem[len(prefix) :] in CAPTIONS and stem != "load_motion":
            title = f"{title} ({', '.join(LABELS[k] for k in MAIN)})"
        out.append((name, f"Figure {k}. {title}: {what}".rstrip(": ")))
    return out


#: Parameter groups of the report: title, key prefixes.
PARAMETER_GROUPS = (
    ("Crane", ("crane.", "initial.")),
    ("Motors and converters", ("motors.",)),
    ("Optimal control problem", ("optimal.",)),
    ("Model and simulation", ("model.", "simulation.")),
)


def _number(value) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if float(value).is_integer() and abs(value) < 1e15:
        return f"{int(value)}"
    return f"{value:.6g}"


def pretty_unit(unit: str) -> str:
    """Schema units for reading: ``kg m^2`` -> ``kg·m²``, ``N m/rad`` -> ``N·m/rad``."""
    text = unit.replace("^2", "²").replace(" m", "·m").replace(" s", "·s")
    return "" if text in ("-", "") else text


def parameter_tables(problem: Problem) -> list[tuple[str, list[tuple[str, str, str, str]]]]:
    """``(group, [(key, value, unit, meaning)])`` for every set value of the problem."""
    values = _flatten(dataclasses.asdict(problem))
    meta = {r.key: r for r in key_rows()}
    groups = []
    for title, prefixes in PARAMETER_GROUPS:
        rows = [
            (key, _number(value), pretty_unit(meta[key].unit if key in meta else ""),
             meta[key].doc if key in meta else "")
            for key, value in values.items()
            if key.startswith(prefixes) and value is not None and value != {}
        ]  # fmt: skip
        groups.append((title, rows))
    return groups


def _flatten(node, prefix: str = "") -> dict:
    if isinstance(node, dict) and node and not prefix.endswith(("ipopt", "solver_options")):
        out = {}
        for key, value in node.items():
            out.update(_flatten(value, f"{prefix}.{key}" if prefix else key))
        return out
    return {prefix: node}
