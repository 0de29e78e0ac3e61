r"""The MPC's horizon OCP on the control model, as least squares for the real-time iteration.

The state is the control model's (:mod:`cranectl.model.reduced`) with the converter
references and the time since the horizon's start, ``Y = (x, f₁, f₂, τ)``, ``τ̇ = 1``; the
controls are the reference rates ``w = ḟ`` and one slack ``σ ≥ 0`` softening the path rows.
The disturbance estimate ``d = (F_r, F_t, M_d)`` is held over the horizon (``ẋ =
f_disturbed(x, f, p, d)``: offset-free), and the references enter as knots on the grid,
``r(τ) = Σ_k r_k Λ(τ/h − k)`` (as in :mod:`.ocp`). Parameter ``P = (p, d, knots)``; the
initial state is not a parameter: the real-time iteration fixes it in its feedback.

The cost is :mod:`.ocp`'s, each term written as a residual (``L = ½‖r‖²``, so a term
``w e²`` is the residual ``√(2w) e``):

.. math::
    r = \sqrt{2/T_h}\,\big[\sqrt{w_s}\,\dot\nu_r/\dot\nu_0,\ \sqrt{w_s}\,\dot\nu_t/\dot\nu_0,\
        \sqrt{w_v}(\dot\varphi - \dot\varphi_{ref})/\omega_0,\
        \sqrt{w_h}(\dot u - \dot u_{ref})/v_0,\ \sqrt{w_f}(f - f_{ref}),\
        \sqrt{w_e}(\dot\alpha - \dot\varphi)/\omega_0,\ \sqrt{w_m}\,w\big]
        \ \cup\ \sqrt{2\rho}\,\sigma,

the terminal residual the tracking part at the horizon's end with weight ``T_h/4``
(:mod:`.ocp`'s ``Φ = track/4``). The slack's penalty is quadratic (``ρσ²``) where
:mod:`.ocp` has the exact ``ρσ``: a linear term is no least-squares residual; with
``ρ = 10³`` a row's excess costs as much as 30 % of a limit's normalised excess would at
``ρσ``. Path rows: the stable Kloss branch ``|δᵢ| ≤ k``, the drive torque rates
``|Ṁᵢ| ≤ Ṁ_max`` (``Ṁ = ∂M/∂x ẋ + ∂M/∂f w``), the sway ``(ν_r² + ν_t²)/ν_max² ≤ 1`` and
the optional elastic-torque cap, each as ``g − σ ≤ ub``, ``g + σ ≥ lb``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..problem import Setup
from ..problem.mpc_schema import Mpc
from ..transcription import OCP, LeastSquares, MultipleShooting, half_squares
from .ocp import _NU_DOT_0, _OMEGA_0, _V_0, REFERENCES, _interpolate

#: Scale of the sway angles' deviation from their steady values [rad].
_NU_0 = 0.01

#: The planned sway's signals among the knots, after :data:`REFERENCES`.
SWAY_REFERENCES = ("nu_r", "nu_t", "nu_r_dot", "nu_t_dot")

#: Extra states after the model's: the converter references and the horizon time.
EXTRA = ("f1", "f2", "tau")


@dataclass(frozen=True)
class RtiLayout:
    """Sizes and the parameter vector ``P = (p, d, knots)`` of the RTI's OCP."""

    N: int
    horizon: float
    n_p: int
    nd: int
    nx: int
    #: Whether the knots carry the planned sway too (:data:`SWAY_REFERENCES`).
    sway_reference: bool = False

    @property
    def signals(self) -> int:
        return len(REFERENCES) + (len(SWAY_REFERENCES) if self.sway_reference else 0)

    @property
    def h(self) -> float:
        """Interval length [s] (the sample time: one shift per sample)."""
        return self.horizon / self.N

    @property
    def size(self) -> int:
        return self.n_p + self.nd + self.signals * (self.N + 1)

    def pack(self, p, d, knots) -> np.ndarray:
        """``P`` from the model parameters, ``d`` and the knots ``(signals, N+1)``."""
        knots = np.asarray(knots, dtype=float).reshape(self.signals, self.N + 1)
        return np.concatenate([p, d, knots.ravel()])

    def split(self, P):
        """``(p, d, knots)`` of a numeric or symbolic ``P``."""
        a, b = self.n_p, self.n_p + self.nd
        n = self.N + 1
        return P[:a], P[a:b], [P[b + k * n : b + (k + 1) * n] for k in range(self.signals)]


