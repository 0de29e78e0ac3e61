"""The built-in strategies (registered here, once) and the programs of every baseline.

See :mod:`cranectl.simulation.strategies` for the registry and the list of baselines. A
slip-compensated twin runs its base's references rescaled per drive,

    f_sc(t) = f₀ + (f(t) − f₀) (f_end − Δf_ss − f₀) / (f_end − f₀),
    Δf_ss = K s_n f_n M_ss / (i η M_n),

``M_ss`` the drive torque of the steady motion at the final references ``f_end``: the
compensated converter then supplies ``f_end`` in the steady motion, and the crane ends at the
same speeds as every other strategy.
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError
from ..model import equilibrium
from ..model.modes import SwayMode, sway_mode
from ..problem import Setup
from . import shapers
from .programs import SupplyProgram, linear_ramp
from .run import simulator_for
from .strategies import TWIN, Design, Strategy, StrategySpec, register, spec, strategy_keys

#: EI shaper's vibration tolerance.
EI_TOLERANCE = 0.05


def _dol(d: Design) -> np.ndarray:
    return np.repeat(d.linear[:, -1:], len(d.grid), axis=1)


def _ramp(d: Design) -> np.ndarray:
    return d.linear


def _s_curve(d: Design) -> np.ndarray:
    rounding = min(2 * np.pi / d.mode.damped_frequency, 0.5 * d.T)  # at most half the ramp
    f0, f_end = d.linear[0, 0], d.linear[0, -1]
    slew = shapers.s_curve(d.grid, f0, f_end, d.T - rounding, rounding)
    return np.vstack([slew, d.linear[1]])


def _shaper(name: str, w: float, z: float) -> tuple[shapers.Shaper, str]:
    """The shaper ``name`` on the mode ``(ω, ζ)`` and a note on its formulation ('' as
    documented); EI falls back to its fixed-time formulation where the free-time one has no
    solution (a heavily damped mode)."""
    if name != "ei":
        return shapers.SHAPERS[name](w, z), ""
    try:
        return shapers.ei(w, z, EI_TOLERANCE), ""
    except RuntimeError:
        note = (
            f"EI has no free-time design on this mode (ζ = {z:.2f}); designed with its impulses "
            f"at 0, T_d/2, T_d instead (V = {EI_TOLERANCE:g} at the design frequency, a maximum)"
        )
        return shapers.ei_fixed_times(w, z, EI_TOLERANCE), note


def _shaped(name: str):
    def build(d: Design) -> np.ndarray | tuple[np.ndarray, str] | None:
        shaper, note = _shaper(name, d.mode.frequency, d.mode.damping_ratio)
        if shaper.duration >= d.T:
            return None
        ramp = linear_ramp(d.setup.problem, d.setup.f0, d.grid, d.T - shaper.duration)[0]
        refs = np.vstack([shapers.shape(shaper, d.grid, ramp), d.linear[1]])
        return (refs, note) if note else refs

    build.__doc__ = f"{name.upper()}-shaped linear ramp on the identified sway mode."
    return build


register(StrategySpec("dol", "direct-on-line", "switch", "tab:red", _dol))
register(StrategySpec("ramp", "linear ramp", "ramp", "tab:blue", _ramp))
register(StrategySpec("s_curve", "S-ramp", "shaper", "tab:orange", _s_curve, "S-ramp + slip comp."))
for _name, _label, _colour in (
    ("zv", "ZV", "tab:purple"),
    ("zvd", "ZVD", "tab:brown"),
    ("ei", "EI", "tab:pink"),
):
    register(
        StrategySpec(
            _name, f"{_label}-shaped ramp", "shaper", _colour, _shaped(_name),
            f"{_label} + slip comp.",
        )
    )  # fmt: skip
register(StrategySpec("optimal", "optimal", "optimal", "tab:green"))
register(StrategySpec("robust_optimal", "robust optimal", "optimal", "tab:cyan"))


#: The drive configurations a shaper can run on (:func:`drive_configuration`).
CONFIGURATIONS = ("vf", "vf+slip_compensation", "speed")


def drive_configuration(setup: Setup, compensated: bool) -> str:
    """The slewing drive a strategy runs on: ``speed`` (a speed loop), ``vf`` or
    ``vf+slip_compensation``."""
    if setup.problem.motors.slew.control == "speed":
        return "speed"
    return "vf+slip_compensation" if compensated else "vf"


def design_mode(setup: Setup, grid: np.ndarray, T: float, compensated: bool = False) -> SwayMode:
    """The sway mode the shapers are designed for: the tangential load mode of the model
    linearised at the steady motion with the rope length and supply of the linear ramp's run
    at ``T/2`` (:func:`cranectl.model.modes.sway_mode`), on the drive the shaper runs on: the
    model's (V/f or a speed loop), with ``compensated`` the V/f converters' slip
    compensation in the loop (the twins' mode)."""
    linear = linear_ramp(setup.problem, setup.f0, grid, T)
    ramp = SupplyProgram.from_samples(grid, linear)
    tr = simulator_for(setup, grid, slip_compensation=False).run(setup.x0, setup.p, ramp)
    u_mid = float(np.interp(0.5 * T, tr.t, tr["u"]))
    f_mid = np.array([np.interp(0.5 * T, grid, row) for row in linear])
    motors = (setup.problem.motors.slew, setup.problem.motors.hoist)
    comp = tuple(
        m.compensation(m.slip_compensation or 1.0) if compensated and m.control == "vf" else None
        for m in motors
    )
    try:
        return sway_mode(setup.model, setup.p, u_mid, f_mid, comp)
    except (ValueError, ProblemError):  # no steady motion or overdamped: the pendulum alone
        w = float(shapers.pendulum_frequency(u_mid, setup.problem.crane.g))
        return SwayMode(u_mid, float("nan"), w, 0.0, float("nan"), w)


def compensated_end(setup: Setup, f_end: np.ndarray, u_end: float) -> np.ndarray:
    """References ``f_end − Δf_ss`` whose compensated steady supply is ``f_end`` [Hz]."""
    motors = (setup.problem.motors.slew, setup.problem.motors.hoist)
    try:
        tau = equilibrium.steady_motion(setup.model, setup.p, u_end, f_end).tau
    except ProblemError:
        return np.asarray(f_end, dtype=float)
    out = np.array(f_end, dtype=float)
    for k, motor in enumerate(motors):
        c = motor.compensation(motor.slip_compensation or 1.0)
        if c is not None:
            out[k] -= c.gain * c.rated_slip_frequency * tau[k] / c.rated_torque_axis
    return out


def _rescaled(refs: np.ndarray, f_target: np.ndarray) -> np.ndarray:
    f0, f_end = refs[:, :1], refs[:, -1:]
    span = f_end - f0
    safe = np.where(np.abs(span) > 1e-9, span, 1.0)
    scale = np.where(np.abs(span) > 1e-9, (f_target[:, None] - f0) / safe, 1.0)
    return f0 + (refs - f0) * scale


def baseline_strategies(
    setup: Setup, grid: np.ndarray, T: float, mode: SwayMode, twin_mode: SwayMode | None = None
) -> dict[str, Strategy]:
    """Every registered baseline (and twin) for a manoeuvre of length ``T`` on ``grid``.

    ``mode`` is the sway mode of the drive as the model has it, ``twin_mode`` that of the V/f
    drive with slip compensation (:func:`design_mode`; None: ``mode``): each shaper is
    designed on the mode of the drive it runs on. A strategy its builder cannot make here (a
    shaper longer than ``T``; a shaper with no design on this mode; a twin on a
    speed-controlled slewing drive, which has no slip to compensate) is returned with
    ``program=None`` and the reason, so callers show it as left out instead of losing it; one
    built under another formulation carries a ``note``.
    """
    linear = linear_ramp(setup.problem, setup.f0, grid, T)
    design = Design(setup, grid, T, linear, mode)
    twin_design = Design(setup, grid, T, linear, twin_mode or mode)
    speed_loop = setup.problem.motors.slew.control == "speed"
    # The steady torque hardly depends on the rope length (the resistance carries it).
    f_sc = compensated_end(setup, linear[:, -1], mode.rope_length)
    out = {}
    for key in strategy_keys():
        s = spec(key)
        if s.build is None:
            continue
        twin = key.endswith(TWIN)
        name = s.twin_label if twin else s.label
        if twin and speed_loop:
            reason = "slip compensation is a V/f converter's; the slewing drive runs a speed loop"
            out[key] = Strategy(key, name, None, twin, reason)
            continue
        try:
            refs = s.build(twin_design if twin else design)
        except (RuntimeError, ValueError) as exc:  # no design for this crane: say why, go on
            out[key] = Strategy(key, name, None, twin, f"cannot be designed here: {exc}")
            continue
        if refs is None:
            reason = f"its shaper is longer than the {T:.4g} s manoeuvre"
            out[key] = Strategy(key, name, None, twin, reason)
            continue
        refs, note = refs if isinstance(refs, tuple) else (refs, "")
        refs = _rescaled(refs, f_sc) if twin else refs
        out[key] = Strategy(key, name, SupplyProgram.from_samples(grid, refs), twin, note=note)
    return out
