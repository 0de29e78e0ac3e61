"""The crane's optimal control problem, stated on the model's own Functions.

This module turns a :class:`~cranectl.problem.Problem` with an ``optimal:`` section into a
model-agnostic :class:`~cranectl.collocation.OCP`; it knows the crane, not the
transcription. The OCP state is the model state extended by the two converter references,
``X = (x, f₁, f₂)``; the control is their rate ``w = ḟ`` (piecewise constant), so the
references are continuous and piecewise linear, the drive torques are continuous and the
Kloss motors can actually produce them. The drive torques are the Kloss torques of those
references, so an optimal profile is commandable by construction.

The OCP works in the *rope-stretch coordinates* ``Y``: the drum angle β and its rate are
replaced by the rope's stretch at the drum, ``s = n u − r β``, and its rate (see
:func:`to_model`). β ≈ n u/r is hundreds of radians while the stretch that carries the
load is millimetres to centimetres: scaled by its own magnitude, a step in β that is tiny
for the NLP changes the rope force by a large fraction, and no diagonal scaling can fix
that. (Measured with the other changes of the same day in ``benchmarks/README.md``.)

The OCP parameter vector is ``P = (p, X_init, φ_T, u_T)``: the crane's parameters, the
initial state and the targets. Re-solving for another crane (load mass, rope length) only
changes ``P``; nothing is rebuilt.

Cost (integrated over the manoeuvre, divided by its nominal duration ``T_n``)::

    L = w_s (ν̇_r² + ν̇_t²)/ν̇_0² + w_e ((α̇ − φ̇)/ω_0)² + w_M ((M_el1 − M_el1,end)/M_0)²
        + w_m Σ (ḟ_i/ḟ_0)²

with normalisations ``ν̇_0 = ω_0 = 0.01 rad/s``, ``M_0 = 10 kN·m`` and ``ḟ_0 = 1 Hz/s`` (so
the weights in the problem file are dimensionless), plus ``w_t T`` when the final time is
free. The sway-rate term keeps the load quiet; ``(α̇ − φ̇) = −Ṁ_el1/C1`` is the rate of the
elastic torque, so ``w_e`` damps its oscillation; ``w_M`` penalises the elastic torque's
excess over the torque the manoeuvre ends with (the acceleration torque: spread evenly, its
peak is least).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import drives, equilibrium
from .collocation import OCP, Collocation, ControlRate, Guess
from .errors import ProblemError
from .model import CraneModel, build_model, parameter_vector
from .problem import Optimal, Problem
from .simulate import Simulator, SupplyProgram, initial_state

N_X = 14  # model state (12) + converter references (2)
N_OCP = N_X + 1  # + the peak elastic torque, a constant the optimiser chooses (min-max)
_NU_DOT_0 = 0.01  # rad/s, normalisation of the sway-rate weight
_OMEGA_0 = 0.01  # rad/s, normalisation of the transmission-oscillation weight
_FDOT_0 = 1.0  # Hz/s, normalisation of the smoothness weight
_TORQUE_0 = 1e4  # N m, normalisation of the elastic-torque weight
_GUESS_RAMP_FRACTION = 0.6

#: Typical magnitudes of the OCP state Y (entries 1 and 7: rope stretch [m] and its rate).
_X_SCALE = np.array(
    [1.0, 0.01, 1.0, 1.0, 10.0, 10.0, 0.1, 0.01, 0.1, 0.1, 0.1, 0.1, 50.0, 50.0, 1e5]
)


@dataclass(frozen=True)
class CraneOCP:
    """A crane OCP ready for transcription.

    Attributes
    ----------
    ocp
        The model-agnostic statement.
    parameters
        Numeric ``P`` for this problem.
    X_init
        Initial state including the converter references (model coordinates).
    guess
        Initial guess, from a simulation of linear reference ramps (OCP coordinates).
    settings
        The problem file's ``optimal:`` section.
    method
        Collocation settings.
    rope
        ``(n, r)`` of the coordinate change (:func:`to_model`): the OCP's states,
        ``solution.x_grid`` and ``x_colloc`` among them, carry the rope stretch in rows 1
        and 7; :meth:`model_states` converts them.
    """

    ocp: OCP
    parameters: np.ndarray
    X_init: np.ndarray
    guess: Guess
    settings: Optimal
    method: Collocation
    rope: tuple[float, float]

    def model_states(self, Y: np.ndarray) -> np.ndarray:
        """OCP states (rows of ``Y``, rope-stretch coordinates) in model coordinates."""
        return to_model(Y, self.rope)


def hold_duration(problem: Problem) -> float:
    """Re-simulated hold after the manoeuvre: the file's value, default 2.5 pendulum periods."""
    opt = _settings(problem)
    return 2.5 * problem.pendulum_period if opt.hold is None else opt.hold


