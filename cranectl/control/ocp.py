r"""The MPC's optimal control problem over a receding horizon, on the controller's model.

The state is the OCP's (rope-stretch coordinates, :mod:`cranectl.optimal.coordinates`) plus
the time since the horizon's start, ``Y = (y(x), f₁, f₂, τ)`` with ``τ̇ = 1``; the controls
are the reference rates ``w = ḟ`` (as in the open-loop OCP) and one slack ``σ ≥ 0`` that
softens the path rows. The disturbance estimate ``d = (F_r, F_t, M_d)`` is held over the
horizon (:mod:`cranectl.model.wind`: ``M q̈ = rhs + Jᵀ F + e_φ M_d``), which makes the
controller offset-free. References enter as knot values on the horizon's grid,
``r(τ) = Σ_k r_k Λ(τ/h − k)`` with the hat function ``Λ(s) = max(0, 1 − |s|)``.

Stage cost (per second of horizon, ``T_h`` the horizon)::

    L = [w_s (ν̇_r² + ν̇_t²)/ν̇₀² + w_v ((φ̇ − φ̇_ref)/ω₀)² + w_h ((u̇ − u̇_ref)/v₀)²
         + w_f Σ ((f_i − f_ref,i)/1 Hz)² + w_e ((α̇ − φ̇)/ω₀)² + w_m Σ (ḟ_i/1 Hz/s)²]/T_h
        + ρ σ

with ``ν̇₀ = ω₀ = 0.01 rad/s``, ``v₀ = 0.01 m/s``; the terminal cost is the tracking and
sway-rate part at the horizon's end, times ``T_h/4``. Path rows (the open-loop OCP's): stable
Kloss branch ``|Δω/Δω_cr| ≤ k`` per motor, torque rates, ``(ν/ν_max)² ≤ 1`` and the optional
elastic-torque cap, each as ``g − σ ≤ ub`` and ``g + σ ≥ lb`` (exact penalty ρ).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import PARAMETERS, drives
from ..model.wind import DISTURBANCES
from ..optimal.coordinates import defect_scale, from_model, rope_of, state_scale, to_model
from ..problem import Problem, Setup
from ..problem.mpc_schema import Mpc
from ..transcription import OCP, Collocation, Guess

#: Reference signals of the knots in ``P``, in order.
REFERENCES = ("phi_dot", "u_dot", "f1", "f2")
N_Y = 15  # (x in rope-stretch coordinates, f1, f2, tau)
_NU_DOT_0, _OMEGA_0, _V_0 = 0.01, 0.01, 0.01


@dataclass(frozen=True)
class MpcLayout:
    """Sizes and the parameter vector ``P = (p, X_init, d, knots)`` of the MPC's OCP."""

    N: int
    horizon: float
    n_p: int = len(PARAMETERS)

    @property
    def h(self) -> float:
        """Interval length [s]."""
        return self.horizon / self.N

    @property
    def size(self) -> int:
        return self.n_p + 14 + len(DISTURBANCES) + len(REFERENCES) * (self.N + 1)

    def pack(self, p, X_init, d, knots) -> np.ndarray:
        """``P`` from model parameters, the initial ``(x, f)``, ``d`` and knots (4, N+1)."""
        knots = np.asarray(knots, dtype=float).reshape(len(REFERENCES), self.N + 1)
        return np.concatenate([p, X_init, d, knots.ravel()])

    def split(self, P):
        """``(p, X_init, d, knots)`` of a numeric or symbolic ``P``."""
        a, b = self.n_p, self.n_p + 14
        c = b + len(DISTURBANCES)
        knots = [P[c + k * (self.N + 1) : c + (k + 1) * (self.N + 1)] for k in range(4)]
        return P[:a], P[a:b], P[b:c], knots


def horizon_of(problem: Problem, settings: Mpc) -> float:
    """The horizon [s]: the file's, default 1.1 pendulum periods at the longest rope."""
    if settings.horizon is not None:
        return settings.horizon
    return 1.1 * problem.pendulum_period


