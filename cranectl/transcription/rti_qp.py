r"""The Gauss-Newton QP of a multiple-shooting NLP, in the stage structure of an OCP QP.

With the least-squares cost :math:`L = \tfrac12\|r(x, u, p)\|^2` and
:math:`\Phi = \tfrac12\|r_f(x_N, p)\|^2` (:class:`LeastSquares`), the cost of interval
``k`` integrated by the shooting's RK4 steps is itself a sum of squares,

.. math::
    q_k = \sum_{s=1}^{m} \frac{\delta}{6} \sum_{i=1}^{4} c_i\, \tfrac12 \|r(\xi_{s,i}, u_k, p)\|^2
        = \tfrac12 \|R_k(x_k, u_k, p)\|^2,
    \qquad R_k = \Big[\sqrt{\delta c_i / 6}\; r(\xi_{s,i}, u_k, p)\Big]_{s,i},

with :math:`c = (1, 2, 2, 1)` and :math:`\xi_{s,i}` the RK4 stage states, so the
Gauss-Newton Hessian :math:`H_k = J_k^\top J_k` (:math:`J_k = \partial R_k/\partial z_k`) and
the exact gradient :math:`J_k^\top R_k` are formed per stage. The QP in the step
:math:`\Delta w` around a point :math:`\bar w` (stage order
:math:`w = [x_0, u_0, x_1, u_1, \dots, x_N]`, scaled as in :class:`~.layout.Layout`) is

.. math::
    \min_{\Delta w}\ \sum_{k=0}^{N} \tfrac12 \Delta z_k^\top H_k \Delta z_k + q_k^\top \Delta z_k
    \quad\text{s.t.}\quad
    A_k \Delta x_k + B_k \Delta u_k - \Delta x_{k+1} = \bar x_{k+1} - \Phi_k(\bar x_k, \bar u_k),

    g_{lb} - \bar g_k \le C_k \Delta x_k + D_k \Delta u_k \le g_{ub} - \bar g_k,\qquad
    w_{lb} - \bar w \le \Delta w \le w_{ub} - \bar w,

rows ordered stage by stage (gap rows, then the path rows; at stage ``N`` the state-only
path rows and the terminal rows), the form structure-exploiting solvers (HPIPM) take.

The Hessian is the cost's alone: the curvature of the dynamics and of the constraints
(:math:`\sum \lambda_i \nabla^2 c_i`) is left out. That keeps :math:`H` positive
semi-definite by construction (the QP stays convex wherever it is linearised, which an
interior-point QP solver needs), needs only first derivatives (cheap to compile and to
evaluate), and errs by :math:`\sum_j R_j \nabla^2 R_j` plus the constraint curvature, small
where the residuals are small: the SQP then converges linearly, at a rate set by that error.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..compiled import compiled
from .interval import state_derivative
from .layout import Layout
from .nlp import _path_bounds
from .schemes import MultipleShooting
from .shooting import final_path_rows
from .statement import OCP, as_vector, takes_xdot

#: RK4's quadrature weights over one step, in units of the step.
_RK4_WEIGHTS = (1 / 6, 2 / 6, 2 / 6, 1 / 6)


@dataclass(frozen=True, eq=False)
class LeastSquares:
    r"""The costs in Gauss-Newton form: :math:`L = \tfrac12\|r(x, u, p)\|^2`,
    :math:`\Phi = \tfrac12\|r_f(x, p)\|^2 + \ell_f(x, p)` with :math:`\ell_f` linear in
    :math:`x` (e.g. the weight of a min-max's peak state): its Hessian is zero, so the
    Gauss-Newton Hessian neglects nothing of it, and its gradient enters the QP exactly.

    Parameters
    ----------
    stage
        ``r(x, u, p) -> vector``; ``None`` for no stage cost.
    terminal
        ``r_f(x, p) -> vector``; ``None`` for no squares in the terminal cost.
    terminal_linear
        ``ℓ_f(x, p) -> scalar``, affine in ``x`` (checked); ``None`` for none.
    """

    stage: ca.Function | None = None
    terminal: ca.Function | None = None
    terminal_linear: ca.Function | None = None


def half_squares(residual: ca.Function, name: str) -> ca.Function:
    r"""The cost :math:`\tfrac12\|r\|^2` of a residual Function, with its inputs (for the OCP)."""
    sym = ca.SX if residual.is_a("SXFunction") else ca.MX
    args = [sym.sym(f"a{i}", residual.sparsity_in(i)) for i in range(residual.n_in())]
    return ca.Function(name, args, [0.5 * ca.sumsqr(residual(*args))])


def check_statement(
    ocp: OCP,
    method: MultipleShooting,
    lsq: LeastSquares,
    *,
    initial_rows: bool = False,
    who: str = "the real-time iteration",
) -> None:
    """Refuse what the stage-structured QP cannot hold, by name; check the residuals.

    ``initial_rows``: the solver puts ``initial`` rows at stage 0 (the SQP of
    :mod:`.gauss_newton`); the real-time iteration fixes the initial state in its feedback.
    """
    if method.name != "multiple_shooting":
        raise ValueError(f"{who} needs the multiple_shooting transcription")
    refused = {
        "free final time": ocp.free_time,
        "control_rate (couples neighbouring stages: make the control a state)": (
            ocp.control_rate is not None
        ),
        "initial (the initial state is fixed by the feedback)": (
            ocp.initial is not None and not initial_rows
        ),
    }
    for what, present in refused.items():
        if present:
            raise ValueError(f"{who} cannot take {what}")
    if ocp.terminal is not None:
        inputs = [1, 3] if takes_xdot(ocp.terminal) else [1]
        if any(ocp.terminal.jac_sparsity(0, i).nnz() for i in inputs):
            raise ValueError(f"{who} needs terminal rows of the state alone")
    if lsq.terminal_linear is not None:
        lin = lsq.terminal_linear
        x, p = ca.SX.sym("x", ocp.nx), ca.SX.sym("p", ocp.n_p)
        if lin.numel_out(0) != 1 or ca.hessian(lin(x, p), x)[0].nnz():
            raise ValueError("terminal_linear must be a scalar affine in the state")
    rng = np.random.default_rng(0)
    pairs = [
        ("stage_cost", ocp.stage_cost, lsq.stage, None),
        ("terminal_cost", ocp.terminal_cost, lsq.terminal, lsq.terminal_linear),
    ]
    for name, cost, residual, linear in pairs:
        if (cost is None) != (residual is None and linear is None):
            raise ValueError(f"{name} needs its least-squares residual (and only with one)")
        if cost is None:
            continue
        # The cost's own inputs; the terminal residual takes (x, p), the cost (x, p, T) too.
        for _ in range(3):
            args = [rng.standard_normal(cost.sparsity_in(i).shape) for i in range(cost.n_in())]
            value = float(cost(*args))
            ref = 0.0
            if residual is not None:
                ref += 0.5 * float(ca.sumsqr(residual(*args[: residual.n_in()])))
            if linear is not None:
                ref += float(linear(*args[: linear.n_in()]))
            if abs(value - ref) > 1e-8 * (1.0 + abs(value)):
                raise ValueError(f"{name} is not half the sum of squares of its residual")


def stage_function(ocp: OCP, method: MultipleShooting, layout: Layout, lsq: LeastSquares):
    """``(x_k, u_k, p) -> (phi, AB, g, CD, H, q, cost)`` of one interval (scaled, SX)."""
    nx, nu = layout.nx, layout.nu
    x, u, p = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", layout.n_p)
    sx, su = ca.DM(layout.sx), ca.DM(layout.su)
    x0, uu = x * sx, u * su
    f = state_derivative(ocp)
    h = layout.T_range[0] / layout.N
    delta = h / method.substeps
    xi, residuals = x0, []
    for _ in range(method.substeps):
        k1 = f(xi, uu, p)
        k2 = f(xi + delta / 2 * k1, uu, p)
        k3 = f(xi + delta / 2 * k2, uu, p)
        k4 = f(xi + delta * k3, uu, p)
        if lsq.stage is not None:
            stages = (xi, xi + delta / 2 * k1, xi + delta / 2 * k2, xi + delta * k3)
            for c, s in zip(_RK4_WEIGHTS, stages, strict=True):
                residuals.append(np.sqrt(c * delta) * lsq.stage(s, uu, p))
        xi = xi + delta / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    z = ca.vertcat(x, u)
    phi = xi / sx
    if ocp.path is not None:
        extra = [f(x0, uu, p)] if takes_xdot(ocp.path) else []
        g = ocp.path(x0, uu, p, *extra)
    else:
        g = ca.SX(0, 1)
    R = ca.vertcat(*residuals) if residuals else ca.SX(0, 1)
    J = ca.jacobian(R, z)
    outs = [phi, ca.jacobian(phi, z), g, ca.jacobian(g, z), ca.mtimes(J.T, J), ca.mtimes(J.T, R)]
    outs.append(0.5 * ca.sumsqr(R))
    names = ["phi", "AB", "g", "CD", "H", "q", "cost"]
    return ca.Function(
        "rti_stage", [x, u, p], [ca.densify(o) for o in outs], ["x", "u", "p"], names
    )


def terminal_function(ocp: OCP, layout: Layout, lsq: LeastSquares):
    """``(x_N, p) -> (g, C, H, q, cost)`` of the final stage (scaled, SX)."""
    nx = layout.nx
    x, p = ca.SX.sym("x", nx), ca.SX.sym("p", layout.n_p)
    xf = x * ca.DM(layout.sx)
    u_any = ca.SX.zeros(layout.nu)  # the rows below depend on the state alone
    rows = []
    if ocp.path is not None and final_path_rows(ocp).size:
        extra = [ca.SX.zeros(nx)] if takes_xdot(ocp.path) else []
        rows.append(ocp.path(xf, u_any, p, *extra)[final_path_rows(ocp).tolist()])
    if ocp.terminal is not None:
        extra = [ca.SX.zeros(nx)] if takes_xdot(ocp.terminal) else []
        rows.append(ocp.terminal(xf, u_any, p, *extra))
    g = ca.vertcat(ca.SX(0, 1), *rows)
    R = lsq.terminal(xf, p) if lsq.terminal is not None else ca.SX(0, 1)
    J = ca.jacobian(R, x)
    lin = lsq.terminal_linear(xf, p) if lsq.terminal_linear is not None else ca.SX(0)
    q = ca.mtimes(J.T, R) + ca.jacobian(lin, x).T  # the linear term: gradient, no curvature
    outs = [g, ca.jacobian(g, x), ca.mtimes(J.T, J), q, 0.5 * ca.sumsqr(R) + lin]
    names = ["g", "C", "H", "q", "cost"]
    return ca.Function("rti_terminal", [x, p], [ca.densify(o) for o in outs], ["x", "p"], names)


def terminal_bounds(ocp: OCP) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the final stage's rows (state-only path rows, then terminal rows)."""
    lb, ub = [np.zeros(0)], [np.zeros(0)]
    if ocp.path is not None and final_path_rows(ocp).size:
        g_lb, g_ub = _path_bounds(ocp)
        lb.append(g_lb[final_path_rows(ocp)])
        ub.append(g_ub[final_path_rows(ocp)])
    if ocp.terminal is not None:
        nf = ocp.terminal.numel_out(0)
        lb.append(_vector(ocp.terminal_lb, nf, 0.0))
        ub.append(_vector(ocp.terminal_ub, nf, 0.0))
    return np.concatenate(lb), np.concatenate(ub)


def _vector(value, n: int, default: float) -> np.ndarray:
    return as_vector(value, n, default, "terminal bounds")


def qp_function(
    ocp: OCP, method: MultipleShooting, layout: Layout, lsq: LeastSquares
) -> ca.Function:
    r"""``(w̄, p) -> (H, q, A, a, cost)``: the QP of the module docstring at ``w̄``.

    ``A`` and ``H`` are sparse with the OCP structure; ``a`` holds the rows' values at
    ``w̄`` in the order of ``A``'s rows (gap :math:`\Phi_k - \bar x_{k+1}`, then
    :math:`\bar g_k`), so the row bounds are ``lb - a``, ``ub - a``.
    """
    # Long: the stage-by-stage assembly of the QP matrices reads best in one piece.
    nx, nu, N = layout.nx, layout.nu, layout.N
    stage = stage_function(ocp, method, layout, lsq)
    final = terminal_function(ocp, layout, lsq)
    w, p = ca.MX.sym("w", layout.n_w), ca.MX.sym("p", layout.n_p)
    ns = nx + nu
    Xs = ca.reshape(w[: ns * N], ns, N)
    xN = w[ns * N :]
    phi, AB, g, CD, H, q, cost = stage.map(N)(Xs[:nx, :], Xs[nx:, :], p)
    gN, CN, HN, qN, costN = final(xN, p)
    ng = stage.size1_out("g")
    x_next = ca.horzcat(Xs[:nx, 1:], xN)
    gap = phi - x_next
    rows, values = [], []
    minus_i = -ca.MX.eye(nx)
    for k in range(N):
        left = ca.MX(nx + ng, ns * k)
        ab = AB[:, k * ns : (k + 1) * ns]
        cd = CD[:, k * ns : (k + 1) * ns]
        block = ca.vertcat(ca.horzcat(ab, minus_i), ca.horzcat(cd, ca.MX(ng, nx)))
        right = ca.MX(nx + ng, layout.n_w - ns * k - ns - nx)
        rows.append(ca.horzcat(left, block, right))
        values += [gap[:, k], g[:, k]]
    if gN.numel():
        rows.append(ca.horzcat(ca.MX(gN.numel(), ns * N), CN))
        values.append(gN)
    A = ca.vertcat(*rows)
    Hs = ca.diagcat(*[H[:, k * ns : (k + 1) * ns] for k in range(N)], HN)
    qv = ca.vertcat(ca.vec(q), qN)
    total = ca.sum2(cost) + costN
    return ca.Function(
        "rti_qp", [w, p], [Hs, qv, A, ca.vertcat(*values), total],
        ["w", "p"], ["H", "q", "A", "a", "cost"],
    )  # fmt: skip


def compiled_qp_function(
    ocp: OCP, method: MultipleShooting, layout: Layout, lsq: LeastSquares, compile: bool
) -> tuple[ca.Function, bool | None]:
    """:func:`qp_function`, compiled through the disk cache (:mod:`cranectl.compiled`)."""
    fun = qp_function(ocp, method, layout, lsq)
    if not compile:
        return fun, None
    recipes = [stage_function, terminal_function, qp_function, compiled_qp_function]
    key = fun.serialize() + "".join(inspect.getsource(r) for r in recipes)
    (out,), hit = compiled("rti", key, lambda: [fun], ["rti_qp"])
    return out, hit


def stage_sizes(ocp: OCP, layout: Layout, first_rows: int = 0) -> dict[str, list[int]]:
    """``N``, ``nx``, ``nu``, ``ng`` per stage, as HPIPM's structure options.

    ``first_rows`` more rows at stage 0 (the SQP's ``initial`` rows after its path rows).
    """
    N = layout.N
    ng = ocp.path.numel_out(0) if ocp.path is not None else 0
    ng_N = terminal_bounds(ocp)[0].size
    return {
        "N": N,
        "nx": [layout.nx] * (N + 1),
        "nu": [layout.nu] * N + [0],
        "ng": [ng + first_rows] + [ng] * (N - 1) + [ng_N],
    }
