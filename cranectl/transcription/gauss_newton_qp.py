r"""The QP of :mod:`.gauss_newton`: :mod:`.rti_qp`'s stage-structured Gauss-Newton QP with the
statement's ``initial`` rows at stage 0, and the values alone for the line search.

Rows, stage by stage: the gap :math:`\Phi_k(x_k, u_k) - x_{k+1}` (scaled by
:math:`s_x`), the path rows at :math:`(x_k, u_k)`, at stage 0 then the ``initial`` rows
:math:`h_0(x_0, p)`; at the final stage the state-only path rows and the terminal rows.
HPIPM's stage sizes (``ng``) say so (:func:`stage_sizes`).
"""

from __future__ import annotations

import inspect

import casadi as ca
import numpy as np

from ..compiled import compiled
from .layout import Layout
from .nlp import _path_bounds
from .result import Rows
from .rti_qp import LeastSquares, stage_function, terminal_bounds, terminal_function
from .rti_qp import stage_sizes as rti_stage_sizes
from .schemes import MultipleShooting
from .shooting import final_path_rows
from .statement import OCP, FloatArray


def stage_sizes(ocp: OCP, layout: Layout) -> dict[str, list[int]]:
    """HPIPM's stage sizes: stage 0 carries the ``initial`` rows after its path rows."""
    n_init = ocp.initial.numel_out(0) if ocp.initial is not None else 0
    return rti_stage_sizes(ocp, layout, first_rows=n_init)


def row_bounds(ocp: OCP, layout: Layout, sizes: dict) -> tuple[FloatArray, FloatArray, Rows]:
    """Bounds and labels of the QP's rows, stage by stage (gap, path, [initial]; final)."""
    nx, N = layout.nx, layout.N
    ng = ocp.path.numel_out(0) if ocp.path is not None else 0
    g_lb, g_ub = _path_bounds(ocp) if ng else (np.zeros(0), np.zeros(0))
    n_init = sizes["ng"][0] - ng
    lb, ub, group, index, interval, scale = [], [], [], [], [], []

    def add(lo, hi, name, idx, k, sc):
        lb.append(lo), ub.append(hi), group.append(np.full(lo.size, name, dtype=object))
        index.append(np.asarray(idx, dtype=int)), interval.append(np.full(lo.size, k))
        scale.append(sc)

    for k in range(N):
        add(np.zeros(nx), np.zeros(nx), "dynamics", np.arange(nx), k, layout.sx)
        add(g_lb, g_ub, "path", np.arange(ng), k, np.ones(ng))
        if k == 0 and n_init:
            z = np.zeros(n_init)
            add(z, z, "initial", np.arange(n_init), 0, np.ones(n_init))
    final = final_path_rows(ocp)
    add(g_lb[final] if ng else np.zeros(0), g_ub[final] if ng else np.zeros(0), "path",
        final, N - 1, np.ones(final.size))  # fmt: skip
    if ocp.terminal is not None:
        t_lb, t_ub = terminal_bounds(ocp)
        nt = ocp.terminal.numel_out(0)
        add(t_lb[-nt:], t_ub[-nt:], "terminal", np.arange(nt), N - 1, np.ones(nt))
    rows = Rows(
        np.concatenate(group).astype(str),
        np.concatenate(index).astype(int),
        np.concatenate(interval).astype(int),
        np.concatenate(scale).astype(float),
    )
    return np.concatenate(lb), np.concatenate(ub), rows


def initial_function(ocp: OCP, layout: Layout) -> ca.Function:
    """``(x_0, p) -> (h, C)``: the ``initial`` rows at the (scaled) first state."""
    x, p = ca.SX.sym("x", layout.nx), ca.SX.sym("p", layout.n_p)
    h = ocp.initial(x * ca.DM(layout.sx), p) if ocp.initial is not None else ca.SX(0, 1)
    return ca.Function(
        "sqp_initial", [x, p], [ca.densify(h), ca.densify(ca.jacobian(h, x))], ["x", "p"],
        ["h", "C"],
    )  # fmt: skip


