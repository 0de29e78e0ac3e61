r"""The crane OCP stated on the control model (``optimal.model: control``).

The same problem as :mod:`.statement` (the same parameter vector ``P``, limits, cost and
end equilibrium), on the 8-state control model (:mod:`cranectl.model.reduced`) instead of
the full model. The OCP state is ``X = (x, f₁, f₂, M̂)``: the control state, the converter
references and the peak elastic torque of the min-max; the control is ``w = ḟ``. The
dynamics are an explicit ODE, not stiff (largest |λ| ≈ 1.3–1.6 1/s along a start-up), so
multiple shooting with RK4 integrates them in one or two steps per interval.

Rows (compare :data:`.statement.PATH_ROWS`): the slip ratios of both motors (the stable
Kloss branch the model is valid on), the slewing torque rate ``Ṁ₁ = ∂M₁/∂(x, f)·(ẋ, ḟ)``
(the hoist delivers the static rope torque, a constant: its rate row is identically zero
and left out), the sway limit and the peak-torque plateau. Terminal rows (fixed final
time): the end equilibrium's relative positions ``α − φ``, ``ψ − φ``, ``x`` and speeds
``φ̇``, ``ψ̇``, ``ẋ`` (all with the slope in ``u`` of :func:`.terminal.end_targets`) and the
references; the drive speed and the rope rate follow from those on the control model.

The cost is stated once, as residuals (``least_squares``): the stage cost is
:math:`\tfrac12\|r\|^2` of its weighted terms, the terminal cost the peak's linear weight,
the Gauss-Newton form the SQP (``optimal.solver: sqp``) linearises.

Fixed final time only (start-up, braking, cycle). An optimum on this model is always
re-simulated on the full model (:mod:`.optimizer`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ProblemError
from ..model.reduced import ReducedModel, build_reduced_model
from ..problem import Problem, Setup, bind
from ..transcription import (
    OCP,
    Collocation,
    ControlRate,
    Guess,
    LeastSquares,
    OCPResult,
    half_squares,
)
from . import parameters
from .guess import ramp_guess
from .parameters import Fields, open_loop_fields
from .statement import _FDOT_0, _NU_DOT_0, _OMEGA_0, _TORQUE_0, CraneNumbers, numeric_parameters
from .terminal import END_POSITIONS, settings

PATH_ROWS = (
    "slip speed / critical slip speed, slewing motor (stable Kloss branch)",
    "slip speed / critical slip speed, hoist motor (stable Kloss branch)",
    "slewing torque rate / limit",
    "(rope deviation nu / sway limit)^2",
    "peak elastic torque plateau (+) [10 kN m]",
    "peak elastic torque plateau (-) [10 kN m]",
    "slewing elastic torque / cap",
)
TERMINAL_ROWS = (
    "end: spring deflection alpha - phi [mrad]",
    "end: load lag psi - phi [mrad]",
    "end: load radius x [cm]",
    "end: column speed phi_dot [0.01 rad/s]",
    "end: load slew rate psi_dot [0.01 rad/s]",
    "end: load radial speed x_dot [0.01 m/s]",
    "end: slewing converter reference f1 [Hz]",
    "end: hoist converter reference f2 [Hz]",
)
_NX = 8  # control-model state


@dataclass(frozen=True, eq=False)
class ControlCraneOCP:
    """The crane OCP on the control model (states ``(x, f, M̂)``), with the interface of
    :class:`~.statement.CraneOCP` the optimiser reads (``numbers``, ``plan``, ``row_name``).

    It still carries the numbers of the crane it was built for (``parameters``, ``X_init``,
    ``guess``); :meth:`numbers` gives another crane's without a rebuild.
    """

    ocp: OCP
    parameters: np.ndarray
    X_init: np.ndarray
    guess: Guess
    settings: object
    method: Collocation
    row_names: dict[str, tuple[str, ...]]
    model: ReducedModel
    fields: Fields
    #: The costs in Gauss-Newton form (stage residuals, the peak's linear terminal term).
    least_squares: LeastSquares | None = None
    ocp_model = "control"

    def numbers(self, setup: Setup) -> CraneNumbers:
        """``P``, the initial state and the guess of the crane ``setup`` binds."""
        P = numeric_parameters(setup, self.fields)
        return CraneNumbers(P, setup.X_init, _guess(self.model, setup, self.method.N))

    def plan(self, sol: OCPResult) -> dict[str, np.ndarray]:
        """The OCP's states on its grid by name (control-model states, references, peak)."""
        return dict(zip(self.state_names, np.asarray(sol.x_grid), strict=True))

    def sample(self, sol: OCPResult, name: str) -> np.ndarray:
        """One OCP state of a solution on its grid by name."""
        return self.plan(sol)[name]

    def row_name(self, group: str, index: int) -> str:
        """What constraint row ``index`` of ``group`` constrains (for messages)."""
        names = self.row_names.get(group, ())
        return names[index] if 0 <= index < len(names) else f"{group}[{index}]"

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the OCP states."""
        return ocp_state_names(self.model)

    def references(self, Y: np.ndarray) -> np.ndarray:
        """The converter references (rows ``f1, f2``) of OCP states ``Y``."""
        return np.asarray(Y)[_NX : _NX + 2]

    def named_states(self, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The control model's states by name (they are full-model quantities too)."""
        return dict(zip(self.model.state_names, np.asarray(Y)[:_NX], strict=True))