def _signals(model, Y, w, p, d, refs):
    """Named outputs, the state derivative and the references at one point."""
    nx = model.nx
    x, f = Y[:nx], Y[nx : nx + 2]
    xdot = model.f_disturbed(x, f, p, d)
    y = model.output(model.outputs(x, f, p))
    tau = model.drive_torques(x, f, p)
    xf = ca.vertcat(x, f)
    tau_rate = ca.mtimes(ca.jacobian(tau, xf), ca.vertcat(xdot, w[:2]))
    return xdot, y, tau_rate


def _residual_terms(y, f, w, refs, settings: Mpc, w_f: float, steady):
    """``(track, effort)`` residual blocks (unweighted by the horizon)."""
    wt = settings.weights
    s = np.sqrt
    # steady: the sway (ν_r, ν_t, ν̇_r, ν̇_t) to be at: planned, or at rest.
    track = [
        s(wt.sway) * (y.nu_r - steady[0]) / _NU_0,
        s(wt.sway) * (y.nu_t - steady[1]) / _NU_0,
        s(wt.sway_rate) * (y.nu_r_dot - steady[2]) / _NU_DOT_0,
        s(wt.sway_rate) * (y.nu_t_dot - steady[3]) / _NU_DOT_0,
        s(wt.speed) * (y.phi_dot - refs[0]) / _OMEGA_0,
        s(wt.hoist_speed) * (y.u_dot - refs[1]) / _V_0,
        s(w_f) * (f[0] - refs[2]),
        s(w_f) * (f[1] - refs[3]),
    ]
    effort = [s(wt.elastic) * (y.alpha_dot - y.phi_dot) / _OMEGA_0, s(wt.smoothness) * w[:2]]
    return ca.vertcat(*track), ca.vertcat(*effort)


