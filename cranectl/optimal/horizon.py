r"""The receding-horizon role of the crane OCP: what the MPC adds to the one statement.

The statement itself is :func:`cranectl.optimal.statement.crane_statement` (the open loop's
rows, bounds and scales, :mod:`.blocks`; for a controller
:func:`cranectl.optimal.receding.build_horizon_ocp`); this module holds the role's own pieces:
the parameter layout, the reference knots and the tracking cost, written once for both
controllers.

**State and controls.** The OCP state is the model's (its OCP coordinates) with the converter
references and the time since the horizon's start, ``Y = (y(x), f₁, f₂, τ)``, ``τ̇ = 1``; the
controls are the reference rates ``w = ḟ`` and one slack ``σ ≥ 0`` softening the path rows
(``g − σ ≤ ub``, ``g + σ ≥ lb``). The disturbance estimate ``d = (F_r, F_t, M_d)`` is held
over the horizon (:mod:`cranectl.model.wind`), which makes the controller offset-free.

**Parameters** (:func:`horizon_fields`): ``p``, the initial state ``X_init`` (the estimate),
``d`` and one knot field per reference signal (:data:`TRACKED`, and the planned sway
:data:`PLANNED_SWAY` where the reference has one), each on the horizon's grid,
``r(τ) = Σ_k r_k Λ(τ/h − k)`` with the hat function ``Λ(s) = max(0, 1 − |s|)``.

**Cost** as residuals ``r`` with ``L = ½‖r‖²`` (so a term ``w e²`` is the residual ``√(2w) e``),
the same terms for the IPOPT MPC (which sums them) and the real-time iteration (whose
Gauss–Newton Hessian is ``JᵀJ`` of them):

.. math::
    r = \sqrt{2/T_h}\,\big[\sqrt{w_\nu}(\nu_r - \nu_{r,ss})/\nu_0,\
        \sqrt{w_\nu}(\nu_t - \nu_{t,ss})/\nu_0,\
        \sqrt{w_s}(\dot\nu_r - \dot\nu_{r,ss})/\dot\nu_0,\
        \sqrt{w_s}(\dot\nu_t - \dot\nu_{t,ss})/\dot\nu_0,\
        \sqrt{w_v}(\dot\varphi - \dot\varphi_{ref})/\omega_0,\
        \sqrt{w_h}(\dot u - \dot u_{ref})/v_0,\ \sqrt{w_f}(f - f_{ref}),\
        \sqrt{w_e}(\dot\alpha - \dot\varphi)/\omega_0,\ \sqrt{w_m}\,w\big],

with ``ν₀ = 0.01 rad``, ``ν̇₀ = ω₀ = 0.01 rad/s``, ``v₀ = 0.01 m/s``; the terminal residual is
the tracking part at the horizon's end with weight ``T_h/4``. The steady sway ``ν_ss`` is the
planned sway (knots) or the lean at the reference speed under the held wind,
``ν_r = (z φ̇_ref² + F_r/m)/g``, ``ν_t = −F_t/(m g)``, at rest in ``ν̇``. The slack's penalty
(``mpc.soft_penalty``) is ``ρσ²`` (a residual ``√(2ρ) σ``: both controllers) or the exact
``ρσ`` (IPOPT only: a linear term is no least-squares residual).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ProblemError
from ..problem import Problem
from ..problem.mpc_schema import Mpc
from ..transcription import LeastSquares
from . import blocks
from .parameters import Fields

#: The tracked signals (a reference's knots in ``P``), in order; not the converter
#: references ``f1, f2`` of :data:`.blocks.REFERENCES`, though two of them are those.
TRACKED = ("phi_dot", "u_dot", "f1", "f2")
#: The planned sway's signals among the knots, after :data:`TRACKED`.
PLANNED_SWAY = ("nu_r", "nu_t", "nu_r_dot", "nu_t_dot")
#: The role's extra state (time since the horizon's start) and extra control (the slack).
CLOCK, SLACK = "horizon_time", "slack"
#: Normalisations of the cost terms: sway [rad], sway rate and speeds [rad/s], hoist [m/s].
NU_0, NU_DOT_0, OMEGA_0, V_0 = 0.01, 0.01, 0.01, 0.01
#: The slack penalty forms (``mpc.soft_penalty``).
PENALTIES = ("quadratic", "linear")


def horizon_of(problem: Problem, settings: Mpc) -> float:
    """The horizon [s]: the file's, default 1.1 pendulum periods at the longest rope."""
    if settings.horizon is not None:
        return settings.horizon
    return 1.1 * problem.pendulum_period


def horizon_fields(model, N: int, sway_reference: bool) -> Fields:
    """``P = (p, X_init, d, ref_phi_dot, ref_u_dot, ref_f1, ref_f2[, ref_nu_r, ...])``, each
    reference as its ``N + 1`` knots."""
    names = TRACKED + (PLANNED_SWAY if sway_reference else ())
    knots = tuple((f"ref_{name}", N + 1) for name in names)
    return Fields((("p", model.n_p), ("X_init", model.nx + model.nu), ("d", model.nd), *knots))


def interpolate(values, tau, h: float):
    """``Σ_k r_k Λ(τ/h − k)``: the piecewise-linear reference through the knots."""
    s = tau / h
    return sum(values[k] * ca.fmax(0, 1 - ca.fabs(s - k)) for k in range(values.shape[0]))


