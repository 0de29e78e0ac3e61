r"""The pieces every crane OCP is assembled from: the open-loop optimiser's and the MPC's.

A crane OCP's state is the model's state in the model's OCP coordinates
(:meth:`~cranectl.model.CraneModel.coordinates`, rope-stretch for the full model), the
converter references ``f₁, f₂`` (continuous, driven by their rates ``w = ḟ``), and the
statement's own extra states (the open loop's peak elastic torque, the MPC's horizon
clock). :class:`Variables` holds its symbols and names; the functions below build, by name,
the rows both statements share:

* :func:`dynamics`: ``F`` and the mass matrix ``E`` of ``E Ẏ = F`` (implicit) or ``Ẏ = F``;
* :func:`path_rows`: the rows of :data:`PATH_ROWS` (one list, with their names and bounds);
* :func:`state_bounds`, :func:`state_scale`, :func:`defect_scale`;
* :func:`sway` and :func:`elastic_torque`, the signals costs and terminal rows read.

Nothing here is numeric about one crane except the scales, which come from the crane the
statement is built for (a typical magnitude, not a parameter).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import Names
from ..problem.schema import Limits
from .parameters import Fields

#: The converter references among the OCP states (the model's inputs); their rates
#: ``f1_dot, f2_dot`` [Hz/s] are the first controls.
REFERENCES = ("f1", "f2")
RATES = tuple(f"{n}_dot" for n in REFERENCES)
#: The open loop's extra state: the peak elastic torque, a constant the optimiser chooses.
PEAK = "peak_elastic_torque"
#: Typical magnitudes of the references [Hz] and of the extra states.
EXTRA_SCALE = {"f1": 50.0, "f2": 50.0, PEAK: 1e5}
_TORQUE_0 = 1e4  # N m, normalisation of the elastic-torque rows and costs

#: Every path row a crane OCP may have, by key, with what it constrains (in this order).
PATH_ROWS = {
    "slip_slew": "slip speed / critical slip speed, slewing motor (stable Kloss branch)",
    "slip_hoist": "slip speed / critical slip speed, hoist motor (stable Kloss branch)",
    "torque_rate_slew": "slewing torque rate / limit",
    "torque_rate_hoist": "hoist torque rate / limit",
    "sway": "(rope deviation nu / sway limit)^2",
    "peak_plus": "peak elastic torque plateau (+) [10 kN m]",
    "peak_minus": "peak elastic torque plateau (-) [10 kN m]",
    "elastic_cap": "slewing elastic torque / cap",
}


@dataclass(frozen=True, eq=False)
class Variables:
    """The symbols of a crane OCP and their names.

    Attributes
    ----------
    model, coords
        The model and its OCP coordinates (``coords.to_model``).
    states, controls
        Names of the OCP state ``Y`` and control ``w``.
    fields
        The layout of the OCP parameter vector ``P`` (with a field ``p``).
    Y, Ydot, w, P
        The symbols (``Ydot``: the state derivative the transcription passes to path and
        terminal rows).
    X, Xdot
        ``Y`` and ``Ydot`` in model coordinates (extra rows unchanged).
    """

    model: object
    coords: object
    states: Names
    controls: Names
    fields: Fields
    Y: ca.SX
    Ydot: ca.SX
    w: ca.SX
    P: ca.SX
    X: ca.SX
    Xdot: ca.SX

    @property
    def model_states(self) -> Names:
        """Names of ``X``: the model's state, the references, the extra states."""
        extra = self.states.names[self.model.nx :]
        return Names((*self.model.state_names, *extra), self.model.state_groups, "OCP state")

    @property
    def x(self) -> ca.SX:
        """The model state (model coordinates)."""
        return self.model_states.take(self.X, self.model.state_names)

    @property
    def xdot(self) -> ca.SX:
        """Its derivative."""
        return self.model_states.take(self.Xdot, self.model.state_names)

    @property
    def f(self) -> ca.SX:
        """The converter references [Hz]."""
        return self.states.take(self.Y, REFERENCES)

    @property
    def p(self) -> ca.SX:
        """The model parameters (symbolic part ``p`` of ``P``)."""
        return self.fields.get(self.P, "p")

    def y(self, name: str) -> ca.SX:
        """An OCP state entry by name (OCP coordinates)."""
        return self.states.take(self.Y, name)

    def rate(self, name: str) -> ca.SX:
        """An OCP control entry by name."""
        return self.controls.take(self.w, name)

    def param(self, name: str):
        """A part of ``P`` by name."""
        return self.fields.get(self.P, name)


