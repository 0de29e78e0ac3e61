r"""The control model: the full model's energies with its fast modes eliminated.

Derived from the same energies as the full model (:mod:`.energies`, eqs. 2–4 of the paper)
by singular perturbation of its three fast modes (linearised on the stable Kloss branch:
−1214 1/s rope stretch, −591 1/s hoist-motor slip, −47 … −66 1/s slewing-motor slip):

1. **Rigid hoist rope.** The rope stretch ``s = n u − r β`` is held at its static value
   ``s₀ = m g/(n C₂)`` (so ``β = (n u − s₀)/r`` and ``u`` is the full model's rope length,
   static stretch included); its damped mode (b₂/μ ≈ 1208 1/s) has decayed.
2. **Quasi-static hoist motor.** ``I₂`` is neglected against the Kloss slope: the motor
   delivers the static rope torque ``M₂ = −m g r/n`` at its stable-branch slip ``δ₂``, so
   the drum speed and the rope-length rate are algebraic in the supply,
   ``u̇ = (r/n) β̇``, ``β̇ = (ω₀₂ f₂/f_n2 − δ₂ Δω_cr2)/i₂`` (:mod:`.quasistatic`).
3. **Quasi-static slewing motor.** ``I₁ α̈`` is neglected: the Kloss torque balances the
   transmission's spring and damper, ``0 = M₁(f₁, α̇) + C₁(φ − α) + b₁(φ̇ − α̇)``, solved for
   ``α̇`` (closed-form start, three Newton steps, :func:`.quasistatic.slewing_slip`). ``α``
   stays a state: the transmission spring and the column remain elastic.

What is left are Lagrange's equations (:mod:`.lagrange`) of the full ``T, P, R, Q`` for the
three dynamic coordinates ``(φ, ψ, x)``, rows of the full mass-matrix form with
``(α̇, β̇, u̇)`` substituted; the column sees ``M₁ − M₀`` through the spring and damper. The
rows' coupling to the rope acceleration, ``M_{(φ,ψ,x),u} ü``, is dropped: ``ü`` is the
derivative of an input (``ḟ₂``), and the term is ``m ν ü`` against the pendulum's ``m g ν``
(``ü/g`` below 0.5 % in a start-up). The state is

    x = (α, φ, ψ, x, u, φ̇, ψ̇, ẋ),  inputs f_s = (f₁, f₂) [Hz],  the full model's ``p``.

**Validity.** The reduction holds on the stable Kloss branch (``|δ| < 1``), where the slip
modes are fast and decaying: the OCP's slip limit keeps the drives there. It cannot model
a direct-on-line start (the motors cross the unstable branch, where the elastic drive
oscillation of 1.43 Hz appears) nor the rope's transient at a slack start. The largest
|λ| of its Jacobian along a start-up is about 1.6 1/s (the slewing drive's lag against the
spring), so RK4 is stable for steps up to ~1.7 s.

Wind enters as in the full model: the generalised force ``Jᵀ F`` (virtual work through
the load's position, :mod:`.wind`), rows ``(φ, ψ, x)``; the radial force's share on the
rope (row ``u``) is carried by the rigid rope.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from . import energies, quasistatic, wind
from .functions import PARAMETERS
from .functions import STATES as FULL_STATES
from .lagrange import mass_matrix_form
from .options import ModelOptions
from .protocol import NamedLayout

STATES = ("alpha", "phi", "psi", "x", "u", "phi_dot", "psi_dot", "x_dot")
INPUTS = ("f1", "f2")
#: Rows of the dynamic coordinates (φ, ψ, x) in the full model's ``q``.
_DYNAMIC = [2, 3, 4]
OUTPUTS = (
    FULL_STATES
    + ("phi_ddot", "psi_ddot", "x_ddot")
    + ("M1", "M2", "M_el1", "M_el2", "slip1", "slip2")
    + ("nu", "nu_dot", "nu_r", "nu_t", "nu_r_dot", "nu_t_dot")
    + ("y", "P1", "P2", "energy")
)


class ReducedModel(NamedLayout):
    """The 8-state control model (module docstring) as CasADi Functions.

    Use :func:`build_reduced_model` (cached). Implements
    :class:`~.protocol.CraneModelProtocol`, with ``f_s`` where the full model's Functions
    need only ``x``: the drive speed α̇ and the rope rate u̇ are functions of the input.

    Attributes
    ----------
    f, f_disturbed : casadi.Function
        ``(x[8], f_s[2], p[, d[3]]) -> ẋ[8]``.
    mass_rhs, mass_rhs_disturbed : casadi.Function
        ``(x, f_s, p[, d]) -> (E[8x8], F[8])``: ``E ẋ = F`` with ``E = blkdiag(I₅, M)``,
        ``M`` the full mass matrix's rows and columns of ``(φ, ψ, x)``.
    drive_torques : casadi.Function
        ``(x, f_s, p) -> (M₁, M₂)`` at the mechanism axes.
    sway : casadi.Function
        ``(x, f_s, p) -> (ν_r, ν_t, ν̇_r, ν̇_t)``.
    outputs : casadi.Function
        ``(x, f_s, p) -> y`` (:data:`OUTPUTS`).
    energy : casadi.Function
        ``(x, p) -> T + P`` of the slow motion: the full energies with the neglected
        inertias' speeds (α̇, β̇) and the hoist's rate u̇ set to zero. With the hoist at
        rest, ``dE/dt = M₁ α̇ − M₀ φ̇ − 2R`` holds exactly (:attr:`input_power`,
        :attr:`rayleigh`).
    to_full : casadi.Function
        ``(x[8], f_s, p) -> x_full[12]``: β from the static stretch, α̇, β̇, u̇ from the
        quasi-static drives.
    from_full : casadi.Function
        ``(x_full[12], p) -> x[8]`` with ``u = (r β + s₀)/n``: the rope length once the rope
        carries the load statically (equal to the full model's ``u`` when it does; a slack
        rope, as in the paper's initial state, stretches within ~1 ms).
    jacobian : casadi.Function
        ``(x, f_s, p) -> ∂f/∂x`` (its eigenvalues choose the RK4 step).
    slip_ratios : casadi.Function
        ``(x, f_s, p) -> (δ₁, δ₂)``, slip speed over critical slip speed of both motors.
    elastic_torques : casadi.Function
        ``(x, p) -> (M_el1, M_el2)``: ``C₁(φ − α)`` and the static rope torque ``m g r/n``.
    """

    kind = "control"
    state_names = STATES
    #: No speed-loop states: the drives are quasi-static V/f (the full model's may have them).
    drive_state_names: tuple[str, ...] = ()
    state_groups = {"q": STATES[:5], "qd": STATES[5:]}
    input_names = INPUTS
    parameter_names = PARAMETERS
    disturbance_names = wind.DISTURBANCES
    output_names = OUTPUTS

    def __init__(self, options: ModelOptions):
        self.options = options
        x = ca.SX.sym("x", len(STATES))
        fs = ca.SX.sym("f_supply", 2)
        p = ca.SX.sym("p", len(PARAMETERS))
        d = ca.SX.sym("d", len(wind.DISTURBANCES))
        ps = {name: p[k] for k, name in enumerate(PARAMETERS)}
        q, qd, tau, slip = _kinematics(x, fs, ps)
        lagrange = _lagrange_rows(options, ps, p)
        M, rhs = lagrange(q, qd, tau, p, d)
        self._functions(x, fs, p, d, q, qd, tau, slip, M, rhs)
        energy = _full_signals(options, ps, p)(q, qd, tau, p)[3][1]
        self.energy = ca.Function("energy", [x, p], [energy], ["x", "p"], ["E"])
        M_el = ca.vertcat(ps["C1"] * (x[1] - x[0]), ps["m"] * ps["g"] * ps["r"] / ps["n"])
        self.elastic_torques = ca.Function("elastic_torques", [x, p], [M_el], ["x", "p"], ["M_el"])
        qf = ca.vertcat(q, qd)
        self.to_full = ca.Function("to_full", [x, fs, p], [qf], ["x", "f_supply", "p"], ["x_full"])
        xf = ca.SX.sym("x_full", len(FULL_STATES))
        keep = [FULL_STATES.index(n) for n in STATES]
        # u from the drum angle: where the load hangs once the rope carries it statically
        # (a slack rope at the start, as in the paper's initial state, stretches in ~1 ms).
        s0 = ps["m"] * ps["g"] / (ps["n"] * ps["C2"])
        xc = ca.vertcat(xf[keep[:4]], (ps["r"] * xf[1] + s0) / ps["n"], xf[keep[5:]])
        self.from_full = ca.Function("from_full", [xf, p], [xc], ["x_full", "p"], ["x_control"])

    def coordinates(self, p) -> IdentityCoordinates:
        """The coordinates an OCP works in: the state itself (:class:`IdentityCoordinates`)."""
        return IdentityCoordinates(self)

    def _functions(self, x, fs, p, d, q, qd, tau, slip, M, rhs) -> None:
        """f, mass_rhs (plain and disturbed), drive torques, sway, outputs, powers."""
        # Long: one Function per protocol entry, each a line or two.
        names = ["x", "f_supply", "p"]
        kinematic = ca.vertcat(qd[0], qd[2:5], qd[5])  # (α̇, φ̇, ψ̇, ẋ, u̇)
        E = ca.diagcat(ca.SX.eye(5), M)
        rhs0 = ca.substitute(rhs, d, ca.DM.zeros(d.numel()))
        # Common subexpressions: the rows repeat the sway terms (1295 -> 1054 instructions).
        xdot_d = ca.cse(ca.vertcat(kinematic, ca.solve(M, rhs)))
        xdot = ca.cse(ca.substitute(xdot_d, d, ca.DM.zeros(d.numel())))
        self.f = ca.Function("f", [x, fs, p], [xdot], names, ["xdot"])
        self.f_disturbed = ca.Function(
            "f_disturbed", [x, fs, p, d], [xdot_d], [*names, "d"], ["xdot"]
        )
        self.mass_rhs = ca.Function(
            "mass_rhs", [x, fs, p], [E, ca.vertcat(kinematic, rhs0)], names, ["E", "F"]
        )
        self.mass_rhs_disturbed = ca.Function(
            "mass_rhs_disturbed", [x, fs, p, d], [E, ca.vertcat(kinematic, rhs)],
            [*names, "d"], ["E", "F"],
        )  # fmt: skip
        self.drive_torques = ca.Function("drive_torques", [x, fs, p], [tau], names, ["tau"])
        self.slip_ratios = ca.Function("slip_ratios", [x, fs, p], [slip], names, ["slip"])
        self.jacobian = ca.Function("jacobian", [x, fs, p], [ca.jacobian(xdot, x)], names, ["A"])
        ps = {name: p[k] for k, name in enumerate(PARAMETERS)}
        sway, R, power, y_full = _full_signals(self.options, ps, p)(q, qd, tau, p)
        self.sway = ca.Function("sway", [x, fs, p], [sway], names, ["nu_r_t_and_rates"])
        self.rayleigh = ca.Function("rayleigh", [x, fs, p], [R], names, ["R"])
        self.input_power = ca.Function("input_power", [x, fs, p], [power], names, ["P_in"])
        alpha, _, phi, _, _, _ = ca.vertsplit(q)
        nu_r, nu_t, rates = sway[0], sway[1], sway[2:]
        nu = ca.sqrt(nu_r**2 + nu_t**2 + 1e-30)  # the floor keeps 0/0 out at ν = 0
        y = ca.vertcat(
            q, qd, xdot[5:8], tau,
            ps["C1"] * (phi - alpha), ps["m"] * ps["g"] * ps["r"] / ps["n"], slip,
            nu, (nu_r * rates[0] + nu_t * rates[1]) / nu, sway,
            y_full[0], tau * ca.vertcat(qd[0], qd[1]), y_full[1],
        )  # fmt: skip
        self.outputs = ca.Function("outputs", [x, fs, p], [y], names, ["y"])


class IdentityCoordinates:
    """The control model's OCP coordinates: its own state (the rope is rigid, nothing to
    re-coordinate); the interface of the full model's rope-stretch coordinates."""

    #: Typical magnitudes of the states (variable scaling).
    TYPICAL = {"alpha": 1.0, "phi": 1.0, "psi": 1.0, "x": 10.0, "u": 10.0}

    def __init__(self, model: ReducedModel):
        self.model, self.names = model, model.states

    def to_model(self, Y):
        """``X = Y``."""
        return Y

    def from_model(self, X):
        """``Y = X``."""
        return X

    def jacobian(self) -> np.ndarray:
        """``∂X/∂Y = I``."""
        return np.eye(self.model.nx)

    def scale(self, x0: np.ndarray) -> np.ndarray:
        """Typical magnitudes near ``x0`` (load radius and rope length: their values)."""
        s = np.array([self.TYPICAL.get(n, 0.1) for n in self.model.state_names])
        for name in ("x", "u"):
            k = self.model.index(name)
            s[k] = max(s[k], abs(float(np.asarray(x0)[k])))
        return s

    def defect_scale(self, p: np.ndarray, x0: np.ndarray) -> np.ndarray:
        """Row scale of implicit defects ``E ẋ = F``: typical ``|E(x₀)| s`` per row (``E``
        depends on the coordinates only; the references do not enter it)."""
        E = np.array(self.model.mass_rhs(x0, np.zeros(self.model.nu), p)[0])
        return np.abs(E) @ self.scale(x0)


