r"""The crane's steady motion relative to the column, for the controllers' targets.

The dynamics do not change when column, drive and load turn together, nor (over a sample)
with the rope length, so a steady slewing and lowering is a fixed point of the state
relative to the column,

.. math:: e = (α − φ,\ ψ − φ,\ x,\ \dot φ,\ \dot ψ,\ \dot x,\ f_1,\ f_2),

with ``u`` held. :meth:`SteadyMotion.target` solves, by Newton from the last solution, for
the ``(α − φ, ψ − φ, x, f₁, f₂)`` at which the control model at column speed ``Ω`` and
lowering speed ``U`` (``φ̇ = ψ̇ = Ω``, ``ẋ = 0``) is at rest: ``α̇ = Ω``, ``φ̈ = ψ̈ = ẍ = 0``,
``u̇ = U``, under the estimated wind ``d`` and load mass (the estimate's ``p``): the
offset-free target of the LQR (:mod:`.lqr`) and the sway the real-time MPC holds the load
at (:mod:`.rti_mpc`: the lean under the wind, the centrifugal radius, exactly as the model
has them).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .estimator import Estimate

#: The relative state's names (``d_alpha = α − φ``, ``d_psi = ψ − φ``).
REGULATED = ("d_alpha", "d_psi", "x", "phi_dot", "psi_dot", "x_dot", "f1", "f2")


class SteadyMotion:
    """The relative state of the module docstring on the control ``model``, and its rest.

    Attributes
    ----------
    edot : casadi.Function
        ``(e, w, u, p, d) -> ė``.
    outputs : casadi.Function
        ``(e, u, p) -> y``: the model's outputs (its layout) at ``e``.
    """

    def __init__(self, model):
        self.model = m = model
        e, w = ca.SX.sym("e", len(REGULATED)), ca.SX.sym("w", m.nu)
        u, p, d = ca.SX.sym("u"), ca.SX.sym("p", m.n_p), ca.SX.sym("d", m.nd)
        x = m.states.vertcat({"alpha": e[0], "phi": 0, "psi": e[1], "x": e[2], "u": u,
                              "phi_dot": e[3], "psi_dot": e[4], "x_dot": e[5]})  # fmt: skip
        f = e[6:8]
        xd, s = m.state(m.f_disturbed(x, f, p, d)), m.state(x)
        edot = ca.vertcat(xd.alpha - s.phi_dot, s.psi_dot - s.phi_dot, s.x_dot,
                          xd.phi_dot, xd.psi_dot, xd.x_dot, w)  # fmt: skip
        self.symbols = (e, w, u, p, d)
        self.edot = ca.Function("edot", [e, w, u, p, d], [edot])
        y = m.outputs(x, f, p)
        self.outputs = ca.Function("outputs", [e, u, p], [y])
        sv, spd = ca.SX.sym("s", 5), ca.SX.sym("speeds", 2)
        es = ca.vertcat(sv[0], sv[1], sv[2], spd[0], spd[0], 0, sv[3], sv[4])
        u_dot = m.output(y).u_dot
        rs = ca.substitute(ca.vertcat(edot[:6], u_dot - spd[1]), ca.vertcat(e, w),
                           ca.vertcat(es, ca.DM.zeros(m.nu)))  # fmt: skip
        rs = ca.vertcat(rs[0], rs[3:7])  # ψ − φ and x are at rest by construction
        G = ca.Function("G", [sv, ca.vertcat(spd, u, p, d)], [rs])
        self._newton = ca.rootfinder("steady", "newton", G, {"abstol": 1e-10, "max_iter": 50})
        self._es = ca.Function("es", [sv, spd], [es])
        self._last: np.ndarray | None = None

    def relative(self, X: np.ndarray) -> np.ndarray:
        """``e`` of a control state with references ``X = (x, f)``."""
        x, f = self.model.split(X)
        s = self.model.state(x)
        return np.array([s.alpha - s.phi, s.psi - s.phi, s.x, s.phi_dot, s.psi_dot, s.x_dot, *f])

    def target(self, speeds, est: Estimate, restart: bool = False) -> np.ndarray:
        """The steady ``e`` at ``speeds = (Ω, U)`` under the estimate's wind and load."""
        if self._last is None or restart:
            ps = self.model.params(est.p)
            self._last = np.array([ps.M0 / ps.C1, 0.0, ps.z, *est.f])
        u = float(self.model.state(est.x).u)
        par = np.concatenate([np.asarray(speeds, float), [u], est.p, est.d])
        s = np.array(self._newton(self._last, par)).ravel()
        if np.all(np.isfinite(s)):
            self._last = s
        return np.array(self._es(self._last, speeds)).ravel()

    def sway(self, e: np.ndarray, est: Estimate) -> np.ndarray:
        """``(ν_r, ν_t)`` [rad] of the relative state ``e`` at the estimate's rope length."""
        y = np.array(self.outputs(e, self.model.state(est.x).u, est.p)).ravel()
        out = self.model.output(y)
        return np.array([float(out.nu_r), float(out.nu_t)])
