"""Equations of motion from energies, by automatic differentiation (Lagrange, 2nd kind).

For kinetic energy ``T(q, q̇)``, potential energy ``P(q)``, Rayleigh function ``R(q, q̇)``
and generalised forces ``Q``, the Lagrange equations (paper eq. 1)

    d/dt ∂T/∂q̇ − ∂T/∂q = Q − ∂P/∂q − ∂R/∂q̇

are written in mass-matrix form

    M(q, q̇) q̈ = Q + ∂T/∂q − ∂P/∂q − ∂R/∂q̇ − (∂²T/∂q̇∂q) q̇,     M = ∂²T/∂q̇²,

which holds for any T (no assumption of a quadratic form is needed, though T here is one).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True)
class MassMatrixForm:
    """``M q̈ = rhs`` as CasADi expressions in the symbols the energies were built from."""

    M: ca.SX
    rhs: ca.SX

    def accelerations(self) -> ca.SX:
        """``q̈ = M⁻¹ rhs`` (symbolic linear solve; M is small and dense)."""
        return ca.solve(self.M, self.rhs)


def mass_matrix_form(T: ca.SX, P: ca.SX, R: ca.SX, Q: ca.SX, q: ca.SX, qd: ca.SX) -> MassMatrixForm:
    """Derive ``M q̈ = rhs`` from the energies by automatic differentiation.

    Parameters
    ----------
    T, P, R
        Scalar kinetic energy, potential energy and Rayleigh dissipation function.
    Q
        Generalised (non-conservative, non-dissipative) forces, same length as ``q``.
    q, qd
        Generalised coordinates and velocities (pure symbols).
    """
    dT_dqd = ca.gradient(T, qd)
    M = ca.jacobian(dT_dqd, qd)
    rhs = (
        Q
        + ca.gradient(T, q)
        - ca.gradient(P, q)
        - ca.gradient(R, qd)
        # (∂²T/∂q̇∂q) q̇ as one forward directional derivative: half the instructions of
        # forming the 6x6 Jacobian and multiplying (the same numbers to round-off).
        - ca.jtimes(dT_dqd, q, qd)
    )
    return MassMatrixForm(M=M, rhs=rhs)