def ocp_state_names(model: ReducedModel) -> tuple[str, ...]:
    """``(x, f₁, f₂, M̂)`` by name."""
    return (*model.state_names, "f1", "f2", "peak_elastic_torque")


def build_control_ocp(problem: Problem | Setup) -> ControlCraneOCP:
    """State the problem file's OCP on the control model (see the module docstring)."""
    # Long: it lists the statement's fields in one OCP(...) call, as build_crane_ocp does.
    opt = settings(problem.problem if isinstance(problem, Setup) else problem)
    if opt.free_final_time:
        raise ProblemError(
            "optimal.model",
            "is 'control', which states the manoeuvre with a fixed final time; a free final "
            "time needs optimal.model: full",
        )
    setup = problem if isinstance(problem, Setup) else bind(problem)
    problem = setup.problem
    model = build_reduced_model(problem.model)
    P = numeric_parameters(setup)
    X, w, Ps = ca.SX.sym("X", _NX + 3), ca.SX.sym("w", 2), ca.SX.sym("P", P.size)
    Xdot = ca.SX.sym("Xdot", _NX + 3)
    x, f, peak = X[:_NX], X[_NX : _NX + 2], X[_NX + 2]
    p = parameters.get(Ps, "p")
    dynamics = ca.Function(
        "F", [X, w, Ps], [ca.vertcat(model.f(x, f, p), w, 0)], ["X", "w", "P"], ["Xdot"]
    )
    y = model.output(model.outputs(x, f, p))
    sway = model.sway_signals(x, p, f)
    lim, wt = opt.limits, opt.weights
    tau_rate = ca.jtimes(model.drive_torques(x, f, p)[0], X[: _NX + 2], Xdot[: _NX + 2])
    rows = [
        ca.vertcat(y.slip1, y.slip2),
        tau_rate / lim.torque_rate_slew,
        (sway["nu_r"] ** 2 + sway["nu_t"] ** 2) / lim.sway**2,
        (y.M_el1 - peak) / _TORQUE_0,
        (-y.M_el1 - peak) / _TORQUE_0,
    ]
    k = lim.slip_margin
    lb, ub = [-k, -k, -1.0, -np.inf, -np.inf, -np.inf], [k, k, 1.0, 1.0, 0.0, 0.0]
    if lim.elastic_torque_slew:
        rows.append(y.M_el1 / lim.elastic_torque_slew)
        lb, ub = [*lb, -1.0], [*ub, 1.0]
    # The stage cost's terms as one residual, L = ½‖r‖² (a term c·e² is √(2c)·e): the SQP's
    # Gauss-Newton Hessian (optimal.solver: sqp) is JᵀJ of exactly these terms.
    terms = [
        (wt.sway_rate, sway["nu_r_dot"] / _NU_DOT_0),
        (wt.sway_rate, sway["nu_t_dot"] / _NU_DOT_0),
        (wt.elastic, (y.alpha_dot - y.phi_dot) / _OMEGA_0),
        (wt.torque, (y.M_el1 - parameters.get(Ps, "M_ref")) / _TORQUE_0),
        (wt.smoothness, w / _FDOT_0),
    ]
    r = ca.vertcat(*(np.sqrt(2.0 * c / opt.final_time) * e for c, e in terms))
    residual = ca.Function("r", [X, w, Ps], [r])
    T = ca.SX.sym("T")
    peak_cost = ca.Function("Phi_lin", [X, Ps], [wt.peak_torque * peak / _TORQUE_0])
    least_squares = LeastSquares(stage=residual, terminal_linear=peak_cost)
    x_init = model.from_full(parameters.get(Ps, "X_init")[:12], p)
    initial = ca.vertcat(x_init, parameters.get(Ps, "X_init")[12:14])
    x_lb, x_ub = np.full(_NX + 3, -np.inf), np.full(_NX + 3, np.inf)
    names = ocp_state_names(model)
    i = {n: names.index(n) for n in names}
    x_lb[i["peak_elastic_torque"]] = 0.0
    x_lb[i["phi_dot"]], x_ub[i["phi_dot"]] = -lim.slew_speed, lim.slew_speed
    for n in ("f1", "f2"):
        x_lb[i[n]], x_ub[i[n]] = -lim.frequency_max, lim.frequency_max
    x_lb[i["u"]] = 0.1 * setup.x0[model.index("u")]  # the rope stays a rope
    terminal, t_names = _terminal(opt, model, X, w, Ps, Xdot)
    statement = OCP(
        dynamics=dynamics,
        T=opt.final_time,
        stage_cost=half_squares(residual, "L"),
        terminal_cost=ca.Function("Phi", [X, Ps, T], [peak_cost(X, Ps)]),
        path=ca.Function("g", [X, w, Ps, Xdot], [ca.vertcat(*rows)]),
        path_lb=np.array(lb),
        path_ub=np.array(ub),
        x_lb=x_lb,
        x_ub=x_ub,
        u_lb=np.full(2, -lim.frequency_rate),
        u_ub=np.full(2, lim.frequency_rate),
        initial=ca.Function("h0", [X, Ps], [X[: _NX + 2] - initial]),
        terminal=terminal,
        terminal_lb=np.zeros(len(t_names)),
        terminal_ub=np.zeros(len(t_names)),
        x_scale=_state_scale(model, setup),
        u_scale=np.full(2, lim.frequency_rate),
        control_rate=ControlRate(),
    )
    c = opt.collocation
    method = Collocation(N=int(c.intervals), degree=int(c.degree), scheme=c.scheme)
    row_names = {
        "path": PATH_ROWS[: len(lb)],
        "terminal": t_names,
        "initial": names[: _NX + 2],
        "x_bound": names,
        "dynamics": names,
        "u_bound": ("slewing reference rate f1_dot [Hz/s]", "hoist reference rate f2_dot [Hz/s]"),
    }
    guess = _guess(model, setup, method.N)
    fields = open_loop_fields(setup.model)
    return ControlCraneOCP(
        statement, P, setup.X_init, guess, opt, method, row_names, model, fields, least_squares
    )