def _settings(problem: Problem) -> Optimal:
    if problem.optimal is None:
        raise ProblemError("optimal", "missing: this problem file has no optimal control section")
    return problem.optimal


def initial_references(problem: Problem, model: CraneModel, p: np.ndarray, x0: np.ndarray):
    """Converter references at t = 0.

    Start-up and cycle start at rest: the references are the ones whose Kloss torques hold
    the elastic torques on the drives, ``M_i = −M_el,i`` (so no drive is jerked at t = 0).
    Braking starts in steady motion at the rated frequencies.
    """
    opt = _settings(problem)
    if opt.kind == "braking":
        return np.array([problem.motors.slew.f_n, problem.motors.hoist.f_n])
    y = dict(zip(model.output_names, np.array(model.outputs(x0, [0, 0], p)).ravel(), strict=True))
    return references_for(problem, [-y["M_el1"], -y["M_el2"]], x0[6:8])


def initial_X(problem: Problem, model: CraneModel, p: np.ndarray) -> np.ndarray:
    """Initial state with the converter references, ``X_init = (x0, f1(0), f2(0))``."""
    x0 = initial_state(problem, model, p)
    return np.concatenate([x0, initial_references(problem, model, p, x0)])


def references_for(problem: Problem, torques, speeds) -> np.ndarray:
    """Converter references [Hz] at which the motors deliver ``torques`` at ``speeds``."""
    motors = (problem.motors.slew, problem.motors.hoist)
    return np.array(
        [
            float(drives.supply_frequency(M, w, drives.motor_dict(m)))
            for M, w, m in zip(torques, speeds, motors, strict=True)
        ]
    )


def rope_of(problem: Problem) -> tuple[float, float]:
    """``(n, r)`` of the coordinate change: rope falls and drum radius of the built problem."""
    return float(problem.crane.n), float(problem.crane.r)


def to_model(Y, rope: tuple[float, float]):
    r"""Model coordinates ``X`` from the OCP's rope-stretch coordinates ``Y``.

    .. math:: \beta = (n u - s)/r, \qquad \dot\beta = (n \dot u - \dot s)/r,

    every other entry unchanged. ``Y`` is a numpy vector or has the states as rows, or is
    a CasADi expression. ``rope = (n, r)`` are numbers fixed when the OCP is built, not
    NLP parameters: any constant invertible map is a valid change of variables, so
    re-solving for a crane with another rope only makes ``s`` a slightly less apt
    coordinate.
    """
    n, r = rope
    if isinstance(Y, (ca.SX, ca.MX)):
        beta, beta_dot = (n * Y[5] - Y[1]) / r, (n * Y[11] - Y[7]) / r
        return ca.vertcat(Y[0], beta, Y[2:7], beta_dot, Y[8:])
    X = np.array(Y, dtype=float)
    X[1], X[7] = (n * X[5] - X[1]) / r, (n * X[11] - X[7]) / r
    return X


def from_model(X, rope: tuple[float, float]) -> np.ndarray:
    """The OCP's rope-stretch coordinates from model coordinates (inverse of :func:`to_model`)."""
    n, r = rope
    Y = np.array(X, dtype=float)
    Y[1], Y[7] = n * Y[5] - r * Y[1], n * Y[11] - r * Y[7]
    return Y


