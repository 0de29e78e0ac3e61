"""Where the manoeuvre ends: the model's equilibrium, and the terminal rows built on it."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import ProblemError
from ..model import CraneModel, Names, equilibrium
from ..problem import Problem, Setup, bind
from ..problem.schema import Optimal
from ..problem.setup import references_for
from . import blocks
from .parameters import END_FIELDS, END_SPEEDS

#: What an equilibrium fixes (φ and u are free), the layout of ``end_pos`` in ``P``.
END_POSITIONS = Names(
    ("spring_deflection", "rope_stretch", "load_lag", "load_radius"), None, "end position"
)


def settings(problem: Problem) -> Optimal:
    """The problem's ``optimal:`` section (a clear error if it has none)."""
    if problem.optimal is None:
        raise ProblemError("optimal", "missing: this problem file has no optimal control section")
    return problem.optimal


def relative_positions(model: CraneModel, x, n, r):
    """``(α − φ, n u − β r, ψ − φ, x)`` (:data:`END_POSITIONS`), numeric or symbolic."""
    s = model.state(x)
    rows = (s.alpha - s.phi, n * s.u - s.beta * r, s.psi - s.phi, s.x)
    return ca.vertcat(*rows) if isinstance(x, (ca.SX, ca.MX)) else np.array(rows, dtype=float)


def end_targets(setup: Setup) -> dict[str, np.ndarray]:
    """The steady motion the manoeuvre ends in, solved from the model (Newton on q̈ = 0).

    Returns the :data:`~.parameters.END_FIELDS` of ``P``: the relative positions
    (spring deflection, rope stretch, load lag, load radius) at rope length ``u_e`` and
    their slope with ``u`` (the load swings out a little further on a longer rope), the
    velocities and the converter references. Start-up: the true steady motion at the rated
    frequencies with the rope paying out (:func:`~cranectl.model.equilibrium.paying_out`, the
    function the reports' steady reference reads: ``ẋ = (dx/du) u̇``, the Coriolis tilt in
    the load lag, no rope-damping force), at the rope length the manoeuvre is expected to
    end with, and its slope from ``δu`` shorter; braking and cycle: rest, held by the
    references that balance the elastic torques, at the start and the expected final rope
    length. The slope makes the end state right for whatever rope length the optimiser
    arrives at.
    """
    if setup.model.kind != "full":  # the end motion is the full model's, on any OCP model
        setup = bind(setup.problem)
    problem, model, p = setup.problem, setup.model, setup.p
    opt = settings(problem)
    c = problem.crane
    u_0 = float(model.state(setup.x0).u)
    if opt.kind == "startup":
        f_end = np.array([problem.motors.slew.f_n, problem.motors.hoist.f_n])
        lowering = equilibrium.steady_motion(model, p, u_0, f_end).lowering_speed
        # The rope pays out from rest: about half the steady speed on average.
        u_e = u_0 + 0.5 * lowering * opt.final_time
        end, shorter = equilibrium.paying_out(model, p, u_e, f_end, _DU)
        if shorter is None:
            raise ProblemError("optimal", f"no steady motion at rope length {u_e - _DU:.3g} m")
        u_a, a, b = u_e - _DU, shorter, end
    else:
        lowering = opt.target.lowering or 0.0
        u_a, u_e = u_0, u_0 + max(lowering, 1.0)
        a, b = equilibrium.rest(model, p, u_a), equilibrium.rest(model, p, u_e)
        f_end = references_for(problem, b.tau, model.state(b.x)[["alpha_dot", "beta_dot"]])
    pos_a = relative_positions(model, a.x, c.n, c.r)
    pos_b = relative_positions(model, b.x, c.n, c.r)
    slope = (pos_b - pos_a) / (u_e - u_a)
    values = (pos_b, slope, model.state(b.x).qd, f_end, u_e)
    return dict(zip(END_FIELDS, values, strict=True))


#: Rope-length step of the end motion's slope [m].
_DU = 0.5


