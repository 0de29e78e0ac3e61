r"""One multiple-shooting interval as a CasADi Function: ``(z_k, p) -> (rows, quadrature)``.

With ``z_k = [x_k, u_k, x_{k+1}, (T)]`` (:meth:`~.layout.Layout.interval_indices`, no
collocation states) the rows are the gap :math:`x_{k+1} - \Phi(x_k, u_k, p)` (scaled by
:math:`s_x`), then the path rows at the interval start :math:`g(x_k, u_k, p, f(x_k, u_k,
p))`; the quadrature is the stage cost integrated by the same Runge-Kutta steps
(:class:`~.schemes.MultipleShooting`). The state-only path rows are enforced at the final
grid state too (:func:`final_path_rows`); rows that see the control or the state
derivative only at the interval starts, where the control is known.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .interval import state_derivative, with_sx_or_mx
from .layout import Layout
from .schemes import MultipleShooting
from .statement import OCP, takes_xdot


def shooting_interval_function(ocp: OCP, method: MultipleShooting, layout: Layout) -> ca.Function:
    """One interval: ``(z_k, p) -> (rows, quad)`` (see the module docstring)."""
    return with_sx_or_mx(lambda sym: _shooting_with(sym, ocp, method, layout))


def rk4_step(ocp: OCP, sym: type) -> ca.Function:
    r"""One RK4 step of the state and the stage-cost quadrature: ``(x, u, p, δ) -> (x⁺, q)``."""
    xdot = state_derivative(ocp)
    x, u, p = sym.sym("x", ocp.nx), sym.sym("u", ocp.nu), sym.sym("p", ocp.n_p)
    delta = sym.sym("delta")

    def rhs(xs):
        cost = ocp.stage_cost(xs, u, p) if ocp.stage_cost is not None else sym(0)
        return xdot(xs, u, p), cost

    k1, l1 = rhs(x)
    k2, l2 = rhs(x + delta / 2 * k1)
    k3, l3 = rhs(x + delta / 2 * k2)
    k4, l4 = rhs(x + delta * k3)
    x_next = x + delta / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    q = delta / 6 * (l1 + 2 * l2 + 2 * l3 + l4)
    return ca.Function("rk4_step", [x, u, p, delta], [x_next, q])


def _shooting_with(sym: type, ocp: OCP, method: MultipleShooting, layout: Layout) -> ca.Function:
    split = layout.interval_split()
    z = sym.sym("z", int(split[-1]))
    p = sym.sym("p", layout.n_p)
    xk, _, uk, x_next, t_var = ca.vertsplit(z, split.tolist())
    h = t_var * layout.T_scale / layout.N if layout.free_time else sym(layout.T_range[0] / layout.N)
    sx = ca.DM(layout.sx)
    x0, u = xk * sx, uk * ca.DM(layout.su)
    step = rk4_step(ocp, sym)
    x, quad = x0, sym(0)
    delta = h / method.substeps
    for _ in range(method.substeps):
        x, q = step(x, u, p, delta)
        quad += q
    parts = [x_next - x / sx]
    if ocp.path is not None:
        extra = [state_derivative(ocp)(x0, u, p)] if takes_xdot(ocp.path) else []
        parts.append(ocp.path(x0, u, p, *extra))
    rows, quad = ca.vertcat(*parts), quad
    if sym is ca.SX:  # the path rows' f(x_k) is the first RK4 stage's: evaluate it once
        rows, quad = ca.vertsplit(
            ca.cse(ca.vertcat(rows, quad)), [0, rows.numel(), rows.numel() + 1]
        )
    return ca.Function("interval", [z, p], [rows, quad], ["z", "p"], ["rows", "quad"])


def final_path_rows(ocp: OCP) -> NDArray[np.int_]:
    """Path rows that depend on the state alone, enforced at the final grid state too."""
    if ocp.path is None:
        return np.zeros(0, dtype=int)
    rows = np.arange(ocp.path.numel_out(0))
    inputs = [1, 3] if takes_xdot(ocp.path) else [1]
    seen = {int(r) for i in inputs for r in ocp.path.jac_sparsity(0, i).get_triplet()[0]}
    return rows[~np.isin(rows, sorted(seen))]


#: RK4's stability limit on the negative real axis, :math:`|\lambda\delta| \le 2.785`.
RK4_REAL_LIMIT = 2.785


def rk4_step_ratio(ocp: OCP, x: np.ndarray, u: np.ndarray, p: np.ndarray, delta: float) -> float:
    r""":math:`\max_i |\lambda_i| \, \delta` of :math:`\partial f/\partial x` at ``(x, u, p)``.

    RK4 steps of length :math:`\delta` are unstable for a decaying mode beyond
    :data:`RK4_REAL_LIMIT`, however accurately the slow modes are resolved.
    """
    sym = ca.SX if ocp.dynamics.is_a("SXFunction") else ca.MX
    xs, us, ps = sym.sym("x", ocp.nx), sym.sym("u", ocp.nu), sym.sym("p", ocp.n_p)
    jac = ca.Function("A", [xs, us, ps], [ca.jacobian(state_derivative(ocp)(xs, us, ps), xs)])
    A = np.array(jac(x, u, p), dtype=float)
    return float(np.max(np.abs(np.linalg.eigvals(A)))) * delta