def variables(model, coords, extra: tuple[str, ...], controls: tuple[str, ...], fields):
    """The symbols of an OCP with state ``(coordinates, f₁, f₂, *extra)``."""
    states = Names((*coords.names.names, *REFERENCES, *extra), coords.names.groups, "OCP state")
    Y, Ydot = ca.SX.sym("X", len(states)), ca.SX.sym("Xdot", len(states))
    w, P = ca.SX.sym("w", len(controls)), ca.SX.sym("P", fields.size)
    X, Xdot = coords.to_model(Y), coords.to_model(Ydot)
    return Variables(
        model, coords, states, Names(controls, None, "control"), fields, Y, Ydot, w, P, X, Xdot
    )


def dynamics(v: Variables, implicit: bool, extra_rates, d=None):
    """``(F, E)`` of ``E(Y) Ẏ = F(Y, w)`` (``E`` None if explicit), as expressions.

    The references' rates are the controls ``w``; ``extra_rates`` are the extra states'
    (one expression each); ``d`` a held disturbance (:mod:`cranectl.model.wind`) or None.
    Implicit: the model's ``M q̈ = rhs`` with ``q̈ = T_v ÿ`` (``T = ∂X/∂Y``, constant), the
    kinematic rows ``ẏ_q = y_v``; explicit: ``ÿ = T_v⁻¹ q̈`` of the model's ``f``.
    """
    model, st, p = v.model, v.states, v.p
    rates = [v.rate(n) for n in RATES]
    extra = [ca.SX(r) if not isinstance(r, ca.SX) else r for r in extra_rates]
    n_rest = len(st) - model.nx
    T = ca.jacobian(v.x, v.Y)[:, : model.nx]  # ∂x/∂y, constant
    # q and q̇ among the states, one rate per coordinate: ẏ_q = y_v is kinematics (not on
    # the control model, whose α̇ and u̇ are algebraic).
    groups = model.state_groups
    mechanical = "qd" in groups and len(groups["q"]) == len(groups["qd"])
    if implicit:
        M, rhs = (
            model.mass_rhs(v.x, v.f, p) if d is None else model.mass_rhs_disturbed(v.x, v.f, p, d)
        )  # noqa: E501
        if M.shape[0] == model.nx:  # a full-state E ẋ = F: E T ẏ = F
            E = ca.diagcat(ca.mtimes(M, T), ca.SX.eye(n_rest))
            return ca.vertcat(rhs, *rates, *extra), E
        q, qd = model.indices(["q"]), model.indices(["qd"])
        # q, q̇, then a speed loop's states (their rates explicit), references, extra states
        loop = model.drive_rates(v.x, v.f, p)
        E = ca.diagcat(ca.SX.eye(len(q)), ca.mtimes(M, T[qd, qd]), ca.SX.eye(loop.numel() + n_rest))
        return ca.vertcat(st.take(v.Y, "qd"), rhs, loop, *rates, *extra), E
    xdot = model.f(v.x, v.f, p) if d is None else model.f_disturbed(v.x, v.f, p, d)
    if not mechanical:
        return ca.vertcat(ca.solve(T, xdot), *rates, *extra), None
    qd = model.indices(["qd"])
    ydd = ca.solve(T[qd, qd], model.state(xdot).qd)  # T_v is constant: a solve of numbers
    loop = model.state(xdot)["drive"] if "drive" in model.states else ca.SX(0, 1)
    return ca.vertcat(st.take(v.Y, "qd"), ydd, loop, *rates, *extra), None


def elastic_torque(v: Variables) -> ca.SX:
    """The slewing transmission's elastic torque ``M_el1 = C₁ (φ − α)`` [N m]."""
    return v.model.elastic_torques(v.x, v.p)[0]


def sway(v: Variables) -> dict:
    """``ν_r, ν_t`` and their rates by name (the model's cheap sway Function)."""
    return v.model.sway_signals(v.x, v.p, v.f)


def signal(v: Variables, name: str) -> ca.SX:
    """A model state by name, else the model's output of that name: the control model's
    drive speed ``α̇`` and rope rate ``u̇`` are algebraic in its state and the references."""
    if name in v.model.states:
        return v.model.state(v.x)[name]
    return v.model.output(v.model.outputs(v.x, v.f, v.p))[name]


