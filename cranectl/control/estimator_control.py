r"""Extended Kalman filter on the control model: its state and the disturbance.

The filter's state is ``z = (x, d)``: the control model's state (:mod:`cranectl.model.reduced`,
8 slow states; the rope is rigid, so the stretch that made the full model's covariance
singular is not a state) and the wind ``d = (F_r, F_t, M_d)`` as a random walk (offset-free
control). The converter references ``f`` are the controller's own commands, known, and ramp
at the applied rates ``w`` during a sample.

Discrete EKF with sample time ``T_s``: the model is slow (largest ``|λ|`` ≈ 1.6 1/s), so the
transition is ``m`` RK4 steps of ``(ż, ḟ) = (f_d(x, f, p, d), 0, w)`` and its exact Jacobian,

.. math::
    \hat z^-_{k+1} = \Phi(\hat z_k, f_k, w_k),\quad
    F_k = \partial\Phi/\partial z,\quad P^-_{k+1} = F_k P_k F_k^\top + Q_d,

    K = P^- H^\top (H P^- H^\top + R)^{-1},\quad
    \hat z = \hat z^- + K(y - h(\hat z^-)),\quad
    P = (I - K H) P^- (I - K H)^\top + K R K^\top \ \text{(Joseph form)}.

The measurement ``h`` is the sensors' (:func:`cranectl.simulation.sensing.measurement_function`)
of the full state the control state stands for (``to_full``: β from the static stretch, the
drive speeds from the quasi-static slips). ``Q_d = diag(q_a² T_s`` on the velocities,
``q_F² T_s, q_F² T_s, q_M² T_s)``, ``R = diag(σ_i²)``; everything on ``z`` scaled by its
typical magnitudes.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..problem.mpc_schema import Estimator, Sensors
from ..simulation.sensing import SENSOR_NAMES, measurement_function
from .estimator import D_SCALE, EkfState

#: A sensor's noise in ``R`` is at least this fraction of its default: the control model
#: cannot explain the full plant's measurements exactly (the rope's stretch transient, the
#: drives' slip dynamics), and a filter that trusts them to 1 % of the default noise moved
#: its estimate off the model's valid region on the noise-free start-up (the RTI's QP then
#: failed at 0.6 s).
_R_FLOOR = 0.3
#: RK4 steps per sample of the prediction (0.05 s at T_s = 0.2 s: |λ| δ ≈ 0.08).
_STEPS = 4


class ControlEkf:
    """The EKF of the module docstring.

    Parameters
    ----------
    model, full
        The control model and the full model (whose sensors are simulated).
    p
        Nominal parameters.
    sample_time
        ``T_s`` [s].
    sensors
        Noise of each sensor (``R``); floored at :data:`_R_FLOOR` of the default's.
    settings
        The random walks' intensities (``Q_d``).
    x_scale
        Typical magnitudes of the control state.
    """

    def __init__(self, model, full, p, sample_time, sensors: Sensors | None,
                 settings: Estimator, x_scale: np.ndarray):  # fmt: skip
        self.model, self.p, self.Ts = model, np.asarray(p, float), float(sample_time)
        nx, nd = model.nx, model.nd
        self.nz = nx + nd
        default = np.array([getattr(Sensors(), n).noise for n in SENSOR_NAMES])
        std = np.array([getattr(sensors, n).noise for n in SENSOR_NAMES]) if sensors else default
        self.R = np.diag(np.maximum(std, _R_FLOOR * default) ** 2)
        self.scale = np.concatenate([x_scale, D_SCALE])
        q = np.zeros(self.nz)
        for name in model.state_names:
            if name.endswith("_dot"):
                q[model.index(name)] = settings.acceleration
        q[nx:] = [settings.wind_force, settings.wind_force, settings.column_torque]
        self.Qd = np.diag((q / self.scale) ** 2 * self.Ts + 1e-14)
        self._build(full)

    def _build(self, full) -> None:
        model, nx = self.model, self.model.nx
        z, f, w = ca.SX.sym("z", self.nz), ca.SX.sym("f", 2), ca.SX.sym("w", 2)
        p = ca.SX.sym("p", model.n_p)
        S = ca.DM(self.scale)

        def rate(zs, fs):
            xdot = model.f_disturbed(zs[:nx], fs, p, zs[nx:])
            return ca.vertcat(xdot, ca.SX.zeros(model.nd))

        zs, fs, dt = z * S, f, self.Ts / _STEPS
        for _ in range(_STEPS):
            k1 = rate(zs, fs)
            k2 = rate(zs + dt / 2 * k1, fs + dt / 2 * w)
            k3 = rate(zs + dt / 2 * k2, fs + dt / 2 * w)
            k4 = rate(zs + dt * k3, fs + dt * w)
            zs, fs = zs + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), fs + dt * w
        z_next = zs / S
        self._flow = ca.Function("ekf_flow", [z, f, w, p], [z_next, ca.jacobian(z_next, z)])
        h = measurement_function(full)
        x = (z * S)[:nx]
        y = h(model.to_full(x, f, p), f, p)
        self._h = ca.Function("h", [z, f, p], [y, ca.jacobian(y, z)])

    def initial(self, x0: np.ndarray, d0: np.ndarray, std: np.ndarray) -> EkfState:
        """An estimate at control state ``x0``, disturbance ``d0``, std per entry of ``z``."""
        z = np.concatenate([x0, d0]) / self.scale
        return EkfState(z, np.diag((np.asarray(std) / self.scale) ** 2))

    def model_state(self, est: EkfState) -> tuple[np.ndarray, np.ndarray]:
        """``(x, d)`` of an estimate, physical units."""
        zs = est.z * self.scale
        return zs[: self.model.nx], zs[self.model.nx :]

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
        z, F = (np.array(v) for v in self._flow(est.z, f, w, self.p))
        P = F @ est.P @ F.T + self.Qd
        return EkfState(z.ravel(), 0.5 * (P + P.T))

    def std(self, est: EkfState) -> np.ndarray:
        """Standard deviations of ``z``, physical units."""
        return np.sqrt(np.diag(est.P)) * self.scale


def initial_std(model, sway: float, u0: float, z: float) -> np.ndarray:
    """Initial standard deviations of ``z`` (positions, sway, rates, disturbance)."""
    named = {"alpha": 1e-3, "phi": 1e-3, "psi": sway * u0 / z, "x": sway * u0, "u": 1e-2}
    x = [named.get(n, 1e-2) for n in model.state_names]
    return np.array([*x, 300.0, 300.0, 5e3])