def _terminal(opt, model: ReducedModel, X, w, Ps, Xdot) -> tuple[ca.Function, tuple]:
    """The end-equilibrium rows of :data:`TERMINAL_ROWS`, and the targets of braking and
    cycle (column angle; cycle: rope length), with a name per row."""
    x, f = X[:_NX], X[_NX : _NX + 2]
    s = model.state(x)
    pos_a, slope, qd_end, f_end, u_a = (parameters.get(Ps, n) for n in parameters.END_FIELDS)
    # end_pos/end_slope hold (α − φ, rope stretch, ψ − φ, x); end_qd the six full rates.
    pos_a, slope = END_POSITIONS.view(pos_a), END_POSITIONS.view(slope)
    qd_end = dict(zip(("alpha_dot", "beta_dot", "phi_dot", "psi_dot", "x_dot", "u_dot"),
                      ca.vertsplit(qd_end), strict=True))  # fmt: skip
    du = s.u - u_a
    lowering = model.output(model.outputs(x, f, parameters.get(Ps, "p"))).u_dot
    rows = ca.vertcat(
        (s.alpha - s.phi - (pos_a.spring_deflection + slope.spring_deflection * du)) / 1e-3,
        (s.psi - s.phi - (pos_a.load_lag + slope.load_lag * du)) / 1e-3,
        (s.x - (pos_a.load_radius + slope.load_radius * du)) / 1e-2,
        (s.phi_dot - qd_end["phi_dot"]) / 0.01,
        (s.psi_dot - qd_end["psi_dot"]) / 0.01,
        (s.x_dot - slope.load_radius * lowering) / 0.01,  # the steady radius grows with u
        f - f_end,
    )
    names = list(TERMINAL_ROWS)
    if opt.kind != "startup" and opt.target.slew_angle is not None:
        rows = ca.vertcat(rows, s.phi - parameters.get(Ps, "phi_T"))
        names.append("column angle phi - target [rad]")
    if opt.kind == "cycle" and opt.target.lowering is not None:
        rows = ca.vertcat(rows, s.u - parameters.get(Ps, "u_T"))
        names.append("rope length u - target [m]")
    return ca.Function("hf", [X, w, Ps, Xdot], [rows]), tuple(names)