def transmission_rate(v: Variables) -> ca.SX:
    """``α̇ − φ̇ = −Ṁ_el1/C₁``: the rate of the slewing transmission's deflection."""
    return signal(v, "alpha_dot") - signal(v, "phi_dot")


def path_rows(v: Variables, lim: Limits):
    """The path rows of :data:`PATH_ROWS` this OCP has: ``(rows, lb, ub, names)``.

    The plateau rows need the extra state :data:`PEAK`; the elastic-torque cap only when the
    file sets one. A row the model makes structurally zero is dropped here, the one place
    (the control model's hoist torque rate: its hoist delivers the static rope torque).
    """
    model, p = v.model, v.p
    tau = model.drive_torques(v.x, v.f, p)
    # The drive torques depend on (q̇, f) only: their rate is linear in Ẋ.
    head = [*v.model.state_names, *REFERENCES]
    sel = v.states.selector(v.states.names[: len(head)])
    tau_rate = dict(
        zip(model.torque_names, ca.vertsplit(ca.jtimes(tau, v.Y[sel], v.Ydot[sel])), strict=True)
    )
    slip_slew, slip_hoist = ca.vertsplit(model.slip_ratios(v.x, v.f, p))
    sig = sway(v)
    M_el1 = elastic_torque(v)
    k = lim.slip_margin
    rows = {
        "slip_slew": (slip_slew, -k, k),
        "slip_hoist": (slip_hoist, -k, k),
        "torque_rate_slew": (tau_rate["M1"] / lim.torque_rate_slew, -1.0, 1.0),
        "torque_rate_hoist": (tau_rate["M2"] / lim.torque_rate_hoist, -1.0, 1.0),
        "sway": ((sig["nu_r"] ** 2 + sig["nu_t"] ** 2) / lim.sway**2, -np.inf, 1.0),
    }
    if PEAK in v.states:
        peak = v.y(PEAK)
        rows["peak_plus"] = ((M_el1 - peak) / _TORQUE_0, -np.inf, 0.0)
        rows["peak_minus"] = ((-M_el1 - peak) / _TORQUE_0, -np.inf, 0.0)
    if lim.elastic_torque_slew:  # the optional cap, |M_el1| <= M_cap
        rows["elastic_cap"] = (M_el1 / lim.elastic_torque_slew, -1.0, 1.0)
    keys = [key for key in PATH_ROWS if key in rows and not ca.SX(rows[key][0]).is_zero()]
    expr = ca.vertcat(*(rows[key][0] for key in keys))
    lb = np.array([rows[key][1] for key in keys])
    ub = np.array([rows[key][2] for key in keys])
    return expr, lb, ub, tuple(PATH_ROWS[key] for key in keys)


def state_bounds(v: Variables, lim: Limits, u0: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the OCP state by name: the slewing speed, the references, the rope stays a
    rope (``u ≥ u₀/10``), the peak elastic torque is not negative."""
    st = v.states
    lb, ub = np.full(len(st), -np.inf), np.full(len(st), np.inf)
    lb[st.index("phi_dot")], ub[st.index("phi_dot")] = -lim.slew_speed, lim.slew_speed
    refs = st.selector(REFERENCES)
    lb[refs], ub[refs] = -lim.frequency_max, lim.frequency_max
    lb[st.index("u")] = 0.1 * u0
    if PEAK in st:
        lb[st.index(PEAK)] = 0.0
    return lb, ub


def state_scale(v: Variables, x0: np.ndarray, extra: dict[str, float]) -> np.ndarray:
    """Typical magnitudes of the OCP state: the coordinates' near ``x0``, then the others."""
    rest = {**EXTRA_SCALE, **extra}
    return np.concatenate([v.coords.scale(x0), [rest[n] for n in v.states.names[v.model.nx :]]])


def defect_scale(v: Variables, p: np.ndarray, x0: np.ndarray, extra: dict[str, float]):
    """Row scale of the implicit defects (the coordinates' momenta rows, then as
    :func:`state_scale`)."""
    rest = {**EXTRA_SCALE, **extra}
    own = v.coords.defect_scale(p, x0)
    return np.concatenate([own, [rest[n] for n in v.states.names[v.model.nx :]]])