def check_intervals(settings: Mpc, horizon: float, solver: str) -> int:
    """The horizon's intervals, ``mpc.intervals``; the real-time iteration shifts its plan by
    one interval per sample, so there ``h = T_h/N`` must be the sample time."""
    N = int(settings.intervals)
    if solver == "rti":
        h, Ts = horizon / N, settings.sample_time
        if not np.isclose(h, Ts, rtol=1e-9, atol=0.0):
            raise ProblemError(
                "mpc.intervals",
                f"is {N}: the real-time MPC shifts its plan by one interval per sample, so "
                f"horizon/intervals must be mpc.sample_time ({Ts:g} s), here "
                f"{horizon:g}/{N} = {h:.4g} s; set mpc.intervals: {round(horizon / Ts)} or "
                f"mpc.horizon: {N * Ts:g}",
            )
    if solver == "rti" and settings.soft_penalty == "linear":
        raise ProblemError(
            "mpc.soft_penalty",
            "is 'linear': the real-time iteration's Gauss-Newton needs a least-squares cost; "
            "use 'quadratic' (or mpc.solver: ipopt)",
        )
    return N


def residuals(v: blocks.Variables, settings: Mpc, h: float, track_frequencies: bool):
    """``(track, effort)`` residual blocks (unweighted by the horizon) of the module's cost."""
    wt, s = settings.weights, np.sqrt
    names = [n for n in v.fields.names if n.startswith("ref_")]
    ref = {n[4:]: interpolate(v.param(n), v.y(CLOCK), h) for n in names}
    sig = blocks.sway(v)
    if "nu_r" in ref:
        steady = [ref[n] for n in PLANNED_SWAY]
    else:
        ps, ds = v.model.params(v.p), v.model.disturbance(v.param("d"))
        lean_r = (ps.z * ref["phi_dot"] ** 2 + ds.F_r / ps.m) / ps.g
        steady = [lean_r, -ds.F_t / (ps.m * ps.g), 0.0, 0.0]
    w_f = wt.reference if track_frequencies else 0.0
    f1, f2 = (v.y(n) for n in blocks.REFERENCES)
    track = [
        s(wt.sway) * (sig["nu_r"] - steady[0]) / NU_0,
        s(wt.sway) * (sig["nu_t"] - steady[1]) / NU_0,
        s(wt.sway_rate) * (sig["nu_r_dot"] - steady[2]) / NU_DOT_0,
        s(wt.sway_rate) * (sig["nu_t_dot"] - steady[3]) / NU_DOT_0,
        s(wt.speed) * (blocks.signal(v, "phi_dot") - ref["phi_dot"]) / OMEGA_0,
        s(wt.hoist_speed) * (blocks.signal(v, "u_dot") - ref["u_dot"]) / V_0,
        s(w_f) * (f1 - ref["f1"]),
        s(w_f) * (f2 - ref["f2"]),
    ]
    rates = ca.vertcat(*(v.rate(n) for n in blocks.RATES))
    effort = [s(wt.elastic) * blocks.transmission_rate(v) / OMEGA_0, s(wt.smoothness) * rates]
    return ca.vertcat(*track), ca.vertcat(*effort)


@dataclass(frozen=True)
class RecedingHorizon:
    """The receding-horizon role (:mod:`.horizon`): start at the estimate ``X_init``, the
    horizon's clock as an extra state, soft path rows (``mpc.soft_penalty``), the tracking
    cost, no end rows."""

    settings: Mpc
    horizon: float
    N: int
    track_frequencies: bool = True
    sway_reference: bool = False


def soften(rows, lb, ub, slack):
    """Path rows softened by the slack: ``g − σ ≤ ub`` and ``g + σ ≥ lb``."""
    n = len(lb)
    soft = ca.vertcat(rows - slack, rows + slack)
    return soft, np.concatenate([np.full(n, -np.inf), lb]), np.concatenate([ub, np.full(n, np.inf)])


def horizon_costs(v: blocks.Variables, role: RecedingHorizon):
    """Stage and terminal cost of the receding horizon from the residuals of
    :func:`.horizon.residuals`, their least squares, and the slack."""
    mpc, T_h = role.settings, role.horizon
    track, effort = residuals(v, mpc, T_h / role.N, role.track_frequencies)
    slack, rho = v.rate(SLACK), mpc.weights.soft
    r = ca.vertcat(np.sqrt(2 / T_h) * track, np.sqrt(2 / T_h) * effort)
    if mpc.soft_penalty == "quadratic":
        r = ca.vertcat(r, np.sqrt(2 * rho) * slack)
    stage_r = ca.Function("r", [v.Y, v.w, v.P], [r])
    terminal_r = ca.Function("r_f", [v.Y, v.P], [np.sqrt(2 * 0.25) * track])
    stage = 0.5 * ca.sumsqr(r) + (rho * slack if mpc.soft_penalty == "linear" else 0)
    T = ca.SX.sym("T")
    costs = {
        "stage_cost": ca.Function("L", [v.Y, v.w, v.P], [stage]),
        "terminal_cost": ca.Function("Phi", [v.Y, v.P, T], [0.5 * ca.sumsqr(terminal_r(v.Y, v.P))]),
    }
    lsq = LeastSquares(stage_r, terminal_r) if mpc.soft_penalty == "quadratic" else None
    return costs, lsq, slack
