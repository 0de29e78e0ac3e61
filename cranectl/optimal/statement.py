"""The crane's optimal control problem, stated on the model's own Functions.

This module turns a :class:`~cranectl.problem.Problem` with an ``optimal:`` section into a
model-agnostic :class:`~cranectl.transcription.OCP`; it knows the crane, not the
transcription. The OCP state is the model state extended by the two converter references,
``X = (x, f₁, f₂)``; the control is their rate ``w = ḟ`` (piecewise constant), so the
references are continuous and piecewise linear, the drive torques are continuous and the
Kloss motors can actually produce them. The drive torques are the Kloss torques of those
references, so an optimal profile is commandable by construction.

The OCP works in rope-stretch coordinates (:mod:`.coordinates`).

The OCP parameter vector ``P`` (:mod:`.parameters`) holds the crane's parameters, the
initial state, the targets and the end equilibrium. Re-solving for another crane (load mass,
rope length) only changes ``P``; nothing is rebuilt.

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

from ..model import STATES, CraneModel, drives
from ..problem import Problem, Setup, bind
from ..problem.schema import Limits, Optimal, Weights
from ..transcription import OCP, Collocation, ControlRate, Guess
from . import parameters
from .coordinates import N_OCP, defect_scale, rope_of, state_scale, to_model
from .guess import ramp_guess
from .parameters import N_X
from .terminal import end_targets, settings, sway_signals, terminal_conditions

_NU_DOT_0 = 0.01  # rad/s, normalisation of the sway-rate weight
_OMEGA_0 = 0.01  # rad/s, normalisation of the transmission-oscillation weight
_FDOT_0 = 1.0  # Hz/s, normalisation of the smoothness weight
_TORQUE_0 = 1e4  # N m, normalisation of the elastic-torque weight

#: What each path row constrains, in order (the cap row only when a cap is set).
PATH_ROWS = (
    "slip speed / critical slip speed, slewing motor (stable Kloss branch)",
    "slip speed / critical slip speed, hoist motor (stable Kloss branch)",
    "slewing torque rate / limit",
    "hoist torque rate / limit",
    "(rope deviation nu / sway limit)^2",
    "peak elastic torque plateau (+) [10 kN m]",
    "peak elastic torque plateau (-) [10 kN m]",
    "slewing elastic torque / cap",
)
OCP_STATES = (*STATES[:1], "rope_stretch", *STATES[2:7], "rope_stretch_dot", *STATES[8:])
OCP_STATES = (*OCP_STATES, "f1", "f2", "peak_elastic_torque")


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
    row_names
        Constraint group -> what each row constrains (``path``, ``terminal``, and the
        state names for ``x_bound``, ``dynamics``).
    """

    ocp: OCP
    parameters: np.ndarray
    X_init: np.ndarray
    guess: Guess
    settings: Optimal
    method: Collocation
    rope: tuple[float, float]
    row_names: dict[str, tuple[str, ...]]

    #: The model the OCP is stated on (``optimal.model``).
    ocp_model = "full"

    def model_states(self, Y: np.ndarray) -> np.ndarray:
        """OCP states (rows of ``Y``, rope-stretch coordinates) in model coordinates."""
        return to_model(Y, self.rope)

    def references(self, Y: np.ndarray) -> np.ndarray:
        """The converter references (rows ``f1, f2``) of OCP states ``Y``."""
        return np.asarray(Y)[12:14]

    def named_states(self, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The model's states by name, in model coordinates, of OCP states ``Y``."""
        return dict(zip(STATES, self.model_states(Y)[:12], strict=True))

    def row_name(self, group: str, index: int) -> str:
        """What constraint row ``index`` of ``group`` constrains (for messages)."""
        names = self.row_names.get(group, ())
        return names[index] if 0 <= index < len(names) else f"{group}[{index}]"


def hold_duration(problem: Problem) -> float:
    """Re-simulated hold after the manoeuvre: the file's value, default 2.5 pendulum periods."""
    opt = settings(problem)
    return 2.5 * problem.pendulum_period if opt.hold is None else opt.hold


def build_crane_ocp(
    problem: Problem, implicit: bool = True, bounded_sway: bool = False, sway_only: bool = False
) -> CraneOCP:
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
    bounded_sway
        End with the residual sway bounded by ``optimal.residual_sway`` instead of the
        pendulum exactly at rest, also for a fixed final time; ``sway_only`` without the
        drive's end rows (see :func:`~.terminal.terminal_conditions`).
    """
    # Long: it lists the statement's fields in one OCP(...) call, each built by a helper.
    opt = settings(problem)
    setup = bind(problem)
    model, X_init, rope = setup.model, setup.X_init, rope_of(problem)
    P = numeric_parameters(setup)
    Y = ca.SX.sym("X", N_OCP)  # the OCP state, rope-stretch coordinates
    w = ca.SX.sym("w", 2)
    Ps = ca.SX.sym("P", P.size)
    # The state derivative as the path and terminal functions receive it from the
    # transcription (no second evaluation of the dynamics at the same node).
    Ydot = ca.SX.sym("Xdot", N_OCP)
    X, Xdot = to_model(Y, rope), to_model(Ydot, rope)
    dynamics, mass = _dynamics(model, Y, X, w, Ps, implicit)
    ps = parameters.get(Ps, "p")
    named = {n: ps[k] for k, n in enumerate(model.parameter_names)}
    path, path_lb, path_ub = _path(model, opt.limits, (Y, X), w, Ps, named, (Ydot, Xdot))
    stage_cost, terminal_cost = _costs(model, opt, Y, X, w, Ps, named)
    terminal, t_lb, t_ub, t_names = terminal_conditions(
        opt, model, (Y, X), w, Ps, named, (Ydot, Xdot), bounded_sway, sway_only
    )
    lim = opt.limits
    x_lb, x_ub = np.full(N_OCP, -np.inf), np.full(N_OCP, np.inf)
    x_lb[N_X] = 0.0
    x_lb[8], x_ub[8] = -lim.slew_speed, lim.slew_speed
    x_lb[12:N_X], x_ub[12:N_X] = -lim.frequency_max, lim.frequency_max
    x_lb[5] = 0.1 * X_init[5]  # the rope stays a rope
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
        initial=ca.Function("h0", [Y, Ps], [X[:N_X] - parameters.get(Ps, "X_init")]),
        terminal=terminal,
        terminal_lb=t_lb,
        terminal_ub=t_ub,
        x_scale=state_scale(X_init, rope),
        u_scale=np.full(2, lim.frequency_rate),
        control_rate=ControlRate(),
        mass=mass,
        defect_scale=defect_scale(model, setup.p, X_init, rope) if implicit else None,
    )
    method = Collocation(
        N=int(opt.collocation.intervals),
        degree=int(opt.collocation.degree),
        scheme=opt.collocation.scheme,
    )
    guess = ramp_guess(setup, method.N)
    n_path = path_lb.size
    names = {
        "path": PATH_ROWS[:n_path],
        "terminal": t_names,
        "initial": OCP_STATES[:N_X],
        "x_bound": OCP_STATES,
        "dynamics": OCP_STATES,
        "u_bound": ("slewing reference rate f1_dot [Hz/s]", "hoist reference rate f2_dot [Hz/s]"),
    }
    return CraneOCP(statement, P, X_init, guess, opt, method, rope, names)


def numeric_parameters(setup: Setup) -> np.ndarray:
    """The numeric OCP parameter vector ``P`` of a bound problem (:mod:`.parameters`)."""
    opt = settings(setup.problem)
    x0, target = setup.x0, opt.target
    end = end_targets(setup)
    values = {
        "p": setup.p,
        "X_init": setup.X_init,
        "phi_T": 0.0 if target.slew_angle is None else target.slew_angle,
        "u_T": x0[5] + (0.0 if target.lowering is None else target.lowering),
        # the elastic torque the manoeuvre ends with
        "M_ref": -setup.problem.crane.C1 * end["end_pos"][0],
        **end,
    }
    return parameters.pack(values)


def _dynamics(model: CraneModel, Y, X, w, Ps, implicit: bool):
    """``F`` (and the mass matrix ``E`` if implicit) of the OCP state ``Y``."""
    ps = parameters.get(Ps, "p")
    x, f = X[:12], X[12:N_X]
    # Ẋ = T Ẏ with T = ∂X/∂Y (constant for given n, r); Ẏ's kinematic rows are Y's rates.
    T_y = ca.jacobian(X, Y)
    if implicit:
        M, rhs = model.mass_rhs(x, f, ps)
        # M q̈ = rhs with q̈ = T_v ÿ; the kinematic rows stay ẏ_q = y_v (identity).
        E = ca.diagcat(ca.SX.eye(6), ca.mtimes(M, T_y[6:12, 6:12]), ca.SX.eye(N_OCP - 12))
        dynamics = ca.Function(
            "F", [Y, w, Ps], [ca.vertcat(Y[6:12], rhs, w, 0)], ["X", "w", "P"], ["F"]
        )
        return dynamics, ca.Function("E", [Y, w, Ps], [E], ["X", "w", "P"], ["E"])
    qdd = model.f(x, f, ps)[6:]
    ydd = ca.solve(T_y[6:12, 6:12], qdd)  # T_v is constant: a linear solve of numbers
    dynamics = ca.Function(
        "F", [Y, w, Ps], [ca.vertcat(Y[6:12], ydd, w, 0)], ["X", "w", "P"], ["Xdot"]
    )
    return dynamics, None


def _path(model: CraneModel, lim: Limits, states, w, Ps, named, rates):
    """The path rows of :data:`PATH_ROWS` and their bounds."""
    (Y, X), (Ydot, _) = states, rates
    ps = parameters.get(Ps, "p")
    x, f = X[:12], X[12:N_X]
    tau = model.drive_torques(x, f, ps)
    # The drive torques depend on (q̇, f) only: their rate is linear in Ẋ.
    tau_rate = ca.jtimes(tau, Y[:N_X], Ydot[:N_X])
    drive = [{k: named[f"{k}{i}"] for k in drives.DRIVE_PARAMETERS} for i in (1, 2)]
    slip = ca.vertcat(*(drives.slip_ratio(f[i], x[6 + i], drive[i]) for i in (0, 1)))
    sig = sway_signals(model, x, ps)
    M_el1, peak = named["C1"] * (x[2] - x[0]), Y[N_X]
    rows = [
        slip,
        tau_rate[0] / lim.torque_rate_slew,
        tau_rate[1] / lim.torque_rate_hoist,
        (sig["nu_r"] ** 2 + sig["nu_t"] ** 2) / lim.sway**2,
        (M_el1 - peak) / _TORQUE_0,
        (-M_el1 - peak) / _TORQUE_0,
    ]
    k = lim.slip_margin
    lb = [-k, -k, -1.0, -1.0, -np.inf, -np.inf, -np.inf]
    ub = [k, k, 1.0, 1.0, 1.0, 0.0, 0.0]
    if lim.elastic_torque_slew:  # the optional cap, |M_el1| <= M_cap
        rows.append(M_el1 / lim.elastic_torque_slew)
        lb, ub = [*lb, -1.0], [*ub, 1.0]
    path = ca.Function("g", [Y, w, Ps, Ydot], [ca.vertcat(*rows)])
    return path, np.array(lb), np.array(ub)


def _costs(model: CraneModel, opt: Optimal, Y, X, w, Ps, named):
    """Stage cost ``L`` and terminal cost (see the module docstring)."""
    wt: Weights = opt.weights
    ps = parameters.get(Ps, "p")
    x = X[:12]
    sig = sway_signals(model, x, ps)
    M_el1, peak = named["C1"] * (x[2] - x[0]), Y[N_X]
    M_ref = parameters.get(Ps, "M_ref")
    stage = (
        wt.sway_rate * (sig["nu_r_dot"] ** 2 + sig["nu_t_dot"] ** 2) / _NU_DOT_0**2
        + wt.elastic * ((x[6] - x[8]) / _OMEGA_0) ** 2
        + wt.torque * ((M_el1 - M_ref) / _TORQUE_0) ** 2
        + wt.smoothness * ca.sumsqr(w) / _FDOT_0**2
    ) / opt.final_time
    T = ca.SX.sym("T")
    end_cost = wt.peak_torque * peak / _TORQUE_0
    if opt.free_final_time:
        end_cost += wt.time * T
    return ca.Function("L", [Y, w, Ps], [stage]), ca.Function("Phi", [Y, Ps, T], [end_cost])
