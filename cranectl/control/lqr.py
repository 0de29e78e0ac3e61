r"""The LQR baseline: a discrete LQR on the control model linearised at the steady motion.

The crane's dynamics do not change when column, drive and load turn together, nor (over a
sample) with the rope length, so the regulated state is the control model's state relative
to the column, with the converter references as states and their rates as inputs,

.. math:: e = (α − φ,\ ψ − φ,\ x,\ \dot φ,\ \dot ψ,\ \dot x,\ f_1,\ f_2),\qquad w = \dot f,

``u`` held at its estimate (:mod:`.steady`). Linearised at the steady motion ``ē`` of the
commanded speeds (:meth:`LqrController.target`), ``ė = A e + B w`` is sampled exactly with
the rates held over a sample (``[A_d, B_d] = e^{[A, B; 0, 0] T_s}``,
:func:`~.estimator.expm`), and the gain ``K`` solves the discrete Riccati equation
(:func:`dlqr`) of the cost

.. math:: \sum_k T_s\,\big(\|W^{1/2} C (e_k − e^*_k)\|^2 + w_m \|w_k\|^2\big)

with the MPC's weights on the same normalised outputs (``C = ∂(ν_r, ν_t, ν̇_r, ν̇_t, φ̇, u̇,
α̇ − φ̇)/∂e``, the scales of :mod:`cranectl.optimal.horizon`). The control is ``w_k = w^*_k − K(e_k −
e^*_k)``, clipped to the frequency-rate limit, with the target ``e^*`` offset-free: the
steady motion of the commanded speeds under the estimated wind and load, solved each step
by Newton from the last one (:class:`~.steady.SteadyMotion`), plus, while a planned motion is
tracked (``track: optimal``), the plan itself (the control model simulated under its
references, nominal and calm) shifted by how much the estimate moves the final steady
motion, with the plan's rates ``w^*`` as feedforward.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..optimal.horizon import NU_0 as _NU_0
from ..optimal.horizon import NU_DOT_0 as _NU_DOT_0
from ..optimal.horizon import OMEGA_0 as _OMEGA_0
from ..optimal.horizon import V_0 as _V_0
from ..problem import Setup
from ..problem.mpc_schema import Mpc
from .contract import StepRecord
from .estimator import Estimate, expm, rk4
from .reference import Reference
from .steady import REGULATED, SteadyMotion

__all__ = ["REGULATED", "LqrController", "dlqr"]


def dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, tol: float = 1e-12,
         max_iter: int = 100000) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    r"""The discrete LQR: ``(K, P)`` with ``P`` the stabilising solution of

    .. math:: P = Q + A^\top P A - A^\top P B (R + B^\top P B)^{-1} B^\top P A,
              \qquad K = (R + B^\top P B)^{-1} B^\top P A,

    by the doubling algorithm (each step squares the horizon of the Riccati recursion).
    """
    n = A.shape[0]
    Ak, Gk, Hk = A.copy(), B @ np.linalg.solve(R, B.T), Q.copy()
    eye = np.eye(n)
    for _ in range(max_iter):
        W = np.linalg.inv(eye + Gk @ Hk)
        A_next = Ak @ W @ Ak
        G_next = Gk + Ak @ W @ Gk @ Ak.T
        H_next = Hk + Ak.T @ Hk @ W @ Ak
        done = np.linalg.norm(H_next - Hk, 1) <= tol * max(1.0, np.linalg.norm(H_next, 1))
        Ak, Gk, Hk = A_next, G_next, H_next
        if done:
            break
    P = 0.5 * (Hk + Hk.T)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, P


class LqrController:
    """The LQR of the module docstring; implements :class:`~.contract.Controller`.

    Parameters
    ----------
    setup
        The controller's bound problem (limits, nominal parameters).
    model
        The control model.
    settings
        The ``mpc:`` section (weights, sample time).
    reference
        What to track.
    """

    def __init__(self, setup: Setup, model, settings: Mpc, reference: Reference):
        self.setup, self.model, self.settings, self.reference = setup, model, settings, reference
        self.Ts = float(settings.sample_time)
        self.rate_limit = float(setup.problem.optimal.limits.frequency_rate)
        self.steady = SteadyMotion(model)
        self._build()
        self.K: np.ndarray | None = None
        self._plan: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ model pieces
    def _build(self) -> None:
        m, steady = self.model, self.steady
        e, w, u, p, d = steady.symbols
        edot = steady.edot(e, w, u, p, d)
        self._AB = ca.Function("AB", [e, w, u, p, d], [ca.jacobian(edot, e), ca.jacobian(edot, w)])
        y = m.output(steady.outputs(e, u, p))
        wt = self.settings.weights
        c = ca.vertcat(
            np.sqrt(wt.sway) * y.nu_r / _NU_0, np.sqrt(wt.sway) * y.nu_t / _NU_0,
            np.sqrt(wt.sway_rate) * y.nu_r_dot / _NU_DOT_0,
            np.sqrt(wt.sway_rate) * y.nu_t_dot / _NU_DOT_0,
            np.sqrt(wt.speed) * y.phi_dot / _OMEGA_0,
            np.sqrt(wt.hoist_speed) * y.u_dot / _V_0,
            np.sqrt(wt.elastic) * (y.alpha_dot - y.phi_dot) / _OMEGA_0,
        )  # fmt: skip
        self._C = ca.Function("C", [e, u, p], [ca.jacobian(c, e)])
        # The plan on the control model (state X = (x, f)), RK4 over a sample.
        X = ca.SX.sym("X", m.nx + m.nu)
        x, f = m.split(X)
        x_next = rk4(lambda z, ff: m.f_disturbed(z, ff, p, d), x, f, w, self.Ts, 4)
        self._sim = ca.Function("sim", [X, w, p, d], [ca.vertcat(x_next, f + self.Ts * w)])

    def regulated(self, X: np.ndarray) -> np.ndarray:
        """``e`` of a control state with references ``X = (x, f)``."""
        return self.steady.relative(X)

    def target(self, speeds, est: Estimate) -> np.ndarray:
        """The steady motion ``e`` at column speed and lowering speed ``speeds`` under the
        estimate's wind and load (:class:`~.steady.SteadyMotion`)."""
        return self.steady.target(speeds, est)

    def sampled(self, e_bar: np.ndarray, u: float, p: np.ndarray):
        """``(A_d, B_d)``: the linearisation at ``e_bar`` sampled with the rates held."""
        A, B = (np.array(v) for v in self._AB(e_bar, np.zeros(2), u, p, np.zeros(self.model.nd)))
        n, mu = A.shape[0], B.shape[1]
        M = np.zeros((n + mu, n + mu))
        M[:n, :n], M[:n, n:] = A, B
        Phi = expm(M * self.Ts)
        return Phi[:n, :n], Phi[:n, n:]

    def gain(self, e_bar: np.ndarray, u: float, p: np.ndarray) -> np.ndarray:
        """The LQR gain of the linearisation at ``e_bar`` (module docstring)."""
        Ad, Bd = self.sampled(e_bar, u, p)
        n, mu = Bd.shape
        C = np.array(self._C(e_bar, u, p))
        Q = self.Ts * (C.T @ C) + 1e-9 * np.eye(n)
        R = self.Ts * self.settings.weights.smoothness * np.eye(mu)
        K, _ = dlqr(Ad, Bd, Q, R)
        return K

    # ------------------------------------------------------------------ the contract
    def start(self, est: Estimate) -> None:
        """Linearise at the steady motion of the largest commanded column speed; the plan."""
        ref = self.reference.values
        k = int(np.argmax(np.abs(ref[0])))
        e_bar = self.target(ref[:2, k], est)
        self.K = self.gain(e_bar, float(self.model.state(est.x).u), est.p)
        if self.reference.track_frequencies:
            self._plan = self._simulate_plan(est)
        else:
            self.steady.target(ref[:2, 0], est, restart=True)

    def _simulate_plan(self, est: Estimate):
        """The plan's ``e`` and rates at the samples, and the nominal final target."""
        t_end = float(self.reference.t[-1])
        K = int(np.ceil(t_end / self.Ts)) + 1
        t = np.arange(K + 1) * self.Ts
        f = self.reference.at(t)[2:4]
        w = np.diff(f, axis=1) / self.Ts
        X = np.concatenate([est.x, f[:, 0]])
        d0 = np.zeros(self.model.nd)
        e = [self.regulated(X)]
        for k in range(K):
            X = np.array(self._sim(X, w[:, k], self.setup.p, d0)).ravel()
            e.append(self.regulated(X))
        nominal = Estimate(*self.model.split(X), d0, self.setup.p)
        final = self.steady.target(self.reference.values[:2, -1], nominal, restart=True)
        self.steady.target(self.reference.values[:2, 0], est, restart=True)
        return np.array(e).T, w, final

    def step(self, t: float, est: Estimate) -> tuple[np.ndarray, StepRecord]:
        """``w = w* − K(e − e*)``, clipped to the rate limit (module docstring)."""
        speeds = self.reference.knots(t, np.zeros(1))[:2, 0]
        e = self.regulated(est.X)
        if self._plan is None:
            e_star, w_star = self.target(speeds, est), np.zeros(2)
        else:
            e_plan, w_plan, final = self._plan
            k = min(int(round(t / self.Ts)), w_plan.shape[1] - 1)
            shift = self.target(self.reference.values[:2, -1], est) - final
            e_star, w_star = e_plan[:, k] + shift, w_plan[:, k]
        w = np.clip(w_star - self.K @ (e - e_star), -self.rate_limit, self.rate_limit)
        return w, StepRecord(t, 0.0, 0, True, "gain", False, float("nan"))

    def reject(self, t: float) -> np.ndarray:
        """The fallback of an overrunning step: hold the references."""
        return np.zeros(2)

    def prepare(self, t_next: float, predicted: Estimate) -> float:
        """Nothing to prepare (the gain is fixed)."""
        return 0.0
