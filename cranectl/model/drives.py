"""Drive models: asynchronous motors following the Kloss formula, fed by a frequency converter.

Under constant V/f the Kloss curve keeps its breakdown torque and its critical slip *speed*
``Δω_cr = s_cr ω₀`` and shifts along the speed axis with the synchronous speed
``ω₀(f) = ω₀ f / f_n``. With the slip speed ``Δω = ω₀(f) − i ω`` (ω at the mechanism axis)

    M_axis = i η · 2 M_cr Δω Δω_cr / (Δω² + Δω_cr²).

At ``f = f_n`` this is the direct-on-line Kloss formula ``2 M_cr s s_cr / (s² + s_cr²)``
with ``s = Δω/ω₀``; the form has no 1/s singularity. When lowering, the hoist motor runs
above synchronous speed (Δω < 0) and the torque brakes the drum (regeneration).

A speed-controlled (vector) converter instead closes a PI loop on the motor speed and
delivers the torque it demands through its current loop (:func:`speed_loop_rates`); its
reference is a speed, given in the converter's frequency units (``ω_ref = ω₀ f/f_n`` at the
motor shaft: 50 Hz is the synchronous speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

#: Numeric drive parameters, in the order the model's parameter vector holds them: the
#: Kloss motor and its gearing, then the speed loop of a speed-controlled converter
#: (:func:`speed_loop_rates`; unused under V/f).
DRIVE_PARAMETERS = (
    "i", "eta", "M_cr", "omega_0", "domega_cr", "f_n", "omega_c", "zeta_c", "M_max", "tau_c"
)  # fmt: skip

#: How a converter drives its motor: ``vf`` (constant V/f, the Kloss curve moved along the
#: speed axis by the supply frequency) or ``speed`` (a vector drive's PI speed loop).
CONTROLS = ("vf", "speed")
#: The states a speed-controlled motor adds (suffix 1: slew, 2: hoist): the PI integrator
#: ``ξ`` and the torque ``M_c`` the current loop delivers, both at the motor shaft [N m].
SPEED_STATES = ("xi", "M_c")


def nominal_slip(omega_0: float, omega_n: float) -> float:
    """Nominal slip ``s_n = (ω₀ − ω_n)/ω₀``."""
    return (omega_0 - omega_n) / omega_0


def critical_slip(s_n: float, lam: float) -> float:
    """Critical slip of the Kloss curve, ``s_cr = s_n (λ + √(λ² − 1))``.

    From ``M(s_n) = M_n`` with ``M_cr/M_n = λ``: ``λ = (s_n² + s_cr²)/(2 s_n s_cr)``,
    solved on the branch ``s_cr > s_n``.
    """
    return s_n * (lam + math.sqrt(lam * lam - 1.0))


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


def slip_ratio(f, omega_axis, d: dict):
    """Slip speed over the critical slip speed, ``Δω/Δω_cr`` (``|·| < 1``: stable branch)."""
    return slip_speed(f, omega_axis, d) / d["domega_cr"]


@dataclass(frozen=True)
class SlipCompensation:
    r"""V/f slip compensation of a converter, set up on the motor's nameplate.

    The converter raises its output frequency by the slip it estimates from the motor
    torque, linearly from the rated point, through a first-order filter (the torque
    estimate from the current is filtered in every real drive; without the filter the
    loop would be algebraic, with a loop gain above one):

    .. math:: f_{supply} = f_{ref} + \Delta f, \qquad
              \tau_c \dot{\Delta f} = K s_n f_n \frac{M_{axis}}{i \eta M_n} - \Delta f.

    The estimate is exact at no load and at the rated torque ``M_n``; elsewhere the speed
    keeps the Kloss curve's deviation from a straight line,
    ``Δω(M) − (M/M_n) s_n ω₀`` at the motor shaft (``K = 1``).

    Attributes
    ----------
    gain
        ``K`` in [0, 1]: 1 compensates the rated slip fully.
    time_constant
        ``τ_c`` [s] of the torque-estimate filter.
    rated_slip_frequency
        ``s_n f_n`` [Hz].
    rated_torque_axis
        ``i η M_n`` [N m]: the rated torque at the mechanism axis.
    """

    gain: float
    time_constant: float
    rated_slip_frequency: float
    rated_torque_axis: float

    def rate(self, delta_f, M_axis):
        """``d Δf / dt`` for the present compensation ``Δf`` [Hz] and axis torque [N m]."""
        target = self.gain * self.rated_slip_frequency * M_axis / self.rated_torque_axis
        return (target - delta_f) / self.time_constant


def speed_reference(f, d: dict):
    """The motor-shaft speed a speed reference ``f`` [Hz] asks for, ``ω₀ f / f_n`` [rad/s]."""
    return d["omega_0"] * f / d["f_n"]


def speed_loop_gains(inertia_axis, d: dict):
    r"""PI gains ``(K_p, K_i)`` at the motor shaft from the loop's bandwidth and damping.

    The rule (the symmetric design of a drive engineer on the motor side alone): with the
    drive inertia ``I`` at the mechanism axis (motor, gears; the spring to the load is a
    disturbance for the loop), ``I α̈ = i η M_c`` and ``M_c = K_p (ω_ref − i α̇) + K_i ∫…``
    give the closed loop

    .. math:: I s^2 + i^2 η K_p s + i^2 η K_i = I (s^2 + 2 ζ_c ω_c s + ω_c^2),
              \qquad K_p = \frac{2 ζ_c ω_c I}{i^2 η}, \quad K_i = \frac{ω_c^2 I}{i^2 η}.

    ``ω_c`` is set well above the transmission's elastic mode (the default 40 rad/s is 4x the
    paper's slewing transmission, ``√(C₁/I₁ + C₁/(I₃ + m z²))`` = 9.7 rad/s), so the loop holds
    the motor speed and the column swings on the spring behind it; the current loop
    (``τ_c``, a few ms) is far faster still.
    """
    k = inertia_axis / (d["i"] ** 2 * d["eta"])
    return 2 * d["zeta_c"] * d["omega_c"] * k, d["omega_c"] ** 2 * k


#: The torque limiter is the identity up to this fraction of ``M_max`` (:func:`soft_limit`).
LIMIT_KNEE = 0.8


def soft_limit(demand, limit, knee: float = LIMIT_KNEE):
    r"""A torque limiter an optimiser can differentiate (twice continuously):

    .. math:: S(D) = D \ (|D| ≤ a M), \qquad
              S(D) = \operatorname{sign} D \, [a M + (1 − a) M \tanh\frac{|D| − a M}{(1 − a) M}]
              \ (|D| > a M),

    with ``a`` = ``knee`` and ``M`` = ``limit``: exact below the knee (a PI's steady state has
    no error there), ``|S| < M`` always, value, slope and curvature continuous at the knee.
    """
    symbolic = isinstance(demand, (ca.SX, ca.MX))
    tanh, fabs = (ca.tanh, ca.fabs) if symbolic else (np.tanh, np.abs)
    sign = ca.sign if symbolic else np.sign
    a = knee * limit
    band = (1.0 - knee) * limit
    outer = sign(demand) * (a + band * tanh((fabs(demand) - a) / band))
    if symbolic:
        return ca.if_else(fabs(demand) <= a, demand, outer)
    return np.where(fabs(demand) <= a, demand, outer)


def speed_loop_rates(f, omega_axis, xi, M_c, inertia_axis, d: dict):
    r"""``(ξ̇, Ṁ_c)`` of the speed loop, and its limited torque demand.

    .. math::
        e &= ω_{ref} − i ω, \qquad D = K_p e + ξ, \qquad S = \operatorname{lim}(D), \\
        \dot ξ &= K_i e + \frac{K_i}{K_p}(S − D), \qquad τ_c \dot M_c = S − M_c.

    The torque limit ``M_max`` (a multiple of the rated torque, below breakdown) is the smooth
    :func:`soft_limit`, so an optimiser can differentiate it; the integrator is kept from
    winding up by back-calculation with the tracking time ``K_p/K_i`` (the integral time),
    silent below the limiter's knee. The motor delivers ``M_c`` (field-oriented control: the
    converter sets the slip the torque needs), ``i η M_c`` at the mechanism axis.
    """
    K_p, K_i = speed_loop_gains(inertia_axis, d)
    e = speed_reference(f, d) - d["i"] * omega_axis
    demand = K_p * e + xi
    limited = soft_limit(demand, d["M_max"])
    return K_i * e + K_i / K_p * (limited - demand), (limited - M_c) / d["tau_c"], limited


def holding_loop_states(M_axis, d: dict):
    """``(ξ, M_c)`` of a speed loop in steady state delivering ``M_axis`` at the mechanism axis
    (``e = 0``: the integrator holds the demand, ``ξ = M_c``, below the limiter's knee).

    Raises ``ValueError`` for a torque beyond the knee (the loop then cannot hold its speed).
    """
    M_c = M_axis / (d["i"] * d["eta"])
    if abs(M_c) > LIMIT_KNEE * d["M_max"]:
        raise ValueError(
            f"the speed loop cannot hold {M_c:.4g} N m at its motor (its torque limit "
            f"{d['M_max']:.4g} N m, linear up to {LIMIT_KNEE:g} of it)"
        )
    return M_c, M_c


def field_oriented_slip(M_c, d: dict):
    """The slip ratio ``Δω/Δω_cr`` at which the Kloss motor delivers ``M_c`` (its stable
    branch, ``δ = μ/(1 + √(1 − μ²))``, ``μ = M_c/M_cr``): what a vector drive runs it at."""
    sqrt = ca.sqrt if isinstance(M_c, (ca.SX, ca.MX)) else np.sqrt
    mu = M_c / d["M_cr"]
    return mu / (1 + sqrt(1 - mu**2))
