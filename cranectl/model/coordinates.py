r"""Rope-stretch coordinates: how an optimiser should see the full model's state.

The full model's drum angle β ≈ n u/r is hundreds of radians while the stretch that carries
the load is millimetres to centimetres: scaled by its own magnitude, a step in β that is
tiny for an NLP changes the rope force by a large fraction, and no diagonal scaling can fix
that. An OCP therefore works in coordinates ``Y`` where β and β̇ are replaced by the rope's
stretch at the drum and its rate,

.. math:: s = n u - r \beta, \qquad \dot s = n \dot u - r \dot\beta ,

every other entry unchanged. This is a conditioning device of the full model (its stiff
rope), so it lives with the model: :meth:`CraneModel.coordinates` returns it, a model with a
rigid rope returns the identity. ``(n, r)`` are numbers fixed when an OCP is built, not NLP
parameters: any constant invertible map is a valid change of variables, so re-solving for a
crane with another rope only makes ``s`` a slightly less apt coordinate.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .protocol import Names

#: Typical magnitudes of the coordinates, by name (rope stretch [m] and its rate [m/s]).
TYPICAL = {
    "alpha": 1.0, "rope_stretch": 0.01, "phi": 1.0, "psi": 1.0, "x": 10.0, "u": 10.0,
    "alpha_dot": 0.1, "rope_stretch_dot": 0.01, "phi_dot": 0.1, "psi_dot": 0.1, "x_dot": 0.1,
    "u_dot": 0.1,
    # a speed loop's integrator and torque at the motor shaft [N m] (the rated torques' order)
    "xi1": 30.0, "M_c1": 30.0, "xi2": 100.0, "M_c2": 100.0,
}  # fmt: skip


class StretchCoordinates:
    """The map between model states ``X`` and rope-stretch coordinates ``Y`` (see above).

    ``Y`` and ``X`` may carry more rows than the model's state (converter references, an
    optimiser's extra states): those pass through unchanged. numpy arrays have the states as
    the first axis; CasADi expressions are columns.

    Parameters
    ----------
    model
        The full model (its state layout).
    n, r
        Rope falls and drum radius [m] of the map.
    """

    def __init__(self, model, n: float, r: float):
        self.model, self.n, self.r = model, float(n), float(r)
        renamed = {"beta": "rope_stretch", "beta_dot": "rope_stretch_dot"}
        self.names = Names(
            [renamed.get(s, s) for s in model.state_names],
            {g: [renamed.get(s, s) for s in m] for g, m in model.state_groups.items()},
            "coordinate",
        )
        self._i = {k: model.index(k) for k in ("beta", "beta_dot", "u", "u_dot")}

    @property
    def rope(self) -> tuple[float, float]:
        """``(n, r)``."""
        return self.n, self.r

    def to_model(self, Y):
        r"""``X`` from ``Y``: :math:`\beta = (n u - s)/r`, :math:`\dot\beta = (n\dot u - \dot s)/r`
        (every other row unchanged)."""
        n, r, i = self.n, self.r, self._i
        if isinstance(Y, (ca.SX, ca.MX)):
            rows = [Y[k] for k in range(Y.shape[0])]
            rows[i["beta"]] = (n * Y[i["u"]] - Y[i["beta"]]) / r
            rows[i["beta_dot"]] = (n * Y[i["u_dot"]] - Y[i["beta_dot"]]) / r
            return ca.vertcat(*rows)
        X = np.array(Y, dtype=float)
        X[i["beta"]] = (n * X[i["u"]] - X[i["beta"]]) / r
        X[i["beta_dot"]] = (n * X[i["u_dot"]] - X[i["beta_dot"]]) / r
        return X

    def from_model(self, X):
        """``Y`` from ``X`` (the inverse of :meth:`to_model`); numpy or CasADi."""
        n, r, i = self.n, self.r, self._i
        if isinstance(X, (ca.SX, ca.MX)):
            rows = [X[k] for k in range(X.shape[0])]
            rows[i["beta"]] = n * X[i["u"]] - r * X[i["beta"]]
            rows[i["beta_dot"]] = n * X[i["u_dot"]] - r * X[i["beta_dot"]]
            return ca.vertcat(*rows)
        Y = np.array(X, dtype=float)
        Y[i["beta"]] = n * Y[i["u"]] - r * Y[i["beta"]]
        Y[i["beta_dot"]] = n * Y[i["u_dot"]] - r * Y[i["beta_dot"]]
        return Y

    def jacobian(self) -> np.ndarray:
        """``∂X/∂Y`` of the model state (nx × nx, constant: the map is linear)."""
        return self.to_model(np.eye(self.model.nx))

    def scale(self, x0: np.ndarray) -> np.ndarray:
        """Typical magnitudes of ``Y`` near the model state ``x0`` (variable scaling)."""
        y0 = self.names.view(self.from_model(np.asarray(x0, dtype=float)[: self.model.nx]))
        s = self.names.pack({k: v for k, v in TYPICAL.items() if k in self.names})
        for name in ("rope_stretch", "x", "u"):  # ~ m g/(n C2), the load radius, the rope
            k = self.names.index(name)
            s[k] = max(s[k], abs(float(y0[name])))
        return s

    def defect_scale(self, p: np.ndarray, x0: np.ndarray) -> np.ndarray:
        """Row scale of implicit defects ``M T_v ÿ = rhs``: typical ``|M T_v| s_ẏ`` per row.

        The velocity rows are momenta balances whose entries reach ~5e6 (the slewing part's
        inertia); dividing by ``|M(q₀) T_v| s_ẏ`` makes them O(1) like the explicit form's
        rows. ``M`` changes little over a manoeuvre, so ``x0``'s is representative.
        """
        s = self.scale(x0)
        q, qd = (self.model.indices([g]) for g in ("q", "qd"))
        M = np.array(self.model.mass_matrix(np.asarray(x0)[q], p))
        MT = M @ self.jacobian()[np.ix_(qd, qd)]
        s[qd] = np.abs(MT) @ s[qd]
        return s
