"""The crane model as CasADi Functions, built once per set of structural options.

State ``x = (q, q̇)`` with ``q = (α, β, φ, ψ, x, u)``; parameters ``p`` is a numeric vector
(:attr:`CraneModel.parameter_names`) so the same Functions serve every crane: changing the
load mass or the rope length changes ``p``, never the expression graph.

Three drive closures share one mechanical model:

* ``f_torque(x, τ, p)``: ideal torque sources, ``τ = (M₁, M₂)`` at the mechanism axes;
* ``f(x, f_s, p)``: frequency-converter-fed Kloss motors, ``f_s = (f₁, f₂)`` supply
  frequencies in Hz; direct-on-line start-up is ``f_s ≡ (f_n1, f_n2)``;
* ``drive_torques(x, f_s, p)``: the torques those motors deliver.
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
    elastic_torques : casadi.Function
        ``(x[12], p) -> (M_el1, M_el2)``: ``C₁(φ − α)`` and ``C₂ r (n u − β r)`` [N m].
    energy, rayleigh, input_power : casadi.Function
        ``T + P``; ``R``; ``Q·q̇`` (power of drive torques and resistance).
    """

    kind = "full"
    parameter_names = PARAMETERS
    state_names = STATES
    state_groups = {"q": STATES[:6], "qd": STATES[6:]}
    input_names = INPUTS
    disturbance_names = wind.DISTURBANCES
    output_names = OUTPUTS

    def __init__(self, options: ModelOptions):
        self.options = options
        q = ca.SX.sym("q", 6)
        qd = ca.SX.sym("qd", 6)
        x = ca.vertcat(q, qd)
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
        xdot = ca.vertcat(qd, qdd)

        self.f_torque = ca.Function("f_torque", [x, tau, p], [xdot], ["x", "tau", "p"], ["xdot"])
        torques = ca.vertcat(
            drives.axis_torque(fs[0], qd[0], d1), drives.axis_torque(fs[1], qd[1], d2)
        )
        self.drive_torques = ca.Function(
            "drive_torques", [x, fs, p], [torques], ["x", "f_supply", "p"], ["tau"]
        )
        self.f = ca.Function(
            "f", [x, fs, p], [self.f_torque(x, torques, p)], ["x", "f_supply", "p"], ["xdot"]
        )
        self._drive_signals(x, fs, p, d1, d2, ps)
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

    def _drive_signals(self, x, fs, p, d1, d2, ps) -> None:
        """``slip_ratios`` and ``elastic_torques`` (see the class docstring)."""
        s = self.states.view(x)
        slip = ca.vertcat(
            drives.slip_ratio(fs[0], s.alpha_dot, d1), drives.slip_ratio(fs[1], s.beta_dot, d2)
        )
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
        rhs_d = rhs + wind.generalised_force(x[: len(energies.COORDINATES)], ps, d)
        qd = x[len(energies.COORDINATES) :]
        names = ["x", "f_supply", "p", "d"]
        self.f_disturbed = ca.Function(
            "f_disturbed", [x, fs, p, d], [ca.vertcat(qd, ca.solve(M, rhs_d))], names, ["xdot"]
        )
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