def build_crane_ocp(problem: Problem, implicit: bool = True) -> CraneOCP:
    """State the problem file's optimal control problem on the model's Functions.

    Parameters
    ----------
    problem
        A problem with an ``optimal:`` section.
    implicit
        State the dynamics in mass-matrix form ``E(X) Ẋ = F(X, w)`` with
        ``E = diag(I, M(q), I)`` (:attr:`CraneModel.mass_rhs`) rather than as
        ``Ẋ = f(X, w)`` with the model's symbolic ``M⁻¹``. The same feasible set and
        optimum; measured at N = 100 IPOPT converges to "Solve_Succeeded" (cost 8.1982)
        where the explicit form stalls at an acceptable point of higher cost (8.35),
        and it evaluates somewhat cheaper (``rhs`` itself, not ``M⁻¹``, is most of ``f``).
    """
    opt = _settings(problem)
    model = build_model(problem.model)
    p = parameter_vector(problem)
    X_init = initial_X(problem, model, p)
    x0 = X_init[:12]
    target = opt.target
    phi_T = 0.0 if target.slew_angle is None else target.slew_angle
    u_T = x0[5] + (0.0 if target.lowering is None else target.lowering)
    end = end_targets(problem, model, p, x0)
    M_ref = -problem.crane.C1 * end[0]  # the elastic torque the manoeuvre ends with
    P = np.concatenate([p, X_init, [phi_T, u_T, M_ref], end])

    n_p = len(p)
    Y = ca.SX.sym("X", N_OCP)  # the OCP state, rope-stretch coordinates
    w = ca.SX.sym("w", 2)
    Ps = ca.SX.sym("P", len(P))
    ps, Xi = Ps[:n_p], Ps[n_p : n_p + N_X]
    rope = rope_of(problem)
    X = to_model(Y, rope)  # model coordinates, for the model's Functions and the formulas
    x, f = X[:12], X[12:N_X]
    # The state derivative as the path and terminal functions receive it from the
    # transcription (no second evaluation of the dynamics at the same node).
    Ydot = ca.SX.sym("Xdot", N_OCP)
    Xdot = to_model(Ydot, rope)
    # Ẋ = T Ẏ with T = ∂X/∂Y (constant for given n, r); Ẏ's kinematic rows are Y's rates.
    T_y = ca.jacobian(X, Y)
    if implicit:
        M, rhs = model.mass_rhs(x, f, ps)
        # M q̈ = rhs with q̈ = T_v ÿ; the kinematic rows stay ẏ_q = y_v (identity).
        E = ca.diagcat(ca.SX.eye(6), ca.mtimes(M, T_y[6:12, 6:12]), ca.SX.eye(N_OCP - 12))
        dynamics = ca.Function(
            "F", [Y, w, Ps], [ca.vertcat(Y[6:12], rhs, w, 0)], ["X", "w", "P"], ["F"]
        )
        mass = ca.Function("E", [Y, w, Ps], [E], ["X", "w", "P"], ["E"])
        defect_scale = _defect_scale(model, p, X_init, rope)
    else:
        qdd = model.f(x, f, ps)[6:]
        ydd = ca.solve(T_y[6:12, 6:12], qdd)  # T_v is constant: a linear solve of numbers
        dynamics = ca.Function(
            "F", [Y, w, Ps], [ca.vertcat(Y[6:12], ydd, w, 0)], ["X", "w", "P"], ["Xdot"]
        )
        mass = defect_scale = None

    lim, wt = opt.limits, opt.weights
    named = {n: ps[k] for k, n in enumerate(model.parameter_names)}
    tau = model.drive_torques(x, f, ps)
    # The drive torques depend on (q̇, f) only: their rate is linear in Ẋ.
    tau_rate = ca.jtimes(tau, Y[:N_X], Ydot[:N_X])
    slip = ca.vertcat(
        (named["omega_01"] * f[0] / named["f_n1"] - named["i1"] * x[6]) / named["domega_cr1"],
        (named["omega_02"] * f[1] / named["f_n2"] - named["i2"] * x[7]) / named["domega_cr2"],
    )
    sig = _signals(model, x, ps)
    M_el1, peak = named["C1"] * (x[2] - x[0]), Y[N_X]
    nu_sq = sig["nu_r"] ** 2 + sig["nu_t"] ** 2
    path = ca.Function(
        "g",
        [Y, w, Ps, Ydot],
        [
            ca.vertcat(
                slip,
                tau_rate[0] / lim.torque_rate_slew,
                tau_rate[1] / lim.torque_rate_hoist,
                nu_sq / lim.sway**2,
                (M_el1 - peak) / _TORQUE_0,
                (-M_el1 - peak) / _TORQUE_0,
                *([M_el1 / lim.elastic_torque_slew] if lim.elastic_torque_slew else []),
            )
        ],
    )
    k = lim.slip_margin
    path_lb = np.array([-k, -k, -1.0, -1.0, -np.inf, -np.inf, -np.inf])
    path_ub = np.array([k, k, 1.0, 1.0, 1.0, 0.0, 0.0])
    if lim.elastic_torque_slew:  # the optional cap, |M_el1| <= M_cap
        path_lb, path_ub = np.append(path_lb, -1.0), np.append(path_ub, 1.0)

    T_n = opt.final_time
    M_ref = Ps[n_p + N_X + 2]
    stage = (
        wt.sway_rate * (sig["nu_r_dot"] ** 2 + sig["nu_t_dot"] ** 2) / _NU_DOT_0**2
        + wt.elastic * ((x[6] - x[8]) / _OMEGA_0) ** 2
        + wt.torque * ((M_el1 - M_ref) / _TORQUE_0) ** 2
        + wt.smoothness * ca.sumsqr(w) / _FDOT_0**2
    ) / T_n
    stage_cost = ca.Function("L", [Y, w, Ps], [stage])
    Tsym = ca.SX.sym("T")
    end_cost = wt.peak_torque * peak / _TORQUE_0
    if opt.free_final_time:
        end_cost += wt.time * Tsym
    terminal_cost = ca.Function("Phi", [Y, Ps, Tsym], [end_cost])

    terminal, t_lb, t_ub = _terminal(opt, model, (Y, X), w, Ps, named, (Ydot, Xdot))

    inf = np.inf
    x_lb = np.full(N_OCP, -inf)
    x_ub = np.full(N_OCP, inf)
    x_lb[N_X] = 0.0
    x_lb[8], x_ub[8] = -lim.slew_speed, lim.slew_speed
    x_lb[12:N_X], x_ub[12:N_X] = -lim.frequency_max, lim.frequency_max
    x_lb[5] = 0.1 * x0[5]  # the rope stays a rope
    statement = OCP(
        dynamics=dynamics,
        T=(opt.min_final_time, opt.final_time) if opt.free_final_time else opt.final_time,
        stage_cost=stage_cost,
        terminal_cost=terminal_cost,
        path=path,
        path_lb=path_lb,
        path_ub=path_ub,
        x_lb=x_lb,
        x_ub=x_ub,
        u_lb=np.full(2, -lim.frequency_rate),
        u_ub=np.full(2, lim.frequency_rate),
        initial=ca.Function("h0", [Y, Ps], [X[:N_X] - Xi]),
        terminal=terminal,
        terminal_lb=t_lb,
        terminal_ub=t_ub,
        x_scale=_state_scale(X_init, rope),
        u_scale=np.full(2, lim.frequency_rate),
        control_rate=ControlRate(),
        mass=mass,
        defect_scale=defect_scale,
    )
    method = Collocation(
        N=int(opt.collocation.intervals),
        degree=int(opt.collocation.degree),
        scheme=opt.collocation.scheme,
    )
    guess = ramp_guess(problem, model, p, X_init, method.N)
    return CraneOCP(statement, P, X_init, guess, opt, method, rope)


