"""The crane model as CasADi Functions, built once per set of structural options.

State ``x = (q, q̇)`` with ``q = (α, β, φ, ψ, x, u)``, then the states of the speed
loops of speed-controlled motors (``ModelOptions.drive_control``; none under V/f);
parameters ``p`` is a numeric vector (:attr:`CraneModel.parameter_names`) so the same
Functions serve every crane: changing the load mass or the rope length changes ``p``, never
the expression graph.

Three drive closures share one mechanical model:

* ``f_torque(x, τ, p)``: ideal torque sources, ``τ = (M₁, M₂)`` at the mechanism axes;
* ``f(x, f_s, p)``: frequency-converter-fed Kloss motors, ``f_s = (f₁, f₂)`` supply
  frequencies in Hz; direct-on-line start-up is ``f_s ≡ (f_n1, f_n2)``;
* ``drive_torques(x, f_s, p)``: the torques those motors deliver.

A motor whose converter closes a speed loop (``drive_control`` ``speed``) takes a speed
reference instead of a supply frequency (in the same Hz, :func:`~.drives.speed_reference`)
and delivers the torque of its loop (:func:`~.drives.speed_loop_rates`).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from . import drives, energies, wind
from .coordinates import StretchCoordinates
from .lagrange import mass_matrix_form
from .options import ModelOptions
from .protocol import NamedLayout

MODEL_PARAMETERS = energies.CRANE_PARAMETERS + ("eps_nu", "w_M0")
PARAMETERS = (
    MODEL_PARAMETERS
    + tuple(f"{k}1" for k in drives.DRIVE_PARAMETERS)
    + tuple(f"{k}2" for k in drives.DRIVE_PARAMETERS)
)
STATES = energies.COORDINATES + tuple(f"{c}_dot" for c in energies.COORDINATES)
#: The inputs: converter supply frequencies of the slewing and the hoist motor [Hz].
INPUTS = ("f1", "f2")

#: Named signals of :attr:`CraneModel.outputs`, in order.
OUTPUTS = (
    STATES
    + tuple(f"{c}_ddot" for c in energies.COORDINATES)
    + ("M1", "M2", "M_el1", "M_el2", "M_rigid1")
    + ("nu", "nu_dot", "nu_ddot", "nu_r", "nu_t", "nu_r_dot", "nu_t_dot")
    + ("y", "P1", "P2", "energy")
)


class CraneModel(NamedLayout):
    """The full model (the paper's 6 DOF, elastic drives, Kloss motors) as CasADi Functions.

    Use :func:`build_model` (cached) rather than the constructor. It implements
    :class:`~.protocol.CraneModelProtocol`: the layout is :attr:`state_names` (``q`` then
    ``q̇``, groups ``q`` and ``qd``), :attr:`input_names`, :attr:`parameter_names`,
    :attr:`disturbance_names`, read by name through :meth:`state`, :meth:`params`,
    :meth:`index`.

    Attributes
    ----------
    f_torque : casadi.Function
        ``(x[12], tau[2], p) -> xdot[12]``.
    f : casadi.Function
        ``(x[12], f_supply[2], p) -> xdot[12]``.
    drive_torques : casadi.Function
        ``(x[12], f_supply[2], p) -> tau[2]``.
    outputs : casadi.Function
        ``(x[12], tau[2], p) -> signals[len(OUTPUTS)]``.
    mass_matrix : casadi.Function
        ``(q[6], p) -> M[6x6]``, ``M = ∂²T/∂q̇²``.
    mass_rhs : casadi.Function
        ``(x[12], f_supply[2], p) -> (M[6x6], rhs[6])``: the converter-fed model in
        mass-matrix form ``M q̈ = rhs`` (the same equations as ``f``, without the
        symbolic solve), for implicit transcriptions.
    f_disturbed : casadi.Function
        ``(x[12], f_supply[2], p, d[3]) -> xdot[12]``: ``M q̈ = rhs + Jᵀ F + e_φ M_d`` with
        wind on the load by virtual work (:mod:`.wind`).
    mass_rhs_disturbed : casadi.Function
        ``(x[12], f_supply[2], p, d[3]) -> (M[6x6], rhs[6] + Q_w)``.
    sway : casadi.Function
        ``(x[12], p) -> (ν_r, ν_t, ν̇_r, ν̇_t)``, the cheap sway signals for the optimiser.
    slip_ratios : casadi.Function
        ``(x[12], f_supply[2], p) -> Δω/Δω_cr`` per motor (``|·| < 1``: stable Kloss branch).
    drive_rates : casadi.Function
        ``(x, f_supply[2], p) -> ẋ_drive``: the speed loops' state rates (empty under V/f);
        ``x`` has ``12 + len(drive_state_names)`` entries throughout.
    elastic_torques : casadi.Function
        ``(x[12], p) -> (M_el1, M_el2)``: ``C₁(φ − α)`` and ``C₂ r (n u − β r)`` [N m].
    energy, rayleigh, input_power : casadi.Function
        ``T + P``; ``R``; ``Q·q̇`` (power of drive torques and resistance).
    """

    kind = "full"
    parameter_names = PARAMETERS
    input_names = INPUTS
    disturbance_names = wind.DISTURBANCES
    output_names = OUTPUTS

    def __init__(self, options: ModelOptions):
        # Long: one expression graph; the energies, the drive closures and every Function
        # built from them share its symbols, so they are built in one place.
        self.options = options
        self._layout(options)
        q = ca.SX.sym("q", 6)
        qd = ca.SX.sym("qd", 6)
        xd = ca.SX.sym("x_drive", len(self.drive_state_names))
        x = ca.vertcat(q, qd, xd)
        tau = ca.SX.sym("tau", 2)
        fs = ca.SX.sym("f_supply", 2)
        p = ca.SX.sym("p", len(PARAMETERS))
        ps = {name: p[k] for k, name in enumerate(PARAMETERS)}
        d1 = {k: ps[f"{k}1"] for k in drives.DRIVE_PARAMETERS}
        d2 = {k: ps[f"{k}2"] for k in drives.DRIVE_PARAMETERS}

        T = energies.kinetic_energy(q, qd, ps)
        P = energies.potential_energy(q, ps)
        R = energies.rayleigh(q, qd, ps, options.sway_damping)
        Q = energies.generalised_forces(qd, tau[0], tau[1], ps, options.resistance)
        eom = mass_matrix_form(T, P, R, Q, q, qd)
        qdd = eom.accelerations()
        # Ideal torque sources: a speed loop's states are not driven (rates zero).
        xdot = ca.vertcat(qd, qdd, ca.DM.zeros(xd.numel()))

        self.f_torque = ca.Function("f_torque", [x, tau, p], [xdot], ["x", "tau", "p"], ["xdot"])
        torques, rates, slip = self._drives(x, fs, ps, (d1, d2))
        self.drive_torques = ca.Function(
            "drive_torques", [x, fs, p], [torques], ["x", "f_supply", "p"], ["tau"]
        )
        self.drive_rates = ca.Function(
            "drive_rates", [x, fs, p], [rates], ["x", "f_supply", "p"], ["xdot_drive"]
        )
        n_mech = len(STATES)
        self.f = ca.Function(
            "f",
            [x, fs, p],
            [ca.vertcat(self.f_torque(x, torques, p)[:n_mech], rates)],
            ["x", "f_supply", "p"],
            ["xdot"],
        )
        self._drive_signals(x, fs, p, slip, ps)
        self.mass_matrix = ca.Function("mass_matrix", [q, p], [eom.M], ["q", "p"], ["M"])
        # M q̈ = rhs with the drives closed, for optimisers that keep M q̈ = rhs as an implicit
        # equation instead of differentiating the symbolic M⁻¹ rhs of f twice.
        mass_rhs_torque = ca.Function("mass_rhs_torque", [x, tau, p], [eom.M, eom.rhs])
        M, rhs = mass_rhs_torque.call([x, torques, p])
        self.mass_rhs = ca.Function(
            "mass_rhs", [x, fs, p], [M, rhs], ["x", "f_supply", "p"], ["M", "rhs"]
        )
        self._disturbed(x, fs, p, ps, M, rhs)
        self.energy = ca.Function("energy", [x, p], [T + P], ["x", "p"], ["E"])
        self.rayleigh = ca.Function("rayleigh", [x, p], [R], ["x", "p"], ["R"])
        self.input_power = ca.Function(
            "input_power", [x, tau, p], [ca.dot(Q, qd)], ["x", "tau", "p"], ["P_in"]
        )
        nu_r, nu_t = energies.sway_components(q, ps)
        self.sway = ca.Function(
            "sway",
            [x, p],
            [ca.vertcat(nu_r, nu_t, ca.jtimes(nu_r, q, qd), ca.jtimes(nu_t, q, qd))],
            ["x", "p"],
            ["nu_r_t_and_rates"],
        )
        self.outputs = ca.Function(
            "outputs",
            [x, tau, p],
            [self._signals(q, qd, qdd, tau, ps, T + P)],
            ["x", "tau", "p"],
            ["y"],
        )

    def _layout(self, options: ModelOptions) -> None:
        """The state layout: ``q, q̇``, then the speed loops' states
        (:data:`~.drives.SPEED_STATES` with the motor's suffix; none with V/f drives)."""
        self.drive_state_names = tuple(
            f"{n}{k}"
            for k, control in enumerate(options.drive_control, start=1)
            if control == "speed"
            for n in drives.SPEED_STATES
        )
        self.state_names = STATES + self.drive_state_names
        self.state_groups = {"q": STATES[:6], "qd": STATES[6:]}
        if self.drive_state_names:
            self.state_groups["drive"] = self.drive_state_names

    def _drives(self, x, fs, ps, ds):
        """Per motor: the axis torque, the speed loop's state rates, the slip ratio.

        V/f: the Kloss torque at the supply ``f`` (:func:`~.drives.axis_torque`), slip
        ``Δω/Δω_cr``. Speed loop: ``i η M_c`` with :func:`~.drives.speed_loop_rates` on the
        drive inertia ``I₁`` (``I₂``), the reference ``f`` a speed; the slip ratio is the one the
        Kloss motor needs for ``M_c`` (:func:`~.drives.field_oriented_slip`).
        """
        s = self.states.view(x)
        torques, rates, slip = [], [], []
        speeds = (s.alpha_dot, s.beta_dot)
        for k, (control, d) in enumerate(zip(self.options.drive_control, ds, strict=True)):
            if control == "vf":
                torques.append(drives.axis_torque(fs[k], speeds[k], d))
                slip.append(drives.slip_ratio(fs[k], speeds[k], d))
                continue
            xi, M_c = s[f"xi{k + 1}"], s[f"M_c{k + 1}"]
            inertia = ps[f"I{k + 1}"]
            xi_dot, M_c_dot, _ = drives.speed_loop_rates(fs[k], speeds[k], xi, M_c, inertia, d)
            rates += [xi_dot, M_c_dot]
            torques.append(d["i"] * d["eta"] * M_c)
            slip.append(drives.field_oriented_slip(M_c, d))
        return ca.vertcat(*torques), ca.vertcat(*rates), ca.vertcat(*slip)

    def holding_drive_states(self, tau_axis, p) -> np.ndarray:
        """The speed loops' states (:attr:`drive_state_names`) in a steady state delivering the
        axis torques ``tau_axis`` (:func:`~.drives.holding_loop_states`); empty under V/f."""
        pv = dict(zip(self.parameter_names, np.asarray(p, dtype=float), strict=True))
        out = []
        for k, control in enumerate(self.options.drive_control, start=1):
            if control == "speed":
                d = {n: pv[f"{n}{k}"] for n in drives.DRIVE_PARAMETERS}
                out += list(drives.holding_loop_states(float(tau_axis[k - 1]), d))
        return np.array(out, dtype=float)

    def _drive_signals(self, x, fs, p, slip, ps) -> None:
        """``slip_ratios`` and ``elastic_torques`` (see the class docstring)."""
        s = self.states.view(x)
        self.slip_ratios = ca.Function(
            "slip_ratios", [x, fs, p], [slip], ["x", "f_supply", "p"], ["slip"]
        )
        M_el = ca.vertcat(
            ps["C1"] * (s.phi - s.alpha), ps["C2"] * ps["r"] * (ps["n"] * s.u - s.beta * ps["r"])
        )
        self.elastic_torques = ca.Function("elastic_torques", [x, p], [M_el], ["x", "p"], ["M_el"])

    def coordinates(self, p) -> StretchCoordinates:
        """The coordinates an OCP works in for a crane with numeric parameters ``p``: rope
        stretch instead of the drum angle (:mod:`.coordinates`)."""
        pv = self.params(np.asarray(p, dtype=float))
        return StretchCoordinates(self, float(pv.n), float(pv.r))

    def _disturbed(self, x, fs, p, ps, M, rhs) -> None:
        """``f_disturbed`` and ``mass_rhs_disturbed`` (see the class docstring)."""
        d = ca.SX.sym("d", len(wind.DISTURBANCES))
        n_q = len(energies.COORDINATES)
        rhs_d = rhs + wind.generalised_force(x[:n_q], ps, d)
        qd = x[n_q : 2 * n_q]
        names = ["x", "f_supply", "p", "d"]
        xdot = ca.vertcat(qd, ca.solve(M, rhs_d), self.drive_rates(x, fs, p))
        self.f_disturbed = ca.Function("f_disturbed", [x, fs, p, d], [xdot], names, ["xdot"])
        self.mass_rhs_disturbed = ca.Function(
            "mass_rhs_disturbed", [x, fs, p, d], [M, rhs_d], names, ["M", "rhs"]
        )

    @staticmethod
    def _signals(q, qd, qdd, tau, ps, energy) -> ca.SX:
        alpha, beta, phi, _, x_load, u = ca.vertsplit(q)
        nu_r, nu_t = energies.sway_components(q, ps)
        nu_r_dot = ca.jtimes(nu_r, q, qd)
        nu_t_dot = ca.jtimes(nu_t, q, qd)
        # |ν| and its rates; the tiny floor only keeps 0/0 out of the output at ν = 0.
        nu = ca.sqrt(nu_r**2 + nu_t**2 + 1e-30)
        nu_dot = (nu_r * nu_r_dot + nu_t * nu_t_dot) / nu
        x = ca.vertcat(q, qd)
        nu_ddot = ca.jtimes(nu_dot, x, ca.vertcat(qd, qdd))
        J_column = ps["I3"] + ps["m"] * x_load**2
        # Transmission torque if the links were rigid and driven by the same drive torque:
        # (I₁ + J) ω̇ = M₁ − M₀ and M = M₀ + J ω̇ (J: column with the load at its radius).
        M_rigid = ps["M0"] + J_column / (ps["I1"] + J_column) * (tau[0] - ps["M0"])
        return ca.vertcat(
            q,
            qd,
            qdd,
            tau[0],
            tau[1],
            ps["C1"] * (phi - alpha),
            ps["C2"] * ps["r"] * (ps["n"] * u - beta * ps["r"]),
            M_rigid,
            nu,
            nu_dot,
            nu_ddot,
            nu_r,
            nu_t,
            nu_r_dot,
            nu_t_dot,
            energies.vertical_coordinate(q, ps),
            tau[0] * qd[0],
            tau[1] * qd[1],
            energy,
        )


@functools.lru_cache(maxsize=8)
def build_model(options: ModelOptions) -> CraneModel:
    """The model for these structural options, built once per process."""
    return CraneModel(options)
