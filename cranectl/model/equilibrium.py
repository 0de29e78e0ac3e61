"""Equilibria of the model: rest, and steady slewing with steady lowering.

Both are found by Newton's method on the model's own accelerations, so they hold for any
crane the problem file describes (nothing here is a closed-form shortcut).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ProblemError
from .functions import CraneModel


@dataclass(frozen=True)
class SteadyMotion:
    """A steady operating point.

    Attributes
    ----------
    x : ndarray (nx,)
        State with column angle φ = 0 (with a speed loop's states: the integrator holding
        the torque, zero speed error).
    tau : ndarray (2,)
        Drive torques at the mechanism axes [N m].
    slew_speed : float
        Column speed Ω [rad/s].
    lowering_speed : float
        Rope-length rate u̇ [m/s].
    """

    x: np.ndarray
    tau: np.ndarray
    slew_speed: float
    lowering_speed: float


def _newton(residual: ca.Function, guess: np.ndarray, what: str) -> np.ndarray:
    opts = {"abstol": 1e-9, "max_iter": 100, "show_eval_warnings": False}
    solver = ca.rootfinder("eq", "newton", residual, opts)
    try:
        sol = np.array(solver(guess, 0)).ravel()
    except RuntimeError as exc:
        raise ProblemError("initial.state", f"no {what} found for this crane: {exc}") from None
    if not np.all(np.isfinite(sol)):
        raise ProblemError("initial.state", f"no {what} found for this crane (Newton diverged)")
    return sol


def rest(model: CraneModel, p: np.ndarray, u: float) -> SteadyMotion:
    """The crane at rest with rope length ``u``, held by the drive torques.

    Unknowns ``(α, β, ψ, x, M₁, M₂)`` with ``φ = 0`` and ``q̇ = 0`` solve ``q̈ = 0``.
    """
    pd = dict(zip(model.parameter_names, p, strict=True))
    w = ca.SX.sym("w", 6)
    dummy = ca.SX.sym("dummy")
    q = ca.vertcat(w[0], w[1], 0, w[2], w[3], u)
    x = ca.vertcat(q, ca.DM.zeros(6))
    residual = ca.Function("r", [w, dummy], [model.f_torque(x, w[4:6], p)[6:]])
    guess = np.array(
        [pd["M0"] / pd["C1"], (pd["n"] * u - pd["m"] * pd["g"] / (pd["n"] * pd["C2"])) / pd["r"],
         0.0, pd["z"], pd["M0"], -pd["m"] * pd["g"] * pd["r"] / pd["n"]]
    )  # fmt: skip
    sol = _newton(residual, guess, "rest state")
    xs = np.array([sol[0], sol[1], 0.0, sol[2], sol[3], u] + [0.0] * 6)
    xs = np.concatenate([xs, model.holding_drive_states(sol[4:6], p)])
    return SteadyMotion(x=xs, tau=sol[4:6], slew_speed=0.0, lowering_speed=0.0)


def steady_motion(
    model: CraneModel,
    p: np.ndarray,
    u: float,
    f_supply,
    x_rate: float = 0.0,
    d=None,
    psi_rate: float = 0.0,
) -> SteadyMotion:
    """Steady slewing and lowering driven by the motors at supply frequencies ``f_supply``.

    Unknowns ``(α, β, ψ, x, Ω, U)`` with ``φ = 0``, ``u`` given and
    ``q̇ = (Ω, nU/r, Ω, Ω + ψ̇_rel, ẋ, U)`` (and a speed loop's ``ξ, M_c``, whose rates vanish too:
    the motor at its reference speed) solve ``q̈ = 0``: drive and column at one speed, the
    transmission carrying the resistance, the load at its centrifugal equilibrium, the drum
    paying out rope at the steady lowering speed. ``x_rate`` is the load's radial speed
    ``ẋ`` [m/s] (0: the load at a fixed radius; while the rope pays out the centrifugal
    radius grows, ``ẋ = (dx/du) U``, and the Coriolis force ``2 m Ω ẋ`` then tilts the rope
    tangentially, ``ν_t ≈ 2Ωẋ/g``, which ``ψ`` carries). ``d``: a steady disturbance
    (:data:`cranectl.model.wind.DISTURBANCES`: wind on the load ``F_r, F_t`` [N], a column
    torque [N m]) the motion holds against, through ``f_disturbed`` (None: none): under a
    tangential wind the load leans by ``ν_t ≈ −F_t/(m g)`` and the column carries ``x F_t``
    beside ``M0``, so the drive's slip, the slewing speed and with it the centrifugal radius
    change too. ``psi_rate`` is ``ψ̇_rel = ψ̇ − Ω`` [rad/s] (0: the load at a fixed angle to
    the column; while the rope of a leaning load pays out, its tangential offset
    ``u ν_t`` grows, ``ψ̇_rel = (d(ψ − φ)/du) U``).
    """
    pd = dict(zip(model.parameter_names, p, strict=True))
    n_drive = len(model.drive_state_names)
    w = ca.SX.sym("w", 6 + n_drive)  # and the speed loops' states, whose rates vanish too
    dummy = ca.SX.sym("dummy")
    omega, U = w[4], w[5]
    q = ca.vertcat(w[0], w[1], 0, w[2], w[3], u)
    qd = ca.vertcat(omega, pd["n"] * U / pd["r"], omega, omega + float(psi_rate), float(x_rate), U)
    x = ca.vertcat(q, qd, w[6:])
    f_supply = np.asarray(f_supply, dtype=float)
    if d is None:
        qdd = model.f(x, f_supply, p)[6:]
    else:
        qdd = model.f_disturbed(x, f_supply, p, np.asarray(d, dtype=float))[6:]
    residual = ca.Function("r", [w, dummy], [qdd])
    sync1 = pd["omega_01"] * f_supply[0] / pd["f_n1"] / pd["i1"]
    sync2 = pd["omega_02"] * f_supply[1] / pd["f_n2"] / pd["i2"]
    guess = np.array(
        [pd["M0"] / pd["C1"], (pd["n"] * u - pd["m"] * pd["g"] / (pd["n"] * pd["C2"])) / pd["r"],
         0.0, pd["z"], 0.95 * sync1, sync2 * pd["r"] / pd["n"]]
    )  # fmt: skip
    held = model.holding_drive_states([pd["M0"], -pd["m"] * pd["g"] * pd["r"] / pd["n"]], p)
    guess = np.concatenate([guess, held])
    sol = _newton(residual, guess, "steady motion")
    xs = np.array(ca.Function("xs", [w], [x])(sol)).ravel()
    tau = np.array(model.drive_torques(xs, f_supply, p)).ravel()
    return SteadyMotion(x=xs, tau=tau, slew_speed=float(sol[4]), lowering_speed=float(sol[5]))


def paying_out(
    model: CraneModel, p: np.ndarray, u: float, f_supply, du: float = 0.5, d=None
) -> tuple[SteadyMotion, SteadyMotion | None]:
    r"""The true steady motion at rope length ``u`` while the rope pays out, and at ``u − δu``.

    While the drum pays out rope (``U = u̇ ≠ 0``) the centrifugal radius grows with the rope,
    so the steady load moves outwards at ``ẋ = (dx/du) U``: the motion is solved again with
    that radial speed (``dx/du`` from the radii at ``u`` and ``u − δu`` with ``ẋ = 0``). That
    speed gives the Coriolis tilt ``ν_t ≈ 2Ωẋ/g``, and it removes the spurious rope-damping
    force ``b ν̇_r`` of a load held at a fixed radius while ``u`` grows
    (``ν̇_r = (ẋ u − (x − z) u̇)/u²`` vanishes with ``x − z ∝ u``). ``d``: a steady
    disturbance, as in :func:`steady_motion` (the plant's steady wind); a load leaning under
    a tangential wind keeps its lean ``ν_t`` while its tangential offset grows with the rope,
    so the column-relative angle moves too, ``ψ̇ − Ω = (d(ψ − φ)/du) U``, from the same two
    solutions (0 without a tangential force: ``ψ = φ``).

    The one owner of the steady motion the manoeuvre ends in: the reports' steady reference
    (:func:`cranectl.simulation.steady.steady_reference`) and the OCP's end rows
    (:func:`cranectl.optimal.terminal.end_targets`) both read it.

    Returns
    -------
    (at_u, shorter)
        :class:`SteadyMotion` at ``u`` and at ``u − δu`` (both with the same ``ẋ``, ``ψ̇``);
        ``shorter`` is None when the model has no steady motion there.
    """
    u = float(u)
    st = steady_motion(model, p, u, f_supply, d=d)  # raises ProblemError if there is none
    try:
        shorter = steady_motion(model, p, u - du, f_supply, d=d)
    except ProblemError:
        return st, None
    if st.lowering_speed == 0:
        return st, shorter
    a, b = model.state(st.x), model.state(shorter.x)
    rates = {
        "x_rate": (a.x - b.x) / du * st.lowering_speed,
        "psi_rate": ((a.psi - a.phi) - (b.psi - b.phi)) / du * st.lowering_speed,
        "d": d,
    }
    at_u = steady_motion(model, p, u, f_supply, **rates)
    return at_u, steady_motion(model, p, u - du, f_supply, **rates)