#: Every end row a crane OCP may have, by key: what it constrains and its unit (a typical
#: deviation: 1 mrad, 1 mm, 1 cm; 0.01 rad/s, 0.1 rad/s for the drum, 0.01 m/s; 1 Hz). A
#: model has the rows of its own states: the control model (rigid rope, quasi-static drives)
#: has no rope stretch and no drive-speed, drum-speed or lowering-speed row.
END_ROWS = {
    "spring_deflection": ("end: spring deflection alpha - phi [mrad]", 1e-3),
    "rope_stretch": ("end: rope stretch n u - beta r [mm]", 1e-3),
    "alpha_dot": ("end: drive speed alpha_dot [0.01 rad/s]", 0.01),
    "beta_dot": ("end: drum speed beta_dot [0.1 rad/s]", 0.1),
    "phi_dot": ("end: column speed phi_dot [0.01 rad/s]", 0.01),
    "u_dot": ("end: lowering speed u_dot [0.01 m/s]", 0.01),
    "f1": ("end: slewing converter reference f1 [Hz]", 1.0),
    "f2": ("end: hoist converter reference f2 [Hz]", 1.0),
    # The load's pendulum conditions of a fixed final time.
    "load_lag": ("end: load lag psi - phi [mrad]", 1e-3),
    "load_radius": ("end: load radius x [cm]", 1e-2),
    "psi_dot": ("end: load slew rate psi_dot [0.01 rad/s]", 0.01),
    "x_dot": ("end: load radial speed x_dot [0.01 m/s]", 0.01),
}
_PENDULUM = ("load_lag", "load_radius", "psi_dot", "x_dot")
#: What each position row needs among the model's states.
_NEEDS = {"rope_stretch": "beta"}


def end_positions(model, x, p) -> dict:
    """The relative positions of :data:`END_POSITIONS` the model has, by name (symbolic)."""
    s, pv = model.state(x), model.params(p)
    out = {"spring_deflection": s.alpha - s.phi, "load_lag": s.psi - s.phi, "load_radius": s.x}
    if "beta" in model.states:
        out["rope_stretch"] = pv.n * s.u - s.beta * pv.r
    return out


def end_rows(v: blocks.Variables) -> dict:
    """Every end row of :data:`END_ROWS` the model has, by key, in its unit: the state on
    the steady motion of :func:`end_targets` (carried to the rope length reached by its
    slope; the load's radius grows with the rope, ``ẋ_end = (dx/du) u̇``)."""
    model = v.model
    s = model.state(v.x)
    pos_a, slope, qd_end, f_end, u_a = (v.param(name) for name in END_FIELDS)
    slope_at = END_POSITIONS.view(slope)
    ref = END_POSITIONS.view(pos_a + slope * (s.u - u_a))
    # Linear in the state: the conditioning IPOPT needs at the end.
    rows = {k: value - ref[k] for k, value in end_positions(model, v.x, v.p).items()}
    end_qd = Names(END_SPEEDS, None, "end velocity").view(qd_end)
    rows.update({k: s[k] - end_qd[k] for k in END_SPEEDS if k in model.states})
    rows["x_dot"] = s.x_dot - slope_at.load_radius * blocks.signal(v, "u_dot")
    rows.update(zip(blocks.REFERENCES, ca.vertsplit(v.f - f_end), strict=True))
    return {k: rows[k] / END_ROWS[k][1] for k in END_ROWS if k in rows}


#: The share of ``optimal.residual_sway`` a robust scenario crane's column-speed error at T
#: may leave as sway (:func:`terminal_conditions`).
KICK_SHARE = 0.5