def qp_functions(
    ocp: OCP, method: MultipleShooting, layout: Layout, lsq: LeastSquares, sizes: dict
) -> tuple[ca.Function, ca.Function]:
    r"""``(w̄, p) -> (H, q, A, a, cost)`` (the QP at ``w̄``) and ``(w, p) -> (cost, a)``.

    The QP is :func:`.rti_qp.qp_function`'s with the ``initial`` rows at stage 0 and the
    linear terminal term; the second Function is the values alone (for the line search).
    """
    # Long: the stage-by-stage assembly of the QP matrices reads best in one piece.
    nx, nu, N = layout.nx, layout.nu, layout.N
    ns = nx + nu
    stage = stage_function(ocp, method, layout, lsq)
    final = terminal_function(ocp, layout, lsq)
    init = initial_function(ocp, layout)
    w, p = ca.MX.sym("w", layout.n_w), ca.MX.sym("p", layout.n_p)
    Xs = ca.reshape(w[: ns * N], ns, N)
    xN = w[ns * N :]
    phi, AB, g, CD, H, q, cost = stage.map(N)(Xs[:nx, :], Xs[nx:, :], p)
    gN, CN, HN, qN, costN = final(xN, p)
    h0, C0 = init(Xs[:nx, 0], p)
    ng = stage.size1_out("g")
    gap = phi - ca.horzcat(Xs[:nx, 1:], xN)
    rows, values = [], []
    minus_i = -ca.MX.eye(nx)
    for k in range(N):
        left = ca.MX(nx + ng, ns * k)
        ab, cd = AB[:, k * ns : (k + 1) * ns], CD[:, k * ns : (k + 1) * ns]
        block = ca.vertcat(ca.horzcat(ab, minus_i), ca.horzcat(cd, ca.MX(ng, nx)))
        right = ca.MX(nx + ng, layout.n_w - ns * k - ns - nx)
        rows.append(ca.horzcat(left, block, right))
        values += [gap[:, k], g[:, k]]
        if k == 0 and h0.numel():
            rows.append(ca.horzcat(C0, ca.MX(h0.numel(), layout.n_w - nx)))
            values.append(h0)
    if gN.numel():
        rows.append(ca.horzcat(ca.MX(gN.numel(), ns * N), CN))
        values.append(gN)
    A = ca.vertcat(*rows)
    Hs = ca.diagcat(*[H[:, k * ns : (k + 1) * ns] for k in range(N)], HN)
    a = ca.vertcat(*values)
    total = ca.sum2(cost) + costN
    assert A.size1() == sum(nx + n for n in sizes["ng"][:-1]) + sizes["ng"][-1]
    qp = ca.Function("sqp_qp", [w, p], [Hs, ca.vertcat(ca.vec(q), qN), A, a, total],
                     ["w", "p"], ["H", "q", "A", "a", "cost"])  # fmt: skip
    values_fun = _values_function(stage, final, init, layout, sizes)
    return qp, values_fun


def _values_function(stage, final, init, layout: Layout, sizes: dict) -> ca.Function:
    """``(w, p) -> (cost, a)`` without derivatives (the line search's merit)."""
    nx, nu, N = layout.nx, layout.nu, layout.N
    ns = nx + nu
    xs, us, ps = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", layout.n_p)
    out = stage(xs, us, ps)
    stage_v = ca.Function("sqp_stage_values", [xs, us, ps], [out[0], out[2], out[6]])
    out = final(xs, ps)
    final_v = ca.Function("sqp_final_values", [xs, ps], [out[0], out[4]])
    out = init(xs, ps)
    init_v = ca.Function("sqp_initial_values", [xs, ps], [out[0]])
    w, p = ca.MX.sym("w", layout.n_w), ca.MX.sym("p", layout.n_p)
    Xs = ca.reshape(w[: ns * N], ns, N)
    xN = w[ns * N :]
    phi, g, cost = stage_v.map(N)(Xs[:nx, :], Xs[nx:, :], p)
    gN, costN = final_v(xN, p)
    h0 = init_v(Xs[:nx, 0], p)
    gap = phi - ca.horzcat(Xs[:nx, 1:], xN)
    values = []
    for k in range(N):
        values += [gap[:, k], g[:, k]]
        if k == 0:
            values.append(h0)
    values.append(gN)
    return ca.Function("sqp_values", [w, p], [ca.sum2(cost) + costN, ca.vertcat(*values)],
                       ["w", "p"], ["cost", "a"])  # fmt: skip


def qp_and_values(ocp, method, layout, lsq, sizes, compile: bool):
    """:func:`qp_functions`, compiled through the disk cache with ``compile``."""
    funs = qp_functions(ocp, method, layout, lsq, sizes)
    if not compile:
        return funs, None
    recipes = [stage_function, terminal_function, initial_function, qp_functions,
               _values_function, qp_and_values]  # fmt: skip
    key = "".join(f.serialize() for f in funs) + "".join(inspect.getsource(r) for r in recipes)
    out, hit = compiled("sqp", key, lambda: list(funs), ["sqp_qp", "sqp_values"])
    return tuple(out), hit
