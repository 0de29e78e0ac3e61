"""The verdict and the recommendation of a comparison, computed from its numbers.

The baseline to beat is the best *commandable* one (:attr:`Comparison.best_baseline`: the
least residual sway among the baselines whose re-simulation stays on the motors' stable Kloss
branch with references in the converter's range); a baseline that is not commandable
(direct-on-line: the motor starts at slip 1, far beyond the critical slip) is shown and named
for what it is. The trade-offs (peak sway, torques, energy) are stated where the optimal
manoeuvre loses them, in the manoeuvre's own words (start-up, braking); a ratio or percentage
only against a reference that is not near zero, signs as words (sooner, later, lower).
"""

from __future__ import annotations

import math

from ..problem import Problem
from ..simulation.strategies import spec
from .compare import LABELS, Comparison
from .drive_verdict import best_per_drive
from .report_content import engineering

_KILO = 1e-3
_MILLI = 1e3


#: A reference within this fraction of its row's largest magnitude is near zero: no ratio
#: or percentage against it (the braking's slewing energy, a residual sway at the solver's
#: tolerance), the two values instead.
NEAR_ZERO = 0.05
#: Residual sway below this is nothing an instrument resolves [rad]: no "N× less" against it.
SWAY_RESOLUTION = 1e-5


def _pct(new: float, old: float, scale: float | None = None) -> str:
    """``12 % lower``/``higher`` than ``old``; the values' difference in words when ``old``
    is near zero against ``scale`` (the row's largest magnitude)."""
    scale = abs(old) if scale is None else scale
    if abs(old) <= NEAR_ZERO * scale or old == 0 or new * old < 0:
        return ""  # against ~0, or across a change of sign: the two values say it
    change = 100 * (new - old) / abs(old)
    if abs(change) < 0.5:
        return "about the same"
    return f"{abs(change):.0f} % {'higher' if change > 0 else 'lower'}"


def _against(change: str, who: str) -> str:
    """`` (12 % lower than X)``, `` (about the same as X)``, or nothing (no ``change``)."""
    if not change:
        return ""
    return f" ({change} {'as' if change == 'about the same' else 'than'} {who})"


def _mrad(value: float | None) -> str:
    return "—" if value is None else f"{engineering(value * _MILLI)} mrad"


def _why_not(check: dict) -> str:
    """Why a strategy is not commandable, in an engineer's words."""
    words = {"slew": "slewing", "hoist": "hoist"}
    parts = [
        f"the {words[name]} motor {check[f'max_slip_ratio_{name}']:.1f}×"
        for name in ("slew", "hoist")
        if check[f"max_slip_ratio_{name}"] >= 1
    ]
    if not parts:
        return f"its reference reaches {check['max_reference_Hz']:.4g} Hz, beyond the range"
    return f"{' and '.join(parts)} its critical slip, on the unstable side of the Kloss curve"


def verdict(comp: Comparison) -> list[str]:
    """Sentences: which strategy, by how much against the best commandable baseline, what
    is not commandable, and the trade-offs; saying so where a baseline wins."""
    m = comp.table()
    keys = comp.baselines
    if "optimal" not in comp.strategies or not keys:
        return []
    sway, calm = m["residual_sway_rad"], m["calm_time_s"]
    best = comp.best_baseline
    out = [_headline(comp, best)]
    bad = [k for k in keys if not comp.commandability[k]["commandable"]]
    if bad:
        out.append(
            "Shown for reference, not a command a converter can give: "
            + "; ".join(
                f"{LABELS[k]} ({_mrad(sway[k])}: {_why_not(comp.commandability[k])})" for k in bad
            )
            + "."
        )
    good = [k for k in keys if k not in bad]
    calmed = [k for k in good if calm[k] is not None]
    if calm["optimal"] is not None:
        text = f"The load is calm from t = {engineering(calm['optimal'])} s"
        if calmed:
            first = min(calmed, key=lambda k: calm[k])
            gap = calm[first] - calm["optimal"]
            text += (
                f", {engineering(abs(gap))} s {'sooner' if gap > 0 else 'later'} than the "
                f"first commandable baseline to calm ({LABELS[first]}, "
                f"{engineering(calm[first])} s)."
            )
        out.append(text + ("" if calmed else "; no commandable baseline calms within the run."))
    if best is not None:
        out += _trade_offs(comp, best, good)
    return out + drive_lines(comp, comp.slip)