def terminal_conditions(
    opt: Optimal, v: blocks.Variables, bounded_sway: bool = False, sway_only: bool = False
):
    """Terminal conditions, from the model's own accelerations (its equilibrium).

    Fixed final time: the state is *on* the steady motion (:func:`end_rows`) — at the
    rated frequencies for a start-up (q̈ = 0, α̇ = φ̇ = ψ̇, ẋ = (dx/du) u̇, β̇ r = n u̇,
    f = f_n), rest for braking and cycle (q̇ = 0, q̈ = 0). Free final time: the same without
    the load's four pendulum conditions, replaced by a bound on the amplitude of the sway it
    will keep,

        A² = (ẍ² + z x ψ̈²)/(u ω²)² + (ν̇_r² + ν̇_t²)/ω²,   ω² = g/u,

    the sway about the (unknown) steady position estimated from the pendulum's own
    restoring acceleration (Δν ≈ −ν̈/ω²) and rate. ``bounded_sway`` asks for the bound
    with a fixed final time too; ``sway_only`` keeps the bound alone, without the drive's
    end rows (the other cranes of a robust start-up, which follow the nominal crane's
    commands and need not be steady at T, only calm). Such a crane's column still moves
    to its own steady speed Ω_ss after T and carries the boom tip with it: a sway kick the
    estimate above does not see (measured on the robust start-up at ±20 % slip, the
    residual kept growing after T, 0.18 → 0.26 mrad). It is held to :data:`KICK_SHARE` of
    the bound,

        (√(z x) (φ̇ − Ω_ss)/u)² / ω² ≤ (KICK_SHARE · residual_sway)²,

    rather than added to ν̇_t (the optimiser then cancels the two, which the coupled column
    and pendulum do not: 0.46 mrad at +20 % slip) or made an end row (over-constrained;
    measured, a quarter of the bound already makes the paper's robust start-up infeasible).

    Returns the Function, its bounds and a name per row (for messages).
    """
    model = v.model
    s, acc, pv = model.state(v.x), model.state(v.xdot), model.params(v.p)
    rows = end_rows(v)
    keys = [k for k in rows if k not in _PENDULUM]
    core, names = [rows[k] for k in keys], [END_ROWS[k][0] for k in keys]
    if opt.kind != "startup":
        if opt.target.slew_angle is not None:
            core.append(s.phi - v.param("phi_T"))
            names.append("column angle phi - target [rad]")
        if opt.kind == "cycle" and opt.target.lowering is not None:
            core.append(s.u - v.param("u_T"))
            names.append("rope length u - target [m]")
    core = ca.vertcat(*core)
    args = [v.Y, v.w, v.P, v.Ydot]
    if not (opt.free_final_time or bounded_sway):
        all_rows = ca.vertcat(core, *(rows[k] for k in _PENDULUM))
        zeros = np.zeros(all_rows.numel())
        names += [END_ROWS[k][0] for k in _PENDULUM]
        return ca.Function("hf", args, [all_rows]), zeros, zeros, tuple(names)
    omega_sq = pv.g / s.u
    sig = blocks.sway(v)
    amp_sq = (acc.x_dot**2 + pv.z * s.x * acc.psi_dot**2) / (s.u * omega_sq) ** 2 + (
        sig["nu_r_dot"] ** 2 + sig["nu_t_dot"] ** 2
    ) / omega_sq
    extra, extra_names = [], []
    if sway_only:
        core, names = ca.SX(0, 1), []
        # Its drive is not steady at T: the column still moves to its steady speed Ω_ss
        # and carries the boom tip with it, a sway rate kick of √(z x)(φ̇ − Ω_ss)/u that
        # the pendulum's own estimate above does not see. Held to KICK_SHARE of the bound.
        omega_ss = Names(END_SPEEDS, None, "end velocity").view(v.param("end_qd")).phi_dot
        kick = ca.sqrt(pv.z * s.x) * (s.phi_dot - omega_ss) / s.u
        extra = [kick**2 / omega_sq / (KICK_SHARE * opt.residual_sway) ** 2]
        extra_names = ["column speed's sway kick^2 / (KICK_SHARE bound)^2"]
    rows = ca.vertcat(core, amp_sq / opt.residual_sway**2, *extra)
    lb = np.concatenate([np.zeros(core.numel()), [-np.inf] * (1 + len(extra))])
    ub = np.concatenate([np.zeros(core.numel()), [1.0] * (1 + len(extra))])
    names.append("residual sway amplitude^2 / bound^2")
    names += extra_names
    return ca.Function("hf", args, [rows]), lb, ub, tuple(names)
