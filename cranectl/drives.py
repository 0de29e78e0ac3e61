"""Drive models: asynchronous motors following the Kloss formula, fed by a frequency converter.

Under constant V/f the Kloss curve keeps its breakdown torque and its critical slip *speed*
``Δω_cr = s_cr ω₀`` and shifts along the speed axis with the synchronous speed
``ω₀(f) = ω₀ f / f_n``. With the slip speed ``Δω = ω₀(f) − i ω`` (ω at the mechanism axis)

    M_axis = i η · 2 M_cr Δω Δω_cr / (Δω² + Δω_cr²).

At ``f = f_n`` this is the direct-on-line Kloss formula ``2 M_cr s s_cr / (s² + s_cr²)``
with ``s = Δω/ω₀``; the form has no 1/s singularity. When lowering, the hoist motor runs
above synchronous speed (Δω < 0) and the torque brakes the drum (regeneration).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .problem import Motor

DRIVE_PARAMETERS = ("i", "eta", "M_cr", "omega_0", "domega_cr", "f_n")


def drive_parameter_values(motor: Motor) -> list[float]:
    """Numeric values in the order of :data:`DRIVE_PARAMETERS`."""
    return [motor.i, motor.eta, motor.M_cr, motor.omega_0, motor.s_cr * motor.omega_0, motor.f_n]


def kloss(domega, domega_cr, M_cr):
    """Kloss torque at the motor shaft, ``2 M_cr Δω Δω_cr / (Δω² + Δω_cr²)``."""
    return 2 * M_cr * domega * domega_cr / (domega**2 + domega_cr**2)


def slip_speed(f, omega_axis, d: dict):
    """``Δω = ω₀ f / f_n − i ω`` [rad/s at the motor shaft]."""
    return d["omega_0"] * f / d["f_n"] - d["i"] * omega_axis


def axis_torque(f, omega_axis, d: dict):
    """Torque at the mechanism axis for supply frequency ``f`` [Hz] and axis speed ω."""
    return d["i"] * d["eta"] * kloss(slip_speed(f, omega_axis, d), d["domega_cr"], d["M_cr"])


def supply_frequency(M_axis, omega_axis, d: dict):
    """Supply frequency that makes the motor deliver ``M_axis`` at speed ω (stable branch).

    Inverting ``μ = M/M_cr = 2 δ/(1 + δ²)`` (``δ = Δω/Δω_cr``) on the stable branch |δ| < 1:
    ``δ = μ / (1 + √(1 − μ²))``. Requires ``|M_axis| < i η M_cr``.
    """
    sqrt = ca.sqrt if isinstance(M_axis, (ca.SX, ca.MX)) else np.sqrt
    mu = M_axis / (d["i"] * d["eta"] * d["M_cr"])
    delta = mu / (1 + sqrt(1 - mu**2))
    return (delta * d["domega_cr"] + d["i"] * omega_axis) * d["f_n"] / d["omega_0"]


def motor_dict(motor: Motor) -> dict[str, float]:
    """Numeric drive parameters as a dict (for numpy use of the functions above)."""
    return dict(zip(DRIVE_PARAMETERS, drive_parameter_values(motor), strict=True))


def kloss_slip(motor: Motor, s: float) -> float:
    """Direct-on-line Kloss torque at the motor shaft for slip ``s`` (for checks and tables)."""
    return kloss(s, motor.s_cr, motor.M_cr)
