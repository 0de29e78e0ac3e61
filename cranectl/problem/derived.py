"""Quantities an engineer checks before simulating: periods, frequencies, stretch, speeds."""

from __future__ import annotations

import math

from ..errors import ProblemError
from ..model import build_model, equilibrium
from .parameters import parameter_vector
from .schema import Problem


def derived_quantities(problem: Problem) -> dict[str, tuple[float, str, str]]:
    """Name -> (value, unit, formula) for the problem's crane, without simulating."""
    c, u0 = problem.crane, problem.initial.u0
    s, h = problem.motors.slew, problem.motors.hoist
    out: dict[str, tuple[float, str, str]] = {
        "pendulum_period": (problem.pendulum_period, "s", "2π √(u0/g)"),
        "slew_spring_frequency": (
            math.sqrt(c.C1 * (1 / c.I1 + 1 / c.I3)) / (2 * math.pi),
            "Hz",
            "√(C1 (1/I1 + 1/I3)) / 2π  (two-mass drive)",
        ),
        "rope_frequency": (
            math.sqrt(c.n**2 * c.C2 / c.m) / (2 * math.pi),
            "Hz",
            "√(n² C2 / m) / 2π",
        ),
        "static_rope_stretch": (c.m * c.g / (c.n * c.C2), "m", "m g / (n C2)  (n u − β r)"),
        "slew_synchronous_speed_axis": (s.omega_0 / s.i, "rad/s", "ω01 / i1"),
        "slew_nominal_speed_axis": (s.omega_n / s.i, "rad/s", "ωn1 / i1"),
        "slew_critical_slip": (s.s_cr, "-", "s_n (λ + √(λ² − 1))"),
        "slew_torque_limit_axis": (s.torque_limit_axis, "N m", "i1 η1 M_cr1"),
        "hoist_synchronous_speed_drum": (h.omega_0 / h.i, "rad/s", "ω02 / i2"),
        "hoist_nominal_speed_drum": (h.omega_n / h.i, "rad/s", "ωn2 / i2"),
        "hoist_synchronous_load_speed": (h.omega_0 / h.i * c.r / c.n, "m/s", "ω02 r / (i2 n)"),
        "hoist_critical_slip": (h.s_cr, "-", "s_n (λ + √(λ² − 1))"),
        "hoist_torque_limit_drum": (h.torque_limit_axis, "N m", "i2 η2 M_cr2"),
        "hoist_static_torque_drum": (c.m * c.g * c.r / c.n, "N m", "m g r / n"),
    }
    model = build_model(problem.model)
    p = parameter_vector(problem)
    try:
        st = equilibrium.steady_motion(model, p, u0, [s.f_n, h.f_n])
    except ProblemError:  # e.g. a slew motor weaker than M0: no steady motion at f_n
        nan = math.nan
        st = None
    how = "model equilibrium at f_n" if st else "none: no steady motion at f_n (M0 too large?)"
    out["steady_slew_speed"] = (st.slew_speed if st else nan, "rad/s", how)
    out["steady_lowering_speed"] = (st.lowering_speed if st else nan, "m/s", how)
    sway = "(x_ss − z)/u0 at the model equilibrium" if st else how
    out["steady_centrifugal_sway"] = ((model.state(st.x).x - c.z) / u0 if st else nan, "rad", sway)
    return out