def _state_scale(model: ReducedModel, setup) -> np.ndarray:
    """Typical magnitudes of ``(x, f, M̂)`` (load radius and rope length: their values)."""
    typical = {"alpha": 1.0, "phi": 1.0, "psi": 1.0, "x": 10.0, "u": 10.0}
    scale = [typical.get(n, 0.1) for n in model.state_names] + [50.0, 50.0, 1e5]
    for n in ("x", "u"):
        start = abs(float(setup.model.state(setup.x0)[n]))
        scale[model.index(n)] = max(scale[model.index(n)], start)
    return np.array(scale)


def _guess(model: ReducedModel, setup, N: int) -> Guess:
    """The full model's ramp guess, mapped to the control model's states."""
    coords = setup.model.coordinates(setup.p)
    full = ramp_guess(setup, N, coords)
    Xf = coords.to_model(np.asarray(full.x))
    n_full = setup.model.nx
    xc = np.array(model.from_full.map(N + 1)(Xf[:n_full], setup.p))
    return Guess(x=np.vstack([xc, Xf[n_full:]]), u=full.u, T=full.T)


def largest_eigenvalue(cocp: ControlCraneOCP) -> float:
    """max |λ| of the control model's Jacobian ``∂f/∂x`` along the OCP's guess [1/s]."""
    model, X = cocp.model, np.asarray(cocp.guess.x)
    p = parameters.get(cocp.parameters, "p")
    A = np.array(model.jacobian.map(X.shape[1])(X[:_NX], X[_NX : _NX + 2], p))
    A = A.reshape(model.nx, model.nx, -1, order="F")
    return max(float(np.max(np.abs(np.linalg.eigvals(A[:, :, k])))) for k in range(A.shape[2]))
