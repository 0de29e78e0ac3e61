r"""Wind on the load as a generalised force, by virtual work through the load's position.

In the cylindrical coordinates of the kinetic energy (load radius ``x``, slew angle ``ψ``,
depth ``y = u cos ν``) the load is at

.. math:: \mathbf r(q) = (x\cos\psi,\; x\sin\psi,\; -y(q)),

and a force ``F = F_r e_r + F_t e_t`` (radial and tangential at the load) does the work
``δW = F·J(q) δq`` with ``J = ∂r/∂q``, so the generalised force is :math:`Q_w = J^\top F`
(here ``Q_ψ = x F_t``, ``Q_x = F_r``). A disturbance torque ``M_d`` on the column (an
estimator's offset state; zero in a plant unless a test sets it) adds ``Q_φ = M_d``. With
the model's mass-matrix form ``M q̈ = rhs`` the disturbed dynamics are

.. math:: M(q)\,\ddot q = \mathrm{rhs}(x, f_s, p) + J^\top(q) F + e_\varphi M_d .
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca

from . import energies

#: The disturbance vector ``d``: wind on the load (radial, tangential) [N] and a column
#: torque [N m].
DISTURBANCES = ("F_r", "F_t", "M_d")


def generalised_force(q, ps: Mapping, d):
    r"""``Q = Jᵀ(q) F + e_φ M_d`` (see the module docstring), a CasADi expression.

    ``q`` the six coordinates, ``ps`` the model parameters by name, ``d`` the disturbance
    vector (:data:`DISTURBANCES` order).
    """
    _, _, _, psi, x_load, _ = ca.vertsplit(q)
    F_r, F_t, M_d = ca.vertsplit(d)
    position = ca.vertcat(
        x_load * ca.cos(psi), x_load * ca.sin(psi), -energies.vertical_coordinate(q, ps)
    )
    e_r = ca.vertcat(ca.cos(psi), ca.sin(psi), 0)
    e_t = ca.vertcat(-ca.sin(psi), ca.cos(psi), 0)
    F = F_r * e_r + F_t * e_t
    Q = ca.mtimes(ca.jacobian(position, q).T, F)
    return Q + ca.vertcat(0, 0, M_d, 0, 0, 0)
