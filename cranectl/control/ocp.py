r"""The MPC's optimal control problem over a receding horizon, on the controller's model.

The statement is assembled from the open-loop OCP's pieces (:mod:`cranectl.optimal.blocks`:
dynamics, path rows, bounds, scaling); it states none of its own. The state is the OCP's
(the model's OCP coordinates, rope stretch for the full model) plus the time since the
horizon's start, ``Y = (y(x), f₁, f₂, τ)`` with ``τ̇ = 1``; the controls
are the reference rates ``w = ḟ`` (as in the open-loop OCP) and one slack ``σ ≥ 0`` that
softens the path rows. The disturbance estimate ``d = (F_r, F_t, M_d)`` is held over the
horizon (:mod:`cranectl.model.wind`: ``M q̈ = rhs + Jᵀ F + e_φ M_d``), which makes the
controller offset-free. The parameters ``P`` are named (:func:`mpc_fields`: ``p``,
``X_init``, ``d`` and one knot field per reference). References enter as knot values on
the horizon's grid,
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

from ..optimal import blocks
from ..optimal.blocks import RATES
from ..optimal.blocks import REFERENCES as CONVERTER_REFERENCES
from ..optimal.parameters import Fields
from ..problem import Problem, Setup
from ..problem.mpc_schema import Mpc
from ..transcription import OCP, Collocation, Guess

#: Reference signals of the knots in ``P``, in order.
REFERENCES = ("phi_dot", "u_dot", "f1", "f2")
#: The MPC's extra state (time since the horizon's start) and extra control (the slack).
CLOCK, SLACK = "horizon_time", "slack"
_NU_DOT_0, _OMEGA_0, _V_0 = 0.01, 0.01, 0.01


def mpc_fields(model, N: int) -> Fields:
    """``P = (p, X_init, d, ref_phi_dot, ref_u_dot, ref_f1, ref_f2)`` of the MPC's OCP, each
    reference as its ``N + 1`` knots."""
    knots = tuple((f"ref_{name}", N + 1) for name in REFERENCES)
    return Fields((("p", model.n_p), ("X_init", model.nx + model.nu), ("d", model.nd), *knots))


@dataclass(frozen=True)
class MpcHorizon:
    """The receding horizon's grid and the named parameter vector of its OCP."""

    N: int
    horizon: float
    fields: Fields

    @property
    def h(self) -> float:
        """Interval length [s]."""
        return self.horizon / self.N

    def parameters(self, p, X_init, d, knots) -> np.ndarray:
        """``P`` from model parameters, the initial ``(x, f)``, ``d`` and knots (4, N+1)."""
        knots = np.asarray(knots, dtype=float).reshape(len(REFERENCES), self.N + 1)
        refs = {f"ref_{name}": k for name, k in zip(REFERENCES, knots, strict=True)}
        return self.fields.pack({"p": p, "X_init": X_init, "d": d, **refs})


def horizon_of(problem: Problem, settings: Mpc) -> float:
    """The horizon [s]: the file's, default 1.1 pendulum periods at the longest rope."""
    if settings.horizon is not None:
        return settings.horizon
    return 1.1 * problem.pendulum_period


