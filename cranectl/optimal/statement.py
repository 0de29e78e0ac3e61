"""The crane's optimal control problem, stated once, on the model's own Functions.

:func:`crane_statement` turns a bound problem (either model, :func:`~cranectl.problem.bind`)
and a role into a model-agnostic :class:`~cranectl.transcription.OCP`; it knows the crane,
not the transcription, and it is the one place the crane OCP is constructed. The roles are
data: :class:`OpenLoop` (``optimize``: :func:`build_crane_ocp`) and
:class:`~.horizon.RecedingHorizon` (the IPOPT and the real-time MPC:
:func:`.receding.build_horizon_ocp`); every case is model × role × transcription × solver.

The OCP state is the model state extended by the two converter references,
``X = (x, f₁, f₂)``; the control is their rate ``w = ḟ`` (piecewise constant), so the
references are continuous and piecewise linear, the drive torques are continuous and the
Kloss motors can actually produce them. The drive torques are the Kloss torques of those
references, so an optimal profile is commandable by construction.

The OCP works in the model's OCP coordinates (rope stretch for the full model,
:mod:`cranectl.model.coordinates`) and is assembled from the pieces the MPC shares
(:mod:`.blocks`): dynamics, path rows, bounds, scaling.

Structure and numbers are apart: :class:`CraneOCP` is the statement, built once per
structure (model options, ``optimal:`` settings, grid); :meth:`CraneOCP.numbers` gives a
crane's numbers, the OCP parameter vector ``P`` (:mod:`.parameters`: the model parameters
``p``, the initial state, the targets and the end equilibrium) and a guess. Re-solving for
another crane (load mass, rope length) only changes ``P``; nothing is rebuilt.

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

from dataclasses import astuple, dataclass

import casadi as ca
import numpy as np

from ..errors import ProblemError
from ..problem import Problem, Setup
from ..problem.schema import Optimal, Weights
from ..transcription import (
    OCP,
    Collocation,
    ControlRate,
    Guess,
    LeastSquares,
    OCPResult,
    half_squares,
)
from . import blocks
from .blocks import PEAK, RATES, REFERENCES, Variables
from .guess import ramp_guess
from .horizon import CLOCK, SLACK, RecedingHorizon, horizon_costs, horizon_fields, soften
from .parameters import Fields, open_loop_fields
from .terminal import END_POSITIONS, end_targets, settings, terminal_conditions

_NU_DOT_0 = 0.01  # rad/s, normalisation of the sway-rate weight
_OMEGA_0 = 0.01  # rad/s, normalisation of the transmission-oscillation weight
_FDOT_0 = 1.0  # Hz/s, normalisation of the smoothness weight
_TORQUE_0 = 1e4  # N m, normalisation of the elastic-torque weight

#: What each path row constrains, in order (the cap row only when a cap is set).
PATH_ROWS = tuple(blocks.PATH_ROWS.values())


@dataclass(frozen=True)
class CraneNumbers:
    """One crane's numbers for a :class:`CraneOCP`: what changes without a rebuild.

    Attributes
    ----------
    parameters
        Numeric ``P``.
    X_init
        Initial state with the converter references (model coordinates).
    guess
        Initial guess, from a simulation of linear reference ramps (OCP coordinates).
    """

    parameters: np.ndarray
    X_init: np.ndarray
    guess: Guess


@dataclass(frozen=True, eq=False)
class CraneOCP:
    """A crane OCP's structure, ready for transcription (built once; see the module).

    Attributes
    ----------
    ocp
        The model-agnostic statement.
    settings
        The problem file's ``optimal:`` section.
    method
        Collocation settings.
    variables
        The statement's symbols and names (:class:`~.blocks.Variables`): the OCP state
        names, the parameter layout ``fields``, the coordinates ``coords``.
    row_names
        Constraint group -> what each row constrains (``path``, ``terminal``, and the
        state names for ``x_bound``, ``dynamics``).
    least_squares
        The costs in Gauss-Newton form (stage residuals, the peak's linear terminal term),
        for the SQP (``optimal.solver: sqp``); None with a free final time.
    """

    ocp: OCP
    settings: Optimal
    method: Collocation
    variables: Variables
    row_names: dict[str, tuple[str, ...]]
    least_squares: LeastSquares | None = None

    @property
    def fields(self) -> Fields:
        """The layout of ``P``."""
        return self.variables.fields

    @property
    def model(self):
        return self.variables.model

    def numbers(self, setup: Setup) -> CraneNumbers:
        """The numbers of the crane ``setup`` binds (same structure: model options and
        ``optimal:`` settings): ``P``, the initial state and the ramp guess."""
        guess = ramp_guess(setup, self.method.N, self.variables.coords)
        return CraneNumbers(numeric_parameters(setup, self.fields), setup.X_init, guess)

    def model_states(self, Y: np.ndarray) -> np.ndarray:
        """OCP states (rows of ``Y``, OCP coordinates) in model coordinates."""
        return self.variables.coords.to_model(Y)

    @property
    def ocp_model(self) -> str:
        """The model the OCP is stated on (``optimal.model``: its :attr:`kind`)."""
        return self.model.kind

    def references(self, Y: np.ndarray) -> np.ndarray:
        """The converter references (rows ``f1, f2``) of OCP states ``Y``."""
        return np.asarray(self.variables.states.take(np.asarray(Y), REFERENCES))

    def named_states(self, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The model's states by name, in model coordinates, of OCP states ``Y``."""
        X = self.variables.model_states.view(self.model_states(Y))
        return {name: X[name] for name in self.model.state_names}

    def plan(self, sol: OCPResult) -> dict[str, np.ndarray]:
        """Every OCP state of a solution on its grid by name, in model coordinates."""
        X = self.variables.model_states.view(self.model_states(np.asarray(sol.x_grid)))
        return X.dict()

    def sample(self, sol: OCPResult, name: str) -> np.ndarray:
        """A state of the solution on its grid by name, in model coordinates (``"f1"``,
        ``"phi_dot"``, ``"beta"``)."""
        return self.plan(sol)[name]

    def row_name(self, group: str, index: int) -> str:
        """What constraint row ``index`` of ``group`` constrains (for messages)."""
        names = self.row_names.get(group, ())
        return names[index] if 0 <= index < len(names) else f"{group}[{index}]"


def hold_duration(problem: Problem) -> float:
    """Re-simulated hold after the manoeuvre: the file's value, default 2.5 pendulum periods."""
    opt = settings(problem)
    return 2.5 * problem.pendulum_period if opt.hold is None else opt.hold


def build_crane_ocp(
    setup: Setup,
    implicit: bool | None = None,
    bounded_sway: bool = False,
    sway_only: bool = False,
) -> CraneOCP:
    """State the problem file's optimal control problem on the model's Functions.

    Parameters
    ----------
    setup
        A problem with an ``optimal:`` section bound to the model the OCP is stated on
        (:func:`~cranectl.problem.bind`: the full model, or ``model="control"``). Its crane
        sets only the scales and the coordinates (typical magnitudes); the numbers of any
        crane enter through :meth:`CraneOCP.numbers`.
    implicit
        State the dynamics in mass-matrix form ``E(X) Ẋ = F(X, w)`` with
        ``E = diag(I, M(q), I)`` (:attr:`CraneModel.mass_rhs`) rather than as
        ``Ẋ = f(X, w)`` with the model's symbolic ``M⁻¹``. The same feasible set and
        optimum; measured at N = 100 IPOPT converges to "Solve_Succeeded" (cost 8.1982)
        where the explicit form stalls at an acceptable point of higher cost (8.35),
        and it evaluates somewhat cheaper (``rhs`` itself, not ``M⁻¹``, is most of ``f``).
        Default: implicit for collocation (its defects take ``E Ẋ − F``), explicit for
        multiple shooting (RK4 needs ``Ẋ``).
    bounded_sway
        End with the residual sway bounded by ``optimal.residual_sway`` instead of the
        pendulum exactly at rest, also for a fixed final time; ``sway_only`` without the
        drive's end rows (see :func:`~.terminal.terminal_conditions`).
    """
    opt = settings(setup.problem)
    if setup.model.kind == "control" and opt.free_final_time:
        raise ProblemError(
            "optimal.model",
            "is 'control', which states the manoeuvre with a fixed final time; a free final "
            "time needs optimal.model: full",
        )
    if implicit is None:
        implicit = opt.transcription == "collocation"
    statement = crane_statement(setup, OpenLoop(bounded_sway, sway_only), implicit)
    col = opt.collocation
    method = Collocation(N=int(col.intervals), degree=int(col.degree), scheme=col.scheme)
    return CraneOCP(
        statement.ocp, opt, method, statement.variables, statement.row_names,
        statement.least_squares,
    )  # fmt: skip


@dataclass(frozen=True)
class OpenLoop:
    """The open-loop role: start at ``X_init``, end on the steady motion (fixed final time) or
    with the sway bounded (free final time, ``bounded_sway``; ``sway_only``: without the
    drive's end rows), the peak elastic torque as an extra state (its plateau rows), the
    cost of the module docstring."""

    bounded_sway: bool = False
    sway_only: bool = False


@dataclass(frozen=True, eq=False)
class Statement:
    """What :func:`crane_statement` builds: the OCP, its symbols and names, and (receding
    horizon) the cost's least-squares residuals."""

    ocp: OCP
    variables: Variables
    row_names: dict[str, tuple[str, ...]]
    least_squares: LeastSquares | None = None


def crane_statement(setup: Setup, role: OpenLoop | RecedingHorizon, implicit: bool) -> Statement:
    """The crane OCP on ``setup``'s model in ``role``: the one place it is stated.

    The model gives the rows it has (:func:`.blocks.path_rows` drops what it makes
    structurally zero, :func:`.terminal.end_rows` names the end rows of its states); the
    role adds its extra state and controls, its parameters, its cost and its end; the
    numbers (the rope bound from ``u₀``, the scales from the crane) are the crane's.
    ``implicit``: the dynamics in mass-matrix form (collocation) or explicit (shooting).
    """
    # Long: one OCP(...) for every case, each field from a shared piece or the role's.
    problem, model = setup.problem, setup.model
    lim = settings(problem).limits
    receding = isinstance(role, RecedingHorizon)
    if receding:
        fields = horizon_fields(model, role.N, role.sway_reference)
        v = blocks.variables(model, model.coordinates(setup.p), (CLOCK,), (*RATES, SLACK), fields)
        F, E = blocks.dynamics(v, implicit, [1], d=v.param("d"))
    else:
        fields = open_loop_fields(model)
        v = blocks.variables(model, model.coordinates(setup.p), (PEAK,), RATES, fields)
        F, E = blocks.dynamics(v, implicit, [0])
    args, arg_names = [v.Y, v.w, v.P], ["X", "w", "P"]
    path, path_lb, path_ub, path_names = blocks.path_rows(v, lim)
    x_lb, x_ub = blocks.state_bounds(v, lim, float(model.state(setup.x0).u))
    rate = np.full(len(RATES), lim.frequency_rate)
    initial = v.model_states.take(v.X, [*model.state_names, *REFERENCES]) - v.param("X_init")
    names = {
        "path": path_names,
        "initial": tuple(n for n in v.states.names if n not in (PEAK, CLOCK)),
        "x_bound": v.states.names,
        "dynamics": v.states.names,
        "u_bound": ("slewing reference rate f1_dot [Hz/s]", "hoist reference rate f2_dot [Hz/s]"),
    }
    lsq = None
    if receding:
        costs, lsq, slack = horizon_costs(v, role)
        path, path_lb, path_ub = soften(path, path_lb, path_ub, slack)
        initial = ca.vertcat(initial, v.y(CLOCK))
        terminal, t_lb, t_ub = None, None, None
        T, extra_scale, u_lb = role.horizon, {CLOCK: role.horizon}, [*-rate, 0.0]
        u_ub, u_scale, control_rate = [*rate, np.inf], [*rate, 1.0], None
        names["initial"] += (CLOCK,)
        names["u_bound"] += ("slack",)
    else:
        opt = settings(problem)
        costs, lsq = _costs(opt, v)
        terminal, t_lb, t_ub, names["terminal"] = terminal_conditions(opt, v, *astuple(role))
        T = (opt.min_final_time, opt.final_time) if opt.free_final_time else opt.final_time
        extra_scale, u_lb, u_ub, u_scale, control_rate = {}, -rate, rate, rate, ControlRate()
    ocp = OCP(
        dynamics=ca.Function("F", args, [F], arg_names, ["F" if implicit else "Xdot"]),
        T=T,
        **costs,
        path=ca.Function("g", [*args, v.Ydot], [path]),
        path_lb=path_lb,
        path_ub=path_ub,
        x_lb=x_lb,
        x_ub=x_ub,
        u_lb=u_lb,
        u_ub=u_ub,
        initial=ca.Function("h0", [v.Y, v.P], [initial]),
        terminal=terminal,
        terminal_lb=t_lb,
        terminal_ub=t_ub,
        x_scale=blocks.state_scale(v, setup.x0, extra_scale),
        u_scale=u_scale,
        control_rate=control_rate,
        mass=ca.Function("E", args, [E], arg_names, ["E"]) if implicit else None,
        defect_scale=blocks.defect_scale(v, setup.p, setup.x0, extra_scale) if implicit else None,
    )
    return Statement(ocp, v, names, lsq)


def numeric_parameters(setup: Setup, fields: Fields | None = None) -> np.ndarray:
    """The numeric OCP parameter vector ``P`` of a bound problem (:mod:`.parameters`)."""
    fields = fields or open_loop_fields(setup.model)
    opt = settings(setup.problem)
    target = opt.target
    end = end_targets(setup)
    u0 = float(setup.model.state(setup.x0).u)
    values = {
        "p": setup.p,
        "X_init": setup.X_init,
        "phi_T": 0.0 if target.slew_angle is None else target.slew_angle,
        "u_T": u0 + (0.0 if target.lowering is None else target.lowering),
        # the elastic torque the manoeuvre ends with
        "M_ref": -setup.problem.crane.C1 * END_POSITIONS.view(end["end_pos"]).spring_deflection,
        **end,
    }
    return fields.pack(values)


def _costs(opt: Optimal, v: Variables) -> tuple[dict, LeastSquares | None]:
    """Stage cost ``L`` and terminal cost (see the module docstring), and their Gauss-Newton
    form: the stage cost is ``½‖r‖²`` of its weighted terms (a term ``c e²`` is the residual
    ``√(2c) e``), the terminal cost the peak's linear weight (none with a free final time,
    whose ``w_t T`` is no function of the state)."""
    wt: Weights = opt.weights
    sig = blocks.sway(v)
    M_el1, peak = blocks.elastic_torque(v), v.y(PEAK)
    terms = [
        (wt.sway_rate, sig["nu_r_dot"] / _NU_DOT_0),
        (wt.sway_rate, sig["nu_t_dot"] / _NU_DOT_0),
        (wt.elastic, blocks.transmission_rate(v) / _OMEGA_0),
        (wt.torque, (M_el1 - v.param("M_ref")) / _TORQUE_0),
        (wt.smoothness, v.w / _FDOT_0),
    ]
    r = ca.vertcat(*(np.sqrt(2.0 * c / opt.final_time) * e for c, e in terms))
    residual = ca.Function("r", [v.Y, v.w, v.P], [r])
    T = ca.SX.sym("T")
    peak_cost = ca.Function("Phi_lin", [v.Y, v.P], [wt.peak_torque * peak / _TORQUE_0])
    end_cost = peak_cost(v.Y, v.P) + (wt.time * T if opt.free_final_time else 0)
    costs = {
        "stage_cost": half_squares(residual, "L"),
        "terminal_cost": ca.Function("Phi", [v.Y, v.P, T], [end_cost]),
    }
    lsq = None if opt.free_final_time else LeastSquares(stage=residual, terminal_linear=peak_cost)
    return costs, lsq