def _kinematics(x, fs, ps):
    """Full coordinates and rates, drive torques and slips of the control state."""
    alpha, phi, psi, x_load, u, phi_dot, psi_dot, x_dot = ca.vertsplit(x)
    m, g, n, r = ps["m"], ps["g"], ps["n"], ps["r"]
    s0 = m * g / (n * ps["C2"])  # static rope stretch at the drum
    M2 = -m * g * r / n  # the static rope torque the hoist motor holds
    delta2 = quasistatic.hoist_slip(ps, M2)
    beta_dot = quasistatic.axis_speed(ps, 2, fs[1], delta2)
    delta1 = quasistatic.slewing_slip(ps, fs[0], ps["C1"] * (phi - alpha), phi_dot)
    alpha_dot = quasistatic.axis_speed(ps, 1, fs[0], delta1)
    q = ca.vertcat(alpha, (n * u - s0) / r, phi, psi, x_load, u)
    qd = ca.vertcat(alpha_dot, beta_dot, phi_dot, psi_dot, x_dot, r * beta_dot / n)
    tau = ca.vertcat(quasistatic.axis_torque(ps, 1, delta1), M2)
    return q, qd, tau, ca.vertcat(delta1, delta2)


def _lagrange_rows(options: ModelOptions, ps, p) -> ca.Function:
    """``(q, q̇, τ, p, d) -> (M, rhs)``: the full mass-matrix form's rows (φ, ψ, x) with wind."""
    q, qd, tau = ca.SX.sym("q", 6), ca.SX.sym("qd", 6), ca.SX.sym("tau", 2)
    d = ca.SX.sym("d", len(wind.DISTURBANCES))
    T = energies.kinetic_energy(q, qd, ps)
    P = energies.potential_energy(q, ps)
    R = energies.rayleigh(q, qd, ps, options.sway_damping)
    Q = energies.generalised_forces(qd, tau[0], tau[1], ps, options.resistance)
    eom = mass_matrix_form(T, P, R, Q + wind.generalised_force(q, ps, d), q, qd)
    M, rhs = eom.M[_DYNAMIC, _DYNAMIC], eom.rhs[_DYNAMIC]
    return ca.Function("lagrange_rows", [q, qd, tau, p, d], [M, rhs])