def build_mpc_ocp(
    setup: Setup, settings: Mpc, horizon: float, track_frequencies: bool = True
) -> tuple[OCP, Collocation, MpcHorizon]:
    """The receding-horizon OCP on the controller's model (see the module docstring).

    ``track_frequencies``: with ``False`` the ``f_ref`` term is left out (``w_f = 0``): an
    operator commands speeds, not converter references.
    """
    # Long: one OCP(...) statement, each field from a shared piece.
    problem, model = setup.problem, setup.model
    lim = problem.optimal.limits
    grid = MpcHorizon(
        int(settings.intervals), float(horizon), mpc_fields(model, int(settings.intervals))
    )
    coords = model.coordinates(setup.p)
    v = blocks.variables(model, coords, (CLOCK,), (*RATES, SLACK), grid.fields)
    F, E = blocks.dynamics(v, True, [1], d=v.param("d"))
    args = [v.Y, v.w, v.P]
    refs = [_interpolate(v.param(f"ref_{n}"), v.y(CLOCK), grid.h) for n in REFERENCES]
    w_f = settings.weights.reference if track_frequencies else 0.0
    track, effort = _cost_terms(v, settings, refs, w_f)
    stage = (track + effort) / horizon + settings.weights.soft * v.rate(SLACK)
    T = ca.SX.sym("T")
    rows, lb, ub, _ = blocks.path_rows(v, lim)
    soft = ca.vertcat(rows - v.rate(SLACK), rows + v.rate(SLACK))
    n = len(lb)
    x0 = setup.x0
    x_lb, x_ub = blocks.state_bounds(v, lim, float(model.state(x0).u))
    X_now = v.model_states.take(v.X, [*model.state_names, *CONVERTER_REFERENCES])
    rate = [lim.frequency_rate] * len(RATES)
    ocp = OCP(
        dynamics=ca.Function("F", args, [F]),
        T=float(horizon),
        stage_cost=ca.Function("L", args, [stage]),
        terminal_cost=ca.Function("Phi", [v.Y, v.P, T], [track * 0.25]),
        path=ca.Function("g", [*args, v.Ydot], [soft]),
        path_lb=np.concatenate([np.full(n, -np.inf), lb]),
        path_ub=np.concatenate([ub, np.full(n, np.inf)]),
        x_lb=x_lb,
        x_ub=x_ub,
        u_lb=[-r for r in rate] + [0.0],
        u_ub=[*rate, np.inf],
        initial=ca.Function("h0", [v.Y, v.P], [ca.vertcat(X_now - v.param("X_init"), v.y(CLOCK))]),
        x_scale=blocks.state_scale(v, x0, {CLOCK: horizon}),
        u_scale=[*rate, 1.0],
        mass=ca.Function("E", args, [E]),
        defect_scale=blocks.defect_scale(v, setup.p, x0, {CLOCK: horizon}),
    )
    method = Collocation(N=grid.N, degree=int(settings.degree), scheme="radau")
    return ocp, method, grid


def _interpolate(values, tau, h: float):
    """``Σ_k r_k Λ(τ/h − k)``: the piecewise-linear reference through the knots."""
    s = tau / h
    return sum(values[k] * ca.fmax(0, 1 - ca.fabs(s - k)) for k in range(values.shape[0]))


def _cost_terms(v: blocks.Variables, settings: Mpc, refs, w_f: float):
    """Tracking and sway part, and the effort part, of the stage cost (unnormalised)."""
    wt = settings.weights
    sig, s = blocks.sway(v), v.model.state(v.x)
    ref = dict(zip(REFERENCES, refs, strict=True))
    f1, f2 = (v.y(n) for n in CONVERTER_REFERENCES)
    track = (
        wt.sway_rate * (sig["nu_r_dot"] ** 2 + sig["nu_t_dot"] ** 2) / _NU_DOT_0**2
        + wt.speed * ((s.phi_dot - ref["phi_dot"]) / _OMEGA_0) ** 2
        + wt.hoist_speed * ((s.u_dot - ref["u_dot"]) / _V_0) ** 2
        + w_f * ((f1 - ref["f1"]) ** 2 + (f2 - ref["f2"]) ** 2)
    )
    rates = ca.vertcat(*(v.rate(n) for n in RATES))
    effort = wt.elastic * (blocks.transmission_rate(v) / _OMEGA_0) ** 2 + wt.smoothness * ca.sumsqr(
        rates
    )
    return track, effort


def initial_guess(grid: MpcHorizon, X_init: np.ndarray, coords) -> Guess:
    """A constant guess at the initial state (a cold start), the clock on the grid."""
    Y0 = coords.from_model(X_init)
    t = np.linspace(0, grid.horizon, grid.N + 1)
    x = np.vstack([np.tile(Y0[:, None], (1, t.size)), t])
    return Guess(x=x, u=np.zeros((len(RATES) + 1, grid.N)))


def steps_per_interval(grid: MpcHorizon, sample_time: float) -> float:
    """Samples per interval (``h / T_s``); a whole number lets the plan shift exactly."""
    ratio = grid.h / sample_time
    return ratio if not math.isclose(ratio, round(ratio), rel_tol=1e-9) else float(round(ratio))