def build_mpc_ocp(
    setup: Setup, settings: Mpc, horizon: float, track_frequencies: bool = True
) -> tuple[OCP, Collocation, MpcLayout]:
    """The receding-horizon OCP on the controller's model (see the module docstring).

    ``track_frequencies``: with ``False`` the ``f_ref`` term is left out (``w_f = 0``): an
    operator commands speeds, not converter references.
    """
    # Long: one OCP(...) statement, its rows and bounds listed in place.
    problem, model = setup.problem, setup.model
    lim, rope = problem.optimal.limits, rope_of(problem)
    layout = MpcLayout(int(settings.intervals), float(horizon))
    Y, w, P = ca.SX.sym("Y", N_Y), ca.SX.sym("w", 3), ca.SX.sym("P", layout.size)
    Ydot = ca.SX.sym("Ydot", N_Y)
    p, X_init, d, knots = layout.split(P)
    X, Xdot = to_model(Y[:14], rope), to_model(Ydot[:14], rope)
    x, f = X[:12], X[12:14]
    M, rhs = model.mass_rhs_disturbed(x, f, p, d)
    T_y = ca.jacobian(X, Y[:14])
    E = ca.diagcat(ca.SX.eye(6), ca.mtimes(M, T_y[6:12, 6:12]), ca.SX.eye(3))
    F = ca.vertcat(Y[6:12], rhs, w[:2], 1)
    dynamics = ca.Function("F", [Y, w, P], [F])
    refs = [_interpolate(k, Y[14], layout.h) for k in knots]
    w_f = settings.weights.reference if track_frequencies else 0.0
    track, effort = _cost_terms(model, settings, x, f, w, p, refs, w_f)
    stage = ca.Function("L", [Y, w, P], [(track + effort) / horizon + settings.weights.soft * w[2]])
    T = ca.SX.sym("T")
    terminal = ca.Function("Phi", [Y, P, T], [track * 0.25])
    rows, lb, ub = _path_rows(model, lim, Y, X, Xdot, Ydot, f, p)
    soft = ca.vertcat(rows - w[2], rows + w[2])
    n = len(lb)
    path = ca.Function("g", [Y, w, P, Ydot], [soft])
    X_ref = np.concatenate([setup.x0, setup.f0])
    x_scale = np.append(state_scale(X_ref, rope)[:14], horizon)
    d_scale = np.append(defect_scale(model, setup.p, X_ref, rope)[:14], horizon)
    x_lb, x_ub = np.full(N_Y, -np.inf), np.full(N_Y, np.inf)
    x_lb[8], x_ub[8] = -lim.slew_speed, lim.slew_speed
    x_lb[12:14], x_ub[12:14] = -lim.frequency_max, lim.frequency_max
    x_lb[5] = 0.1 * setup.x0[5]
    ocp = OCP(
        dynamics=dynamics,
        T=float(horizon),
        stage_cost=stage,
        terminal_cost=terminal,
        path=path,
        path_lb=np.concatenate([np.full(n, -np.inf), lb]),
        path_ub=np.concatenate([ub, np.full(n, np.inf)]),
        x_lb=x_lb,
        x_ub=x_ub,
        u_lb=[-lim.frequency_rate, -lim.frequency_rate, 0.0],
        u_ub=[lim.frequency_rate, lim.frequency_rate, np.inf],
        initial=ca.Function("h0", [Y, P], [ca.vertcat(X[:14] - X_init, Y[14])]),
        x_scale=x_scale,
        u_scale=[lim.frequency_rate, lim.frequency_rate, 1.0],
        mass=ca.Function("E", [Y, w, P], [E]),
        defect_scale=d_scale,
    )
    method = Collocation(N=layout.N, degree=int(settings.degree), scheme="radau")
    return ocp, method, layout


def _interpolate(values, tau, h: float):
    """``Σ_k r_k Λ(τ/h − k)``: the piecewise-linear reference through the knots."""
    s = tau / h
    return sum(values[k] * ca.fmax(0, 1 - ca.fabs(s - k)) for k in range(values.shape[0]))


def _cost_terms(model, settings: Mpc, x, f, w, p, refs, w_f: float):
    """Tracking and sway part, and the effort part, of the stage cost (unnormalised)."""
    wt = settings.weights
    sway = model.sway(x, p)
    track = (
        wt.sway_rate * (sway[2] ** 2 + sway[3] ** 2) / _NU_DOT_0**2
        + wt.speed * ((x[8] - refs[0]) / _OMEGA_0) ** 2
        + wt.hoist_speed * ((x[11] - refs[1]) / _V_0) ** 2
        + w_f * ((f[0] - refs[2]) ** 2 + (f[1] - refs[3]) ** 2)
    )
    effort = wt.elastic * ((x[6] - x[8]) / _OMEGA_0) ** 2 + wt.smoothness * ca.sumsqr(w[:2])
    return track, effort


def _path_rows(model, lim, Y, X, Xdot, Ydot, f, p):
    """The open-loop OCP's path rows (stable branch, torque rates, sway, optional cap)."""
    x = X[:12]
    named = {n: p[k] for k, n in enumerate(PARAMETERS)}
    tau = model.drive_torques(x, f, p)
    tau_rate = ca.jtimes(tau, Y[:14], Ydot[:14])
    drive = [{k: named[f"{k}{i}"] for k in drives.DRIVE_PARAMETERS} for i in (1, 2)]
    slip = [drives.slip_ratio(f[i], x[6 + i], drive[i]) for i in (0, 1)]
    sway = model.sway(x, p)
    rows = [*slip, tau_rate[0] / lim.torque_rate_slew, tau_rate[1] / lim.torque_rate_hoist]
    rows.append((sway[0] ** 2 + sway[1] ** 2) / lim.sway**2)
    k = lim.slip_margin
    lb, ub = [-k, -k, -1.0, -1.0, -np.inf], [k, k, 1.0, 1.0, 1.0]
    if lim.elastic_torque_slew:
        rows.append(named["C1"] * (x[2] - x[0]) / lim.elastic_torque_slew)
        lb, ub = [*lb, -1.0], [*ub, 1.0]
    del Xdot
    return ca.vertcat(*rows), np.array(lb), np.array(ub)


def initial_guess(layout: MpcLayout, X_init: np.ndarray, rope) -> Guess:
    """A constant guess at the initial state (a cold start), ``τ`` on the grid."""
    Y0 = from_model(X_init, rope)
    t = np.linspace(0, layout.horizon, layout.N + 1)
    x = np.vstack([np.tile(Y0[:, None], (1, t.size)), t])
    return Guess(x=x, u=np.zeros((3, layout.N)))


def steps_per_interval(layout: MpcLayout, sample_time: float) -> float:
    """Samples per interval (``h / T_s``); a whole number lets the plan shift exactly."""
    ratio = layout.h / sample_time
    return ratio if not math.isclose(ratio, round(ratio), rel_tol=1e-9) else float(round(ratio))
