r"""The extended Kalman filter of every controller: state, disturbance and load mass.

One filter over the controller's model (the full or the control model, through the
protocol): its state is

.. math:: z = (y(x),\ d,\ \theta),

the crane state in the model's OCP coordinates (rope stretch for the full model,
:mod:`cranectl.model.coordinates`: β ≈ n u/r is hundreds of radians while the stretch that
carries the load is centimetres; the identity for the control model), the disturbance
``d = (F_r, F_t, M_d)`` of :mod:`cranectl.model.wind` as a random walk (offset-free control)
and the estimated parameters ``θ`` (default the load mass ``m``) as random walks too, so a
wrong load is something the loop learns. The converter references ``f`` are the
controller's own commands and known; they ramp at the applied rates ``w`` during a sample.

Prediction over one sample ``T_s`` of ``(ż, ḟ) = (f_d(x, f, p(θ), d), 0, 0, w)``:

* the control model (slow, largest ``|λ|`` ≈ 1.6 1/s): :data:`RK4_STEPS` RK4 steps and
  their exact Jacobian ``F_k = ∂Φ/∂z``;
* the full model (stiff: −1214 1/s): CVODES, and ``F_k = ∏_j e^{A(\bar z_j) T_s/4}`` with
  ``A`` at the midpoints of :data:`PIECES` pieces of the integrated flow;

then :math:`P^-_{k+1} = F_k P_k F_k^\top + Q_d`. Update with the sensors'
:math:`h` (:func:`cranectl.simulation.sensing.measurement_function` of the full state the
model's state stands for: ``to_full`` on the control model),

.. math::
    K = P^- H^\top (H P^- H^\top + R)^{-1},\quad
    \hat z = \hat z^- + K(y - h(\hat z^-)),\quad
    P = (I - K H) P^- (I - K H)^\top + K R K^\top \ \text{(Joseph form)},

``H = ∂h/∂z`` by CasADi's AD. ``Q_d = diag(q_a² T_s`` on the velocities,
``q_F² T_s, q_F² T_s, q_M² T_s, q_m² T_s)``, ``R = diag(σ_i²)``; all of it on ``z`` scaled
by its typical magnitudes. The load mass is observable chiefly through the hoist torque
(``M₂ ≈ m g r/n`` at rest) and the pendulum's inertia against the slewing torque.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import Names
from ..problem.mpc_schema import Estimator, Sensors
from ..simulation.sensing import SENSOR_NAMES, measurement_function
from ..simulation.simulator import call_with_arrays

#: Pieces of a sample on which the full model's transition matrix is the exponential of
#: the Jacobian at the piece's midpoint: one piece gave a NEES of 1.6 times its dimension
#: on a start-up, four give 1.0-1.1; the flow's exact sensitivities cost 70 times as much.
PIECES = 4
#: RK4 steps per sample of the control model's prediction (0.05 s at T_s = 0.2 s).
RK4_STEPS = 4
#: The parameters the filter estimates (``mpc.estimator.mass``): the load mass.
ESTIMATED = ("m",)
#: Typical magnitudes of ``d`` [N, N, N m] (the filter's scaling).
D_SCALE = np.array([1e3, 1e3, 1e4])
#: A sensor's noise in ``R`` is at least this fraction of its default, per model: the
#: control model cannot explain the full plant's measurements exactly (the rope's stretch
#: transient, the drives' slip dynamics); a filter trusting them to 1 % moved its estimate
#: off the model's valid region on the noise-free start-up.
R_FLOOR = {"full": 0.01, "control": 0.3}


def expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with the (6, 6) Padé approximant."""
    norm = np.linalg.norm(A, 1)
    s = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0 else 0
    A = A / 2.0**s
    c = [1.0, 0.5, 5 / 44, 1 / 66, 1 / 792, 1 / 15840, 1 / 665280]
    Ak, num, den = np.eye(A.shape[0]), np.zeros_like(A), np.zeros_like(A)
    for k, ck in enumerate(c):
        num += ck * Ak
        den += ck * (-1) ** k * Ak
        Ak = Ak @ A
    E = np.linalg.solve(den, num)
    for _ in range(s):
        E = E @ E
    return E


@dataclass
class EkfState:
    """The estimate: ``z`` (scaled) and its covariance."""

    z: np.ndarray
    P: np.ndarray


@dataclass(frozen=True)
class Estimate:
    """What a controller is given: the model state, the references, wind and parameters.

    Attributes
    ----------
    x
        The model's state (its layout).
    f
        The converter references [Hz] (known: the controller's own).
    d
        The disturbance ``(F_r, F_t, M_d)`` [N, N, N m].
    p
        The model parameters with the estimated ones (``θ``) in place.
    """

    x: np.ndarray
    f: np.ndarray
    d: np.ndarray
    p: np.ndarray

    @property
    def X(self) -> np.ndarray:
        """``(x, f)``."""
        return np.concatenate([self.x, self.f])