def build_rti_ocp(
    setup: Setup,
    model,
    settings: Mpc,
    horizon: float,
    track_frequencies: bool = True,
    sway_reference: bool = False,
) -> tuple[OCP, MultipleShooting, LeastSquares, RtiLayout]:
    """The OCP of the module docstring; ``h = T_s`` (one RK4 step per interval).

    ``sway_reference``: the sway terms track the planned sway (knots) instead of rest.
    """
    # Long: one OCP(...) statement, its rows and bounds listed in place.
    problem, lim = setup.problem, setup.problem.optimal.limits
    N = int(round(horizon / settings.sample_time))
    lay = RtiLayout(N, float(horizon), model.n_p, model.nd, model.nx, sway_reference)
    ny = model.nx + len(EXTRA)
    Y, w, P = ca.SX.sym("Y", ny), ca.SX.sym("w", 3), ca.SX.sym("P", lay.size)
    p, d, knots = lay.split(P)
    refs = [_interpolate(k, Y[ny - 1], lay.h) for k in knots]
    steady = refs[4:] if sway_reference else _steady_sway(model, p, d, refs)
    xdot, y, tau_rate = _signals(model, Y, w, p, d, refs)
    f = Y[model.nx : model.nx + 2]
    w_f = settings.weights.reference if track_frequencies else 0.0
    track, effort = _residual_terms(y, f, w, refs, settings, w_f, steady)
    r = ca.vertcat(np.sqrt(2 / horizon) * track, np.sqrt(2 / horizon) * effort)
    r = ca.vertcat(r, np.sqrt(2 * settings.weights.soft) * w[2])
    stage_r = ca.Function("r", [Y, w, P], [r])
    terminal_r = ca.Function("r_f", [Y, P], [np.sqrt(2 * 0.25) * track])
    T = ca.SX.sym("T")
    terminal_cost = ca.Function("Phi", [Y, P, T], [0.5 * ca.sumsqr(terminal_r(Y, P))])
    k = lim.slip_margin
    rows = [y.slip1, y.slip2, tau_rate[0] / lim.torque_rate_slew]
    rows += [tau_rate[1] / lim.torque_rate_hoist, (y.nu_r**2 + y.nu_t**2) / lim.sway**2]
    lb, ub = [-k, -k, -1.0, -1.0, -np.inf], [k, k, 1.0, 1.0, 1.0]
    if lim.elastic_torque_slew:
        rows.append(y.M_el1 / lim.elastic_torque_slew)
        lb, ub = [*lb, -1.0], [*ub, 1.0]
    g = ca.vertcat(*rows)
    n = len(lb)
    path = ca.Function("g", [Y, w, P], [ca.vertcat(g - w[2], g + w[2])])
    dynamics = ca.Function("F", [Y, w, P], [ca.vertcat(xdot, w[:2], 1)])
    X0 = initial_state(setup, model)
    x_lb, x_ub = np.full(ny, -np.inf), np.full(ny, np.inf)
    i_phi_dot = model.index("phi_dot")
    x_lb[i_phi_dot], x_ub[i_phi_dot] = -lim.slew_speed, lim.slew_speed
    x_lb[model.nx : model.nx + 2] = -lim.frequency_max
    x_ub[model.nx : model.nx + 2] = lim.frequency_max
    ocp = OCP(
        dynamics=dynamics,
        T=float(horizon),
        stage_cost=half_squares(stage_r, "L"),
        terminal_cost=terminal_cost,
        path=path,
        path_lb=np.concatenate([np.full(n, -np.inf), lb]),
        path_ub=np.concatenate([ub, np.full(n, np.inf)]),
        x_lb=x_lb,
        x_ub=x_ub,
        u_lb=[-lim.frequency_rate, -lim.frequency_rate, 0.0],
        u_ub=[lim.frequency_rate, lim.frequency_rate, np.inf],
        x_scale=state_scale(model, X0, horizon),
        u_scale=[lim.frequency_rate, lim.frequency_rate, 1.0],
    )
    method = MultipleShooting(N=N, substeps=1)
    del problem
    return ocp, method, LeastSquares(stage_r, terminal_r), lay


def _steady_sway(model, p, d, refs):
    r"""The sway at rest in steady slewing at the reference speed under the held wind,
    :math:`\nu_r = (z\dot\varphi_{ref}^2 + F_r/m)/g`, :math:`\nu_t = -F_t/(m g)`."""
    ps, ds = model.params(p), model.disturbance(d)
    return ((ps.z * refs[0] ** 2 + ds.F_r / ps.m) / ps.g, -ds.F_t / (ps.m * ps.g), 0.0, 0.0)


def initial_state(setup: Setup, model) -> np.ndarray:
    """``(x, f)`` of the problem's initial state on the control model."""
    x0 = np.asarray(setup.x0, dtype=float)
    if x0.size != model.nx:
        x0 = np.asarray(model.from_full(x0, setup.p)).ravel()
    return np.concatenate([x0, setup.f0])


def state_scale(model, X0: np.ndarray, horizon: float) -> np.ndarray:
    """Typical magnitudes of ``Y``: the state's, floored (angles 1 rad, rates 0.1/s)."""
    floor = np.ones(model.nx)
    for name in model.state_names:
        if name.endswith("_dot"):
            floor[model.index(name)] = 0.1
    x = np.maximum(np.abs(X0[: model.nx]), floor)
    f = np.maximum(np.abs(X0[model.nx :]), 10.0)
    return np.concatenate([x, f, [horizon]])