_N_END = 17  # length of end_targets()


def _relative_positions(x: np.ndarray, c) -> np.ndarray:
    """``(α − φ, n u − β r, ψ − φ, x)``: what an equilibrium fixes (φ and u are free)."""
    return np.array([x[0] - x[2], c.n * x[5] - x[1] * c.r, x[3] - x[2], x[4]])


def end_targets(problem: Problem, model, p: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """The equilibrium the manoeuvre ends in, solved from the model (Newton on q̈ = 0).

    Returns ``(pos_a[4], dpos/du[4], q̇_end[6], f_end[2], u_a)``: the relative positions
    (spring deflection, rope stretch, load lag, load radius) at rope length ``u_a`` and
    their slope with ``u`` (the load swings out a little further on a longer rope), the
    velocities and the converter references. Start-up: steady motion at the rated
    frequencies; braking and cycle: rest, held by the references that balance the elastic
    torques. Two equilibria, at the start and the expected final rope length, give the
    slope, so the end state is right for whatever rope length the optimiser arrives at.
    """
    opt = _settings(problem)
    c = problem.crane
    u_a = float(x0[5])
    if opt.kind == "startup":
        f_end = np.array([problem.motors.slew.f_n, problem.motors.hoist.f_n])
        a = equilibrium.steady_motion(model, p, u_a, f_end)
        u_b = u_a + max(a.lowering_speed * opt.final_time, 1.0)
        b = equilibrium.steady_motion(model, p, u_b, f_end)
    else:
        lowering = opt.target.lowering or 0.0
        u_b = u_a + max(lowering, 1.0)
        a, b = equilibrium.rest(model, p, u_a), equilibrium.rest(model, p, u_b)
        f_end = references_for(problem, b.tau, b.x[6:8])
    pos_a, pos_b = _relative_positions(a.x, c), _relative_positions(b.x, c)
    slope = (pos_b - pos_a) / (u_b - u_a)
    return np.concatenate([pos_a, slope, b.x[6:12], f_end, [u_a]])


def _defect_scale(
    model: CraneModel, p: np.ndarray, X_init: np.ndarray, rope: tuple[float, float]
) -> np.ndarray:
    """Row scale of the implicit defects ``E Ẏ − F``: typical ``|E| s_Y`` per row.

    The velocity rows are momenta balances, ``M T_v ÿ = rhs``, whose entries reach ~5e6
    (the slewing part's inertia); dividing by ``|M(q₀) T_v| s_ẏ`` makes them O(1) like
    the explicit form's rows. ``M`` changes little over a manoeuvre (load radius, rope
    length), so the initial state's is representative.
    """
    scale = _state_scale(X_init, rope)
    T = to_model(np.eye(N_OCP), rope)  # the map is linear: its columns are T's
    M = np.array(model.mass_matrix(X_init[:6], p)) @ T[6:12, 6:12]
    scale[6:12] = np.abs(M) @ scale[6:12]
    return scale


def _state_scale(X_init: np.ndarray, rope: tuple[float, float]) -> np.ndarray:
    """Variable scaling of the OCP state ``Y`` (typical magnitudes)."""
    scale = _X_SCALE.copy()
    Y_init = from_model(X_init, rope)
    scale[1] = max(scale[1], abs(Y_init[1]))  # rope stretch, ~ m g / (n C2)
    scale[4] = max(scale[4], abs(X_init[4]))
    scale[5] = max(scale[5], abs(X_init[5]))
    return scale


def _signals(model: CraneModel, x, ps) -> dict:
    y = model.sway(x, ps)
    return {name: y[k] for k, name in enumerate(("nu_r", "nu_t", "nu_r_dot", "nu_t_dot"))}


def _terminal(opt: Optimal, model, states, w, Ps, named, rates):
    """Terminal conditions, from the model's own accelerations (its equilibrium).

    Fixed final time: the state is *on* the equilibrium manifold — steady motion at the
    rated frequencies for a start-up (q̈ = 0, α̇ = φ̇ = ψ̇, ẋ = 0, β̇ r = n u̇, f = f_n), rest for
    braking and cycle (q̇ = 0, q̈ = 0). Free final time: the same without the load's four
    pendulum conditions, replaced by a bound on the amplitude of the sway it will keep,

        A² = (ẍ² + z x ψ̈²)/(u ω²)² + (ν̇_r² + ν̇_t²)/ω²,   ω² = g/u,

    the sway about the (unknown) steady position estimated from the pendulum's own
    restoring acceleration (Δν ≈ −ν̈/ω²) and rate.
    """
    (Y, X), (Ydot, Xdot) = states, rates  # OCP and model coordinates of the same state
    x, f = X[:12], X[12:N_X]
    n_p = len(model.parameter_names)
    phi_T, u_T = Ps[n_p + N_X], Ps[n_p + N_X + 1]
    end = Ps[n_p + N_X + 3 : n_p + N_X + 3 + _N_END]
    pos_a, slope, qd_end, f_end, u_a = end[0:4], end[4:8], end[8:14], end[14:16], end[16]
    qd, qdd = x[6:], Xdot[6:12]
    u = x[5]
    pos = ca.vertcat(x[0] - x[2], named["n"] * u - x[1] * named["r"], x[3] - x[2], x[4])
    # Rows in units of typical deviations: 1 mrad, 1 mm, 1 mrad, 1 cm; 0.01 rad/s, 0.1 rad/s
    # (drum), 0.01 m/s; 1 Hz. Linear in the state: the conditioning IPOPT needs at the end.
    dpos = (pos - (pos_a + slope * (u - u_a))) / ca.DM([1e-3, 1e-3, 1e-3, 1e-2])
    dvel = (qd - qd_end) / ca.DM([0.01, 0.1, 0.01, 0.01, 0.01, 0.01])
    # While lowering goes on the steady load radius grows: ẋ_end = (dx/du) u̇.
    dvel[4] = (qd[4] - slope[3] * qd[5]) / 0.01
    core = [dpos[0:2], dvel[[0, 1, 2, 5]], f - f_end]
    pendulum = [dpos[2:4], dvel[[3, 4]]]
    if opt.kind != "startup":
        if opt.target.slew_angle is not None:
            core.append(x[2] - phi_T)
        if opt.kind == "cycle" and opt.target.lowering is not None:
            core.append(x[5] - u_T)
    core = ca.vertcat(*core)
    if not opt.free_final_time:
        rows = ca.vertcat(core, *pendulum)
        zeros = np.zeros(rows.numel())
        return ca.Function("hf", [Y, w, Ps, Ydot], [rows]), zeros, zeros
    g, z = named["g"], named["z"]
    u = x[5]
    omega_sq = g / u
    sig = _signals(model, x, Ps[:n_p])
    amp_sq = (qdd[4] ** 2 + z * x[4] * qdd[3] ** 2) / (u * omega_sq) ** 2 + (
        sig["nu_r_dot"] ** 2 + sig["nu_t_dot"] ** 2
    ) / omega_sq
    rows = ca.vertcat(core, amp_sq / opt.residual_sway**2)
    lb = np.concatenate([np.zeros(core.numel()), [-np.inf]])
    ub = np.concatenate([np.zeros(core.numel()), [1.0]])
    return ca.Function("hf", [Y, w, Ps, Ydot], [rows]), lb, ub


def reference_profile(problem: Problem, X_init: np.ndarray, t: np.ndarray, T: float) -> np.ndarray:
    """Linear converter ramps (what a technician would set), as references on times ``t``.

    Start-up: from the holding references to f_n over T. Braking: from f_n to 0 over T.
    Cycle: a triangle reaching the peak that covers the target angle and lowering at
    average speed, back to the holding references at T.
    """
    opt = _settings(problem)
    s = np.clip(t / T, 0.0, 1.0)
    f0 = X_init[12:, None]
    f_n = np.array([[problem.motors.slew.f_n], [problem.motors.hoist.f_n]])
    if opt.kind == "startup":
        return f0 + (f_n - f0) * s
    if opt.kind == "braking":
        return f_n * (1 - s)
    m1, m2, c = problem.motors.slew, problem.motors.hoist, problem.crane
    omega_peak = 2 * opt.target.slew_angle / T
    lowering = opt.target.lowering or 0.0
    drum_peak = 2 * lowering / T * c.n / c.r
    f_peak = np.array(
        [[omega_peak * m1.i / m1.omega_0 * m1.f_n], [drum_peak * m2.i / m2.omega_0 * m2.f_n]]
    )
    return f0 + f_peak * (1 - np.abs(2 * s - 1))


def ramp_guess(problem: Problem, model, p, X_init, N: int) -> Guess:
    """Initial guess: simulate the linear reference ramps and sample on the OCP grid."""
    opt = _settings(problem)
    T = opt.final_time
    grid = np.linspace(0.0, T, N + 1)
    # A ramp over the whole horizon lags: the crane settles seconds after the references
    # do. Ramping over 60 % of it lets the simulated guess arrive near the end state.
    fraction = 1.0 if opt.kind == "cycle" else _GUESS_RAMP_FRACTION
    f = reference_profile(problem, X_init, grid, fraction * T)
    f = np.clip(f, -opt.limits.frequency_max, opt.limits.frequency_max)
    sim = Simulator(model, grid, "idas", 1e-6, 1e-8)
    try:
        tr = sim.run(X_init[:12], p, SupplyProgram.from_samples(grid, f))
        x = np.vstack([tr[name] for name in model.state_names])
        peak = float(np.max(np.abs(tr["M_el1"])))
    except Exception:  # noqa: BLE001 - a guess that cannot be simulated is still a guess
        x = np.repeat(X_init[:12, None], N + 1, axis=1)
        peak = problem.motors.slew.torque_limit_axis
    rates = np.diff(f, axis=1) / np.diff(grid)
    X = np.vstack([x, f, np.full((1, N + 1), peak)])
    return Guess(x=from_model(X, rope_of(problem)), u=rates, T=T)
