"""Transcription methods: collocation (Radau IIA, Gauss-Legendre nodes and their Lagrange
basis) and multiple shooting with an explicit Runge-Kutta integrator."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import casadi as ca
import numpy as np

from .statement import FloatArray


@dataclass(frozen=True)
class Collocation:
    """Collocation method: ``N`` equal intervals, polynomial ``degree``, ``scheme``.

    ``scheme`` is ``"radau"`` (Radau IIA, includes the interval end, order
    ``2*degree - 1``) or ``"legendre"`` (Gauss-Legendre, order ``2*degree``).
    """

    N: int = 50
    degree: int = 3
    scheme: Literal["radau", "legendre"] = "radau"
    #: Transcription name (``optimal.transcription``).
    name: ClassVar[str] = "collocation"

    def __post_init__(self) -> None:
        if self.N < 1 or self.degree < 1:
            raise ValueError("N and degree must be >= 1")
        if self.scheme not in ("radau", "legendre"):
            raise ValueError("scheme must be 'radau' or 'legendre'")

    @property
    def tau(self) -> FloatArray:
        """Normalised nodes ``[0, tau_1, ..., tau_d]`` of one interval."""
        return np.array([0.0, *ca.collocation_points(self.degree, self.scheme)])

    def coefficients(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        r"""Return ``(C, D, B)`` of the Lagrange basis :math:`\ell_r` on :attr:`tau`.

        :math:`C_{rj} = \ell_r'(\tau_j)` (derivative matrix) and
        :math:`D_r = \ell_r(1)` (end-of-interval value).  The quadrature weights
        :math:`B_j = \int_0^1 \hat\ell_j`, :math:`j = 1..d`, use the basis on the
        collocation points *only* (the Runge-Kutta :math:`b`): integrating the
        basis that includes :math:`\tau_0 = 0` would need :math:`L(x_{k,0})` too,
        and its weight is only zero for :math:`d \ge 2`.  ``B`` is returned with a
        leading 0 so that it is indexed like ``tau``.
        """
        tau = self.tau
        n = tau.size
        C = np.zeros((n, n))
        D = np.zeros(n)
        for r in range(n):
            basis = lagrange_basis(tau, r)
            C[r, :] = basis.deriv()(tau)
            D[r] = basis(1.0)
        B = np.zeros(n)
        for j in range(1, n):
            integral = lagrange_basis(tau[1:], j - 1).integ()
            B[j] = integral(1.0) - integral(0.0)
        return C, D, B


def lagrange_basis(tau: FloatArray, r: int) -> np.polynomial.Polynomial:
    """Lagrange polynomial that is 1 at ``tau[r]`` and 0 at the other nodes."""
    others = np.delete(tau, r)
    if others.size == 0:  # a single node: the constant 1
        return np.polynomial.Polynomial([1.0])
    poly = np.polynomial.Polynomial.fromroots(others)
    return poly / poly(tau[r])


@dataclass(frozen=True)
class MultipleShooting:
    r"""Multiple shooting: ``N`` equal intervals, each integrated by an explicit RK4.

    On interval ``k`` of length :math:`h = T/N` the state is integrated by ``substeps``
    classical Runge-Kutta steps of length :math:`\delta = h/m`,

    .. math:: k_1 = f(x), \; k_2 = f(x + \tfrac{\delta}{2} k_1), \;
              k_3 = f(x + \tfrac{\delta}{2} k_2), \; k_4 = f(x + \delta k_3), \qquad
              x \leftarrow x + \tfrac{\delta}{6}(k_1 + 2k_2 + 2k_3 + k_4),

    with the stage cost integrated alongside as a quadrature state, and the gap row is
    :math:`x_{k+1} = \Phi(x_k, u_k, p)`. RK4 is stable for :math:`|\lambda| \delta
    \lesssim 2.8` on the real axis: ``substeps`` must resolve the stiffest mode.

    Seen by the layout as one node per interval (``degree`` 1, :math:`\tau = [0, 1]`,
    whose last node is the next grid state): the result interpolates linearly between
    grid states.
    """

    N: int = 50
    substeps: int = 4
    integrator: Literal["rk4"] = "rk4"
    name: ClassVar[str] = "multiple_shooting"
    degree: ClassVar[int] = 1
    scheme: ClassVar[str] = "shooting"

    def __post_init__(self) -> None:
        if self.N < 1 or self.substeps < 1:
            raise ValueError("N and substeps must be >= 1")
        if self.integrator != "rk4":
            raise ValueError("integrator must be 'rk4'")

    @property
    def tau(self) -> FloatArray:
        """The two nodes ``[0, 1]`` of one interval."""
        return np.array([0.0, 1.0])


#: Transcriptions by name (``optimal.transcription``).
TRANSCRIPTIONS = {"collocation": Collocation, "multiple_shooting": MultipleShooting}