def _headline(comp: Comparison, best: str | None) -> str:
    sway = comp.table()["residual_sway_rad"]
    if best is None:
        return (
            f"**No baseline is commandable**; the optimal {comp.manoeuvre} leaves "
            f"{_mrad(sway['optimal'])} of residual sway in the hold."
        )
    if sway["optimal"] < sway[best]:
        if sway["optimal"] < SWAY_RESOLUTION:  # a ratio against ~0 says nothing
            less = f" (effectively none: below {_mrad(SWAY_RESOLUTION)}), against"
        else:
            less = f", {sway[best] / sway['optimal']:.0f}× less than"
        return (
            f"**The optimal {comp.manoeuvre} is the one that ends calm**: residual sway "
            f"{_mrad(sway['optimal'])} in the hold{less} the best commandable baseline "
            f"({LABELS[best]}, {_mrad(sway[best])})."
        )
    return (
        f"**A commandable baseline leaves less residual sway than the optimal "
        f"{comp.manoeuvre}**: {LABELS[best]} {_mrad(sway[best])} against "
        f"{_mrad(sway['optimal'])}."
    )


def _trade_offs(comp: Comparison, best: str, good: list[str]) -> list[str]:
    """Peak sway, torques and energy of the optimal against the best commandable baseline."""
    m = comp.table()
    peak, torque = m["peak_sway_rad"], m["peak_elastic_torque_slew_Nm"]
    drive, energy = m["peak_drive_torque_slew_Nm"], m["energy_slew_J"]
    out = []
    calmest = min(good, key=lambda k: peak[k])
    text = (
        f"Peak sway during the manoeuvre: {_mrad(peak['optimal'])} against "
        f"{_mrad(peak[best])} for {LABELS[best]}"
    )
    if peak[calmest] < peak["optimal"]:
        text += f"; **{LABELS[calmest]} swings least on the way ({_mrad(peak[calmest])})**"
    out.append(text + ".")
    low = min(good, key=lambda k: torque[k])
    text = (
        f"Peak slewing elastic torque {engineering(torque['optimal'] * _KILO)} kN·m"
        f"{_against(_pct(torque['optimal'], torque[best]), LABELS[best])}, peak drive torque "
        f"{engineering(drive['optimal'] * _KILO)} kN·m"
        f"{_against(_pct(drive['optimal'], drive[best]), LABELS[best])}"
    )
    if torque[low] < torque["optimal"]:
        text += (
            f"; **{LABELS[low]} has the lowest elastic peak ({engineering(torque[low] * _KILO)} "
            f"kN·m)** and leaves {_mrad(m['residual_sway_rad'][low])} in the hold"
        )
    out.append(text + ".")
    if "ramp" in m["energy_slew_J"]:
        scale = max(abs(v) for v in energy.values() if v is not None)
        change = _pct(energy["optimal"], energy["ramp"], scale)
        ramp = f"the linear ramp's {engineering(energy['ramp'] * _KILO)} kJ"
        out.append(
            f"Slewing energy over the run: {engineering(energy['optimal'] * _KILO)} kJ"
            + (_against(change, ramp) if change else f", against {ramp}")
            + "."
        )
    return out


def recommendation(comp: Comparison) -> str:
    """One paragraph: what to load into the converters, and the fallback with its cost."""
    best = comp.best_baseline
    if "optimal" not in comp.strategies or best is None:
        return ""
    m, mode = comp.table(), comp.design
    sway, calm, torque = m["residual_sway_rad"], m["calm_time_s"], m["peak_elastic_torque_slew_Nm"]
    opt_ok = comp.commandability["optimal"]["commandable"]
    text = (
        "**Recommendation**: load `commands.csv` (the optimal references as breakpoints of "
        "piecewise-linear ramps) into the slewing and hoist converters"
        + ("" if opt_ok else " (note: its re-simulation leaves the commandable range)")
        + ". If a converter cannot take a reference table, set the "
        f"{LABELS[best]} designed on the identified sway mode (ω = "
        f"{mode.frequency:.3g} rad/s, ζ = {mode.damping_ratio:.2f} at u = "
        f"{mode.rope_length:.3g} m): it costs {_mrad(sway[best])} of residual sway against "
        f"{_mrad(sway['optimal'])}"
    )
    if calm[best] is None:
        text += ", a load that is not calm within the run"
    elif calm["optimal"] is not None:
        gap = calm[best] - calm["optimal"]
        text += f", calm {engineering(abs(gap))} s {'later' if gap > 0 else 'sooner'}"
    return (
        text
        + (
            f", with a peak slewing elastic torque of {engineering(torque[best] * _KILO)} kN·m "
            f"against {engineering(torque['optimal'] * _KILO)}."
        )
        + uncertain_motor_advice(comp, comp.slip)
    )