def _full_signals(options: ModelOptions, ps, p) -> ca.Function:
    """``(q, q̇, τ, p) -> (sway[4], R, Q·q̇, (y, E_slow))`` on the full coordinates.

    ``E_slow = T + P`` with ``α̇ = β̇ = u̇ = 0`` (:attr:`ReducedModel.energy`).
    """
    q, qd, tau = ca.SX.sym("q", 6), ca.SX.sym("qd", 6), ca.SX.sym("tau", 2)
    nu_r, nu_t = energies.sway_components(q, ps)
    sway = ca.vertcat(nu_r, nu_t, ca.jtimes(ca.vertcat(nu_r, nu_t), q, qd))
    R = energies.rayleigh(q, qd, ps, options.sway_damping)
    Q = energies.generalised_forces(qd, tau[0], tau[1], ps, options.resistance)
    slow = ca.vertcat(0, 0, qd[2:5], 0)
    E = energies.kinetic_energy(q, slow, ps) + energies.potential_energy(q, ps)
    y = ca.vertcat(energies.vertical_coordinate(q, ps), E)
    return ca.Function("full_signals", [q, qd, tau, p], [sway, R, ca.dot(Q, qd), y])


@functools.lru_cache(maxsize=8)
def build_reduced_model(options: ModelOptions) -> ReducedModel:
    """The control model for these structural options, built once per process."""
    return ReducedModel(options)


