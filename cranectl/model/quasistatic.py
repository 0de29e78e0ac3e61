r"""Quasi-static drives: the motor speeds at which the Kloss torques balance their loads.

Used by the control model (:mod:`.control`), where the motors' inertias are neglected
(singular perturbation of their fast slip modes). With the slip ratio
``δ = Δω/Δω_cr`` (``Δω = ω₀ f/f_n − i ω``) the Kloss torque at the mechanism axis is

.. math:: M(δ) = \frac{2 K δ}{1 + δ^2}, \qquad K = i η M_{cr},

increasing on the stable branch ``|δ| < 1`` from ``−K`` to ``K``.

Hoist (rigid rope, drum inertia neglected): the motor delivers the static rope torque,
``M₂ = −m g r/n``, so ``δ₂`` is the stable-branch inverse of the Kloss curve (closed form).

Slewing (drive inertia ``I₁`` neglected): the motor torque balances the transmission's
spring and damper, ``0 = M₁(δ) + C₁(φ − α) + b₁(φ̇ − α̇)`` with ``i α̇ = Ω_s − δ Δω_cr``
(``Ω_s = ω₀ f₁/f_n``), i.e.

.. math:: g(δ) \equiv \frac{2Kδ}{1 + δ^2} + B δ = -A, \qquad
          A = C_1(φ − α) + b_1 (\dot φ − Ω_s / i), \quad B = b_1 Δω_{cr} / i,

a cubic in ``δ`` whose root on the stable branch (where ``g' > 0``) is the physical one.
It starts from the inverse of ``2(K + B)δ/(1 + δ²) = −A`` (exact at ``δ = 0`` and ``±1``;
off by ``B δ (1 − δ²)/(1 + δ²)``, a few per cent of ``K`` between), followed by
:data:`NEWTON_STEPS` (3) Newton steps: the error in ``δ`` is then below 7e-11 at the OCP's slip
limit ``|δ| ≤ 0.8`` and 3e-9 at 0.9 (two steps: 5e-6 and 3e-5; tests/test_control_model.py).

**Bounded slope up to breakdown and beyond.** The exact inverse has an unbounded slope at
breakdown (``dδ/dμ = (1 + δ²)²/(2(1 − δ²))`` → ∞ as ``|δ|`` → 1) and no root past it, so a
plan that a heavier plant pushes there gave Gauss–Newton Hessians of 1e18. Beyond
``|δ| = δ_s`` (:data:`DELTA_S`, past the OCP's slip limit) both inverses continue as the
tangent line at ``δ_s``,

.. math:: δ(a) = δ_{exact}(\bar a) + \frac{a - \bar a}{g'(δ_s)},
          \quad \bar a = \mathrm{clip}(a, -a_s, a_s),

C¹ and exact wherever ``|δ| ≤ δ_s``; the slope is at most ``1/g'(δ_s)`` (17 times the
slope at zero slip for ``δ_s = 0.9``) everywhere. Past ``δ_s`` the model is no motor (a
real one would pull out); the OCP's slip row keeps plans away, and the RTI's
linearisations stay finite when an estimate or an iterate strays there.
"""

from __future__ import annotations

import casadi as ca

#: Newton steps on the slewing balance after the closed-form start.
NEWTON_STEPS = 3
#: Slip ratio beyond which both inverses continue as their tangent (module docstring).
DELTA_S = 0.9
#: The start's ``|μ|`` is clipped below 1 (beyond it the stable branch has no root; the
#: model is then outside its validity, which the OCP's slip limit excludes).
_MU_MAX = 0.999


def stable_inverse(mu):
    """``δ`` with ``2δ/(1 + δ²) = μ`` on the stable branch: ``δ = μ/(1 + √(1 − μ²))``."""
    return mu / (1 + ca.sqrt(1 - mu**2))


def _kloss_slope(delta):
    """``d/dδ [2δ/(1 + δ²)] = 2(1 − δ²)/(1 + δ²)²``."""
    return 2 * (1 - delta**2) / (1 + delta**2) ** 2


def hoist_slip(ps, mass_torque):
    r"""Slip ratio ``δ₂`` at which the hoist motor delivers ``M₂ = mass_torque`` [N m]
    (tangent beyond :data:`DELTA_S`, module docstring)."""
    K = ps["i2"] * ps["eta2"] * ps["M_cr2"]
    mu = mass_torque / K
    mu_s = 2 * DELTA_S / (1 + DELTA_S**2)
    clipped = ca.fmax(-mu_s, ca.fmin(mu_s, mu))
    return stable_inverse(clipped) + (mu - clipped) / _kloss_slope(DELTA_S)


def slewing_slip(ps, f1, spring_torque, phi_dot):
    r"""Slip ratio ``δ₁`` of the slewing balance ``g(δ) = −A`` (module docstring; tangent
    beyond :data:`DELTA_S`).

    ``spring_torque = C₁(φ − α)``, ``phi_dot`` the column speed, ``f1`` the supply [Hz].
    """
    i, K = ps["i1"], ps["i1"] * ps["eta1"] * ps["M_cr1"]
    dw_cr = ps["domega_cr1"]
    sync = ps["omega_01"] * f1 / ps["f_n1"]
    A = spring_torque + ps["b1"] * (phi_dot - sync / i)
    B = ps["b1"] * dw_cr / i
    a_s = 2 * K * DELTA_S / (1 + DELTA_S**2) + B * DELTA_S  # g(δ_s)
    a = ca.fmax(-a_s, ca.fmin(a_s, -A))
    mu = a / (K + B)
    delta = stable_inverse(ca.fmax(-_MU_MAX, ca.fmin(_MU_MAX, mu)))
    for _ in range(NEWTON_STEPS):
        g = 2 * K * delta / (1 + delta**2) + B * delta - a
        dg = K * _kloss_slope(delta) + B
        delta = delta - g / dg
    return delta + (-A - a) / (K * _kloss_slope(DELTA_S) + B)


def axis_speed(ps, k: int, f, delta):
    """Mechanism-axis speed ``ω = (ω₀ f/f_n − δ Δω_cr)/i`` of motor ``k`` (1 or 2)."""
    sync = ps[f"omega_0{k}"] * f / ps[f"f_n{k}"]
    return (sync - delta * ps[f"domega_cr{k}"]) / ps[f"i{k}"]


def axis_torque(ps, k: int, delta):
    """Kloss torque at the mechanism axis, ``2Kδ/(1 + δ²)``, of motor ``k`` (1 or 2)."""
    K = ps[f"i{k}"] * ps[f"eta{k}"] * ps[f"M_cr{k}"]
    return 2 * K * delta / (1 + delta**2)
