"""Where the manoeuvre ends: the model's equilibrium, and the terminal rows built on it."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import ProblemError
from ..model import CraneModel, Names, equilibrium
from ..problem import Problem, Setup
from ..problem.schema import Optimal
from ..problem.setup import references_for
from . import blocks
from .parameters import END_FIELDS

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


#: Terminal rows every manoeuvre has, in units of typical deviations.
_CORE_NAMES = (
    "end: spring deflection alpha - phi [mrad]",
    "end: rope stretch n u - beta r [mm]",
    "end: drive speed alpha_dot [0.01 rad/s]",
    "end: drum speed beta_dot [0.1 rad/s]",
    "end: column speed phi_dot [0.01 rad/s]",
    "end: lowering speed u_dot [0.01 m/s]",
    "end: slewing converter reference f1 [Hz]",
    "end: hoist converter reference f2 [Hz]",
)
#: The load's pendulum conditions of a fixed final time.
_PENDULUM_NAMES = (
    "end: load lag psi - phi [mrad]",
    "end: load radius x [cm]",
    "end: load slew rate psi_dot [0.01 rad/s]",
    "end: load radial speed x_dot [0.01 m/s]",
)


#: Units of the end rows: typical deviations (1 mrad, 1 mm, 1 mrad, 1 cm; 0.01 rad/s,
#: 0.1 rad/s for the drum, 0.01 m/s).
_POSITION_UNITS = {
    "spring_deflection": 1e-3,
    "rope_stretch": 1e-3,
    "load_lag": 1e-3,
    "load_radius": 1e-2,
}
_SPEED_UNITS = {
    "alpha_dot": 0.01,
    "beta_dot": 0.1,
    "phi_dot": 0.01,
    "psi_dot": 0.01,
    "x_dot": 0.01,
    "u_dot": 0.01,
}


def terminal_conditions(
    opt: Optimal, v: blocks.Variables, bounded_sway: bool = False, sway_only: bool = False
):
    """Terminal conditions, from the model's own accelerations (its equilibrium).

    Fixed final time: the state is *on* the equilibrium manifold — steady motion at the
    rated frequencies for a start-up (q̈ = 0, α̇ = φ̇ = ψ̇, ẋ = 0, β̇ r = n u̇, f = f_n), rest for
    braking and cycle (q̇ = 0, q̈ = 0). Free final time: the same without the load's four
    pendulum conditions, replaced by a bound on the amplitude of the sway it will keep,

        A² = (ẍ² + z x ψ̈²)/(u ω²)² + (ν̇_r² + ν̇_t²)/ω²,   ω² = g/u,

    the sway about the (unknown) steady position estimated from the pendulum's own
    restoring acceleration (Δν ≈ −ν̈/ω²) and rate. ``bounded_sway`` asks for the bound
    with a fixed final time too; ``sway_only`` keeps the bound alone, without the drive's
    end rows (the other cranes of a robust start-up, which follow the nominal crane's
    commands and need not be steady at T, only calm).

    Returns the Function, its bounds and a name per row (for messages).
    """
    # Long: the rows by name, each in its unit, then the three kinds of end.
    model = v.model
    s, acc, pv = model.state(v.x), model.state(v.xdot), model.params(v.p)
    pos_a, slope, qd_end, f_end, u_a = (v.param(name) for name in END_FIELDS)
    slope_at = END_POSITIONS.view(slope)
    pos = END_POSITIONS.view(relative_positions(model, v.x, pv.n, pv.r))
    ref = END_POSITIONS.view(pos_a + slope * (s.u - u_a))
    # Linear in the state: the conditioning IPOPT needs at the end.
    dpos = {k: (pos[k] - ref[k]) / unit for k, unit in _POSITION_UNITS.items()}
    qd_names = Names([model.state_names[i] for i in model.indices(["qd"])], None, "velocity")
    end_qd = qd_names.view(qd_end)
    dvel = {k: (s[k] - end_qd[k]) / unit for k, unit in _SPEED_UNITS.items()}
    # While lowering goes on the steady load radius grows: ẋ_end = (dx/du) u̇.
    dvel["x_dot"] = (s.x_dot - slope_at.load_radius * s.u_dot) / _SPEED_UNITS["x_dot"]
    core = [dpos["spring_deflection"], dpos["rope_stretch"]]
    core += [dvel[k] for k in ("alpha_dot", "beta_dot", "phi_dot", "u_dot")] + [v.f - f_end]
    names = [*_CORE_NAMES]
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
        pendulum = [dpos["load_lag"], dpos["load_radius"], dvel["psi_dot"], dvel["x_dot"]]
        rows = ca.vertcat(core, *pendulum)
        zeros = np.zeros(rows.numel())
        names += _PENDULUM_NAMES
        return ca.Function("hf", args, [rows]), zeros, zeros, tuple(names)
    omega_sq = pv.g / s.u
    sig = blocks.sway(v)
    amp_sq = (acc.x_dot**2 + pv.z * s.x * acc.psi_dot**2) / (s.u * omega_sq) ** 2 + (
        sig["nu_r_dot"] ** 2 + sig["nu_t_dot"] ** 2
    ) / omega_sq
    if sway_only:
        core, names = ca.SX(0, 1), []
    rows = ca.vertcat(core, amp_sq / opt.residual_sway**2)
    lb = np.concatenate([np.zeros(core.numel()), [-np.inf]])
    ub = np.concatenate([np.zeros(core.numel()), [1.0]])
    names.append("residual sway amplitude^2 / bound^2")
    return ca.Function("hf", args, [rows]), lb, ub, tuple(names)