def steady_motion(
    model: ReducedModel, p: np.ndarray, u: float, f_s, x_rate: float = 0.0
) -> tuple[np.ndarray, float]:
    """Steady slewing and lowering of the control model at supply ``f_s`` [Hz].

    Unknowns ``(α, ψ, x, Ω)`` with ``φ = 0``, rope length ``u``, ``φ̇ = ψ̇ = Ω`` and the load's
    radial speed ``ẋ = x_rate`` solve ``α̇(x, f₁) = Ω`` and ``(φ̈, ψ̈, ẍ) = 0`` (as the full
    model's :func:`.equilibrium.steady_motion`). Returns the state and the lowering speed ``u̇``.
    """
    w = ca.SX.sym("w", 4)
    x = ca.vertcat(w[0], 0, w[1], w[2], u, w[3], w[3], float(x_rate))
    f_s = np.asarray(f_s, dtype=float)
    xdot = model.f(x, f_s, p)
    residual = ca.Function("r", [w, ca.SX.sym("dummy")], [ca.vertcat(xdot[0] - w[3], xdot[5:])])
    pd = dict(zip(PARAMETERS, p, strict=True))
    sync = pd["omega_01"] * f_s[0] / pd["f_n1"] / pd["i1"]
    guess = [pd["M0"] / pd["C1"], 0.0, pd["z"], 0.95 * sync]
    opts = {"abstol": 1e-10, "max_iter": 100}
    sol = np.array(ca.rootfinder("eq", "newton", residual, opts)(guess, 0)).ravel()
    xs = np.array(ca.Function("xs", [w], [x])(sol)).ravel()
    return xs, float(np.array(model.f(xs, f_s, p))[4, 0])