def shaper_design(comp: Comparison, problem: Problem) -> dict:
    """``comparison.json``'s ``shaper_design``: the identified mode the shapers are set on,
    for comparison the rope's damping of the pendulum alone, ``b / (2 m u √(g u))``, and
    ``by_drive``: each drive configuration's design (mode, and which strategies use it)."""
    mode, c = comp.design, problem.crane
    u = mode.rope_length
    return {
        "rope_length_m": mode.rope_length,
        "slew_speed_rad_s": mode.slew_speed,
        "frequency_rad_s": mode.frequency,
        "damping_ratio": mode.damping_ratio,
        "damped_frequency_rad_s": mode.damped_frequency,
        "tangential_share": mode.tangential_share,
        "pendulum_frequency_rad_s": mode.pendulum_frequency,
        "pendulum_damping_ratio": c.b / (2 * c.m * u * math.sqrt(c.g * u)),
        "by_drive": {
            config: {
                "frequency_rad_s": m.frequency,
                "damping_ratio": m.damping_ratio,
                "damped_frequency_rad_s": m.damped_frequency,
                "rope_length_m": m.rope_length,
                "strategies": list(keys),
            }
            for config, (m, keys) in comp.designs.items()
        },
    }


def drive_lines(comp: Comparison, slip: dict) -> list[str]:
    """Sentences: each drive's design and best shaper; the slip's effect, measured."""
    sway = comp.table()["residual_sway_rad"]
    out = []
    names = {"vf": "V/f", "vf+slip_compensation": "V/f with slip compensation",
             "speed": "a speed loop"}  # fmt: skip
    parts = []
    for config, best in best_per_drive(comp.designs, comp.metrics, comp.commandability).items():
        mode = comp.designs[config][0]
        parts.append(
            f"on {names[config]} the shapers are designed on ω = {mode.frequency:.3g} rad/s, "
            f"ζ = {mode.damping_ratio:.2f} and the best is {LABELS[best]} ({_mrad(sway[best])})"
        )
    if parts:
        out.append("**Per drive**: " + "; ".join(parts) + ".")
    if not slip:
        return out
    e = max(abs(x) for x in slip[next(iter(slip))]["error"])
    worst = {k: max(v["residual_sway_rad"]) for k, v in slip.items()}
    text = (
        f"**The slewing motor's slip** (rotor resistance ±{e:.0%}, a cold against a hot motor): "
        + "; ".join(
            f"{LABELS[k]} {' / '.join(engineering(v * 1e3) for v in c['residual_sway_rad'])} mrad"
            for k, c in slip.items()
        )
        + f" at {-e:+.0%} / 0 / {e:+.0%}".replace("-", "−")
    )
    shapers = [k for k in slip if spec(k).family != "optimal"]
    beaten = [
        (k, e_k)
        for k in shapers
        for e_k, v, o in zip(
            slip[k]["error"], slip[k]["residual_sway_rad"], slip["optimal"]["residual_sway_rad"],
            strict=True,
        )
        if v < o
    ]  # fmt: skip
    if beaten:
        k, e_k = beaten[0]
        text += (
            f"; **at {e_k:+.0%} {LABELS[k]} beats the nominal optimal commands** "
            f"({worst['optimal'] * 1e3:.3g} mrad at worst)"
        )
    out.append(text + ".")
    return out


def uncertain_motor_advice(comp: Comparison, slip: dict) -> str:
    """Where the motor's slip is uncertain: the robust commands and their nominal cost (a
    robust OCP is offered for start-ups only)."""
    if "optimal" not in slip or comp.kind != "startup":
        return ""
    e = max(abs(x) for x in slip["optimal"]["error"])
    worst = max(slip["optimal"]["residual_sway_rad"])
    if "robust_optimal" not in slip:
        return (
            f" If the slewing motor's slip is uncertain (the nominal commands leave up to "
            f"{_mrad(worst)} over ±{e:.0%}), solve the robust start-up with "
            "`optimal.robust.slip` (as problems/paper_startup_robust.yaml does)."
        )
    m = comp.table()
    torque = m["peak_elastic_torque_slew_Nm"]
    robust = max(slip["robust_optimal"]["residual_sway_rad"])
    return (
        f" **Where the slewing motor's slip is uncertain** (±{e:.0%}), load the robust "
        f"commands ({LABELS['robust_optimal']}): at worst {_mrad(robust)} against the nominal "
        f"commands' {_mrad(worst)}; what they cost on the nominal crane: "
        f"{_mrad(m['residual_sway_rad']['robust_optimal'])} of residual sway against "
        f"{_mrad(m['residual_sway_rad']['optimal'])}, peak slewing elastic torque "
        f"{torque['robust_optimal'] / 1e3:.3g} kN·m against {torque['optimal'] / 1e3:.3g}."
    )