def rk4(rate, z, f, w, T: float, steps: int):
    """``steps`` RK4 steps over ``T`` of ``ż = rate(z, f)`` with the references ``f`` ramping
    at the rates ``w`` (symbolic): the state after ``T``."""
    dt = T / steps
    for _ in range(steps):
        k1 = rate(z, f)
        k2 = rate(z + dt / 2 * k1, f + dt / 2 * w)
        k3 = rate(z + dt / 2 * k2, f + dt / 2 * w)
        k4 = rate(z + dt * k3, f + dt * w)
        z, f = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), f + dt * w
    return z


def sensor_map(model, full) -> ca.Function:
    """``h(x, f, p) -> y``: the sensors of the full state ``model``'s state stands for."""
    h = measurement_function(full)
    if model.kind == "full":
        return h
    x, f, p = ca.SX.sym("x", model.nx), ca.SX.sym("f", model.nu), ca.SX.sym("p", model.n_p)
    return ca.Function("h", [x, f, p], [h(model.to_full(x, f, p), f, p)])


class Ekf:
    """The EKF of the module docstring.

    Parameters
    ----------
    model, full
        The controller's model and the full model (whose sensors the plant has).
    p
        Nominal parameters (those not estimated are taken as known).
    sample_time
        ``T_s`` [s].
    sensors
        Noise of each sensor (``R``), floored at :data:`R_FLOOR` of the default's.
    settings
        The random walks' intensities (``Q_d``) and which parameters are estimated.
    x_typical
        A typical model state (the scaling).
    """

    def __init__(self, model, full, p, sample_time: float, sensors: Sensors | None,
                 settings: Estimator, x_typical: np.ndarray):  # fmt: skip
        self.model, self.p, self.Ts = model, np.asarray(p, float), float(sample_time)
        self.coords = model.coordinates(self.p)
        self.theta = ESTIMATED if settings.mass else ()
        self.names = Names(
            (*self.coords.names.names, *model.disturbance_names, *self.theta),
            self.coords.names.groups,
            "EKF state",
        )
        default = np.array([getattr(Sensors(), n).noise for n in SENSOR_NAMES])
        std = np.array([getattr(sensors, n).noise for n in SENSOR_NAMES]) if sensors else default
        self.R = np.diag(np.maximum(std, R_FLOOR[model.kind] * default) ** 2)
        theta0 = np.array([model.params(self.p).dict()[n] for n in self.theta])
        x_typ = np.asarray(x_typical, float)[: model.nx]
        self.scale = np.concatenate([self.coords.scale(x_typ), D_SCALE, np.abs(theta0)])
        q = self.names.pack(
            qd=settings.acceleration, F_r=settings.wind_force, F_t=settings.wind_force,
            M_d=settings.column_torque,
            **{n: settings.mass_rate * abs(theta0[k]) for k, n in enumerate(self.theta)},
        )  # fmt: skip
        self.Qd = np.diag((q / self.scale) ** 2 * self.Ts + 1e-14)
        self._build(full)

    @property
    def nz(self) -> int:
        """Size of ``z``."""
        return len(self.names)

    def _physical(self, z, p):
        """``(x, d, p(θ))`` of a scaled symbolic ``z``."""
        zs = z * ca.DM(self.scale)
        x = self.coords.to_model(self.names.take(zs, self.coords.names.names))
        d = self.names.take(zs, self.model.disturbance_names)
        names = self.model.parameter_names
        rows = [self.names.take(zs, [n]) if n in self.theta else p[k] for k, n in enumerate(names)]
        return x, d, ca.vertcat(*rows)

    def _build(self, full) -> None:
        model = self.model
        z, f = ca.SX.sym("z", self.nz), ca.SX.sym("f", model.nu)
        w, p = ca.SX.sym("w", model.nu), ca.SX.sym("p", model.n_p)
        x, d, p_z = self._physical(z, p)
        y = sensor_map(model, full)(x, f, p_z)
        self._h = ca.Function("h", [z, f, p], [y, ca.jacobian(y, z)])
        n_rest = model.nd + len(self.theta)

        def zdot(zz, ff):
            xx, dd, pp = self._physical(zz, p)
            ydot = self.coords.from_model(model.f_disturbed(xx, ff, pp, dd))
            return ca.vertcat(ydot, ca.SX.zeros(n_rest)) / ca.DM(self.scale)

        if model.kind == "control":
            self._flow = self._rk4(z, f, w, p, zdot)
        else:
            self._A = ca.Function("A", [z, f, p], [ca.jacobian(zdot(z, f), z)])
            dae = {"x": ca.vertcat(z, f), "u": w, "p": p, "ode": ca.vertcat(zdot(z, f), w)}
            opts = {"abstol": 1e-9, "reltol": 1e-7, "max_num_steps": 20000}
            grid = [self.Ts * (k + 1) / PIECES for k in range(PIECES)]
            self._cvodes = ca.integrator("ekf_flow", "cvodes", dae, 0.0, grid, opts)
            self._flow = None

    def _rk4(self, z, f, w, p, zdot) -> ca.Function:
        zs = rk4(zdot, z, f, w, self.Ts, RK4_STEPS)
        return ca.Function("ekf_flow", [z, f, w, p], [zs, ca.jacobian(zs, z)])

    def initial(self, x0, d0, std) -> EkfState:
        """An estimate at model state ``x0``, disturbance ``d0``, std per entry of ``z``
        (:func:`initial_std`); the parameters start at their nominal values."""
        theta0 = self.scale[self.nz - len(self.theta) :]
        z = np.concatenate([self.coords.from_model(np.asarray(x0, float)), d0, theta0])
        return EkfState(z / self.scale, np.diag((np.asarray(std) / self.scale) ** 2))

    def estimate(self, est: EkfState, f: np.ndarray) -> Estimate:
        """The physical :class:`Estimate` of ``est`` at references ``f``."""
        zs = est.z * self.scale
        x = self.coords.to_model(self.names.take(zs, self.coords.names.names))
        d = self.names.take(zs, self.model.disturbance_names)
        p = self.p.copy()
        for n in self.theta:
            p[self.model.parameter_names.index(n)] = self.names.take(zs, [n])[0]
        return Estimate(np.asarray(x, float), np.asarray(f, float).copy(), d, p)

    def update(self, est: EkfState, y: np.ndarray, f: np.ndarray) -> EkfState:
        """Correct the estimate with the measurement ``y`` at references ``f``."""
        y_hat, H = (np.array(v) for v in self._h(est.z, f, self.p))
        S = H @ est.P @ H.T + self.R
        K = np.linalg.solve(S, H @ est.P).T
        z = est.z + K @ (np.asarray(y, float) - y_hat.ravel())
        IKH = np.eye(self.nz) - K @ H
        P = IKH @ est.P @ IKH.T + K @ self.R @ K.T
        return EkfState(z, 0.5 * (P + P.T))

    def predict(self, est: EkfState, f: np.ndarray, w: np.ndarray) -> EkfState:
        """Propagate over one sample from references ``f`` ramping at rates ``w``."""
        if self._flow is not None:
            z, F = (np.array(v) for v in self._flow(est.z, f, w, self.p))
            z = z.ravel()
        else:
            u = np.tile(np.asarray(w, float)[:, None], (1, PIECES))
            args = {"x0": np.concatenate([est.z, f]), "p": self.p, "u": u}
            (xf,) = call_with_arrays(self._cvodes, args, ["xf"])
            nodes = np.hstack([args["x0"][:, None], xf])
            F = np.eye(self.nz)
            for k in range(PIECES):
                mid = 0.5 * (nodes[:, k] + nodes[:, k + 1])
                A = np.array(self._A(mid[: self.nz], mid[self.nz :], self.p))
                F = expm(A * (self.Ts / PIECES)) @ F
            z = xf[: self.nz, -1]
        P = F @ est.P @ F.T + self.Qd
        return EkfState(z, 0.5 * (P + P.T))

    def std(self, est: EkfState) -> np.ndarray:
        """Standard deviations of ``z``, physical units."""
        return np.sqrt(np.diag(est.P)) * self.scale

    def nees(self, est: EkfState, x_true: np.ndarray, d_true: np.ndarray) -> float:
        """Normalised estimation error squared of ``(y, d)``, ``eᵀ P⁻¹ e``, against the truth
        (the parameters taken as right)."""
        z_true = self.initial(x_true, d_true, np.ones(self.nz)).z
        n = self.nz - len(self.theta)
        e = (z_true - est.z)[:n]
        return float(e @ np.linalg.solve(est.P[:n, :n], e))


def initial_std(ekf: Ekf, settings: Estimator, u0: float, z: float) -> np.ndarray:
    """Initial standard deviations of ``z``: positions, sway, rates, disturbance, parameters."""
    sway = settings.initial_sway
    named = {"alpha": 1e-3, "phi": 1e-3, "rope_stretch": 1e-3, "psi": sway * u0 / z,
             "x": sway * u0, "u": 1e-2}  # fmt: skip
    x = [named.get(n, 1e-2) for n in ekf.coords.names.names]
    theta = ekf.scale[ekf.nz - len(ekf.theta) :] * settings.initial_mass
    return np.array([*x, 300.0, 300.0, 5e3, *theta])
