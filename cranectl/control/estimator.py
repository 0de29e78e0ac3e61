r"""Extended Kalman filter on the controller's model: the full state and the disturbance.

The filter's state is ``z = (y(x), d)``: the crane state in the model's OCP coordinates
(rope stretch for the full model, :mod:`cranectl.model.coordinates`; β ≈ n u/r is hundreds
of radians while
the stretch that carries the load is centimetres, and a covariance in β and u would be
singular to working precision) and the disturbance ``d = (F_r, F_t, M_d)`` of
:mod:`cranectl.model.wind` as a random walk, for offset-free control. The converter
references ``f`` are the controller's own commands and are known.

Continuous-discrete EKF with sample time ``T_s``:

.. math::
    \hat z^-_{k+1} = \Phi_{T_s}(\hat z_k, w_k) \ \text{(the model integrated by CVODES)},\qquad
    P^-_{k+1} = F_k P_k F_k^\top + Q_d,\qquad
    F_k = \prod_{j} e^{A(\bar z_j) T_s/4},\ A = \partial\dot z/\partial z

    K = P^- H^\top (H P^- H^\top + R)^{-1},\quad
    \hat z = \hat z^- + K(y - h(\hat z^-)),\quad
    P = (I - K H) P^- (I - K H)^\top + K R K^\top \ \text{(Joseph form)}

with ``A`` and ``H = ∂h/∂z`` from CasADi's AD, ``Q_d = diag(q_a² T_s`` on the velocities,
``q_F² T_s, q_F² T_s, q_M² T_s)`` (a random walk with steps at the samples) and
``R = diag(σ_i²)``. All of it runs on ``z`` scaled by its typical magnitudes.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import CraneModel, Names
from ..problem.mpc_schema import Estimator, Sensors
from ..simulation.sensing import SENSOR_NAMES, measurement_function
from ..simulation.simulator import call_with_arrays

#: Pieces of a sample on which the transition matrix is the exponential of the Jacobian at
#: the piece's midpoint (of the integrated flow): one piece linearised at the sample's start
#: gave a NEES of 1.6 times its dimension on a start-up, four give 1.0-1.1; the flow's exact
#: sensitivities (CVODES) cost 70 times as much.
_PIECES = 4
#: Typical magnitudes of ``d`` [N, N, N m] (the filter's scaling).
D_SCALE = np.array([1e3, 1e3, 1e4])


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
    """The estimate: ``z`` (OCP coordinates and ``d``, scaled) and its covariance."""

    z: np.ndarray
    P: np.ndarray


class Ekf:
    """The EKF of the module docstring on the controller's model.

    Parameters
    ----------
    model, p
        The controller's model and its (nominal) parameters.
    coords
        The model's OCP coordinates (:meth:`~cranectl.model.CraneModel.coordinates`).
    sample_time
        ``T_s`` [s].
    sensors
        Noise of each sensor (``R``); a zero noise is floored at 1 % of the default's.
    settings
        The random walks' intensities (``Q_d``).
    """

    def __init__(
        self,
        model: CraneModel,
        p: np.ndarray,
        coords,
        sample_time: float,
        sensors: Sensors | None,
        settings: Estimator,
        X_typical: np.ndarray,
    ):
        self.model, self.coords = model, coords
        self.p, self.Ts = np.asarray(p, float), float(sample_time)
        #: The layout of ``z``: the coordinates, then the disturbances.
        self.names = Names(
            (*coords.names.names, *model.disturbance_names), coords.names.groups, "EKF state"
        )
        default = np.array([getattr(Sensors(), n).noise for n in SENSOR_NAMES])
        std = np.array([getattr(sensors, n).noise for n in SENSOR_NAMES]) if sensors else default
        self.R = np.diag(np.maximum(std, 0.01 * default) ** 2)
        x_typical, _ = model.split(X_typical)
        self.scale = np.concatenate([coords.scale(x_typical), D_SCALE])
        q = self.names.pack(
            qd=settings.acceleration,
            F_r=settings.wind_force,
            F_t=settings.wind_force,
            M_d=settings.column_torque,
        )
        self.Qd = np.diag((q / self.scale) ** 2 * self.Ts + 1e-14)
        self._build(model)

    @property
    def nz(self) -> int:
        """Size of ``z``."""
        return len(self.names)

    def _split(self, z):
        """``(y, d)``: the coordinates and the disturbance of ``z`` (numeric or symbolic)."""
        own = self.coords.names.names
        return self.names.take(z, own), self.names.take(z, self.model.disturbance_names)

    def _build(self, model: CraneModel) -> None:
        h = measurement_function(model)
        z, f = ca.SX.sym("z", self.nz), ca.SX.sym("f", model.nu)
        w, p = ca.SX.sym("w", model.nu), ca.SX.sym("p", model.n_p)
        S = ca.DM(self.scale)
        y_z, d = self._split(z * S)  # physical z from the scaled one
        x = self.coords.to_model(y_z)
        ydot = self.coords.from_model(model.f_disturbed(x, f, p, d))
        zdot = ca.vertcat(ydot, ca.SX.zeros(model.nd)) / S
        self._A = ca.Function("A", [z, f, p], [ca.jacobian(zdot, z)])
        y = h(x, f, p)
        self._h = ca.Function("h", [z, f, p], [y, ca.jacobian(y, z)])
        ode = ca.vertcat(zdot, w)
        dae = {"x": ca.vertcat(z, f), "u": w, "p": p, "ode": ode}
        opts = {"abstol": 1e-9, "reltol": 1e-7, "max_num_steps": 20000}
        grid = [self.Ts * (k + 1) / _PIECES for k in range(_PIECES)]
        self._flow = ca.integrator("ekf_flow", "cvodes", dae, 0.0, grid, opts)

    def initial(self, x0: np.ndarray, d0: np.ndarray, std: np.ndarray) -> EkfState:
        """An estimate at model state ``x0``, disturbance ``d0``, std per ``z``."""
        z = np.concatenate([self.coords.from_model(x0), d0]) / self.scale
        return EkfState(z, np.diag((np.asarray(std) / self.scale) ** 2))

    def model_state(self, est: EkfState) -> tuple[np.ndarray, np.ndarray]:
        """``(x (12), d (3))`` of an estimate, in model coordinates and physical units."""
        y, d = self._split(est.z * self.scale)
        return self.coords.to_model(y), d

    def update(self, est: EkfState, y: np.ndarray, f: np.ndarray) -> EkfState:
        """Correct the estimate with the measurement ``y`` (7,) at references ``f``."""
        y_hat, H = (np.array(v) for v in self._h(est.z, f, self.p))
        y_hat = y_hat.ravel()
        S = H @ est.P @ H.T + self.R
        K = np.linalg.solve(S, H @ est.P).T
        z = est.z + K @ (np.asarray(y, float) - y_hat)
        IKH = np.eye(self.nz) - K @ H
        P = IKH @ est.P @ IKH.T + K @ self.R @ K.T
        return EkfState(z, 0.5 * (P + P.T))

    def predict(self, est: EkfState, f: np.ndarray, w: np.ndarray) -> EkfState:
        """Propagate over one sample with references ``f`` at its start and rates ``w``."""
        u = np.tile(np.asarray(w, float)[:, None], (1, _PIECES))
        args = {"x0": np.concatenate([est.z, f]), "p": self.p, "u": u}
        (xf,) = call_with_arrays(self._flow, args, ["xf"])
        nodes = np.hstack([args["x0"][:, None], xf])
        F = np.eye(self.nz)
        for k in range(_PIECES):
            mid = 0.5 * (nodes[:, k] + nodes[:, k + 1])
            A = np.array(self._A(mid[: self.nz], mid[self.nz :], self.p))
            F = expm(A * (self.Ts / _PIECES)) @ F
        P = F @ est.P @ F.T + self.Qd
        return EkfState(xf[: self.nz, -1], 0.5 * (P + P.T))

    def nees(self, est: EkfState, x_true: np.ndarray, d_true: np.ndarray) -> float:
        """Normalised estimation error squared, ``eᵀ P⁻¹ e``, against the truth."""
        z_true = self.initial(x_true, d_true, np.ones(self.nz)).z
        e = z_true - est.z
        return float(e @ np.linalg.solve(est.P, e))
