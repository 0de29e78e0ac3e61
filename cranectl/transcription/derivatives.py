"""Exact derivatives of the NLP, assembled interval by interval.

CasADi differentiates the mapped MX graph by directional derivatives of the whole
interval Function: each of the ~nz Jacobian (and Hessian) colours re-runs it numerically,
multiplying by zeros wherever a seed does not reach, and differentiating with respect to
the parameters as well. Here the derivatives of one interval with respect to its own
variables ``z_k`` are formed symbolically (SX drops the structural zeros), mapped over the
intervals and scattered into the NLP's sparse matrices by constant index arrays. The few
rows and cost terms that are not per interval are differentiated by CasADi directly.
Same values as CasADi's own derivatives, to round-off.
"""

from __future__ import annotations

import inspect

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..compiled import compiled
from .layout import Layout
from .nlp import NLP


def interval_functions(
    interval: ca.Function, compile: bool, hessian: bool = True
) -> tuple[list[ca.Function], bool | None]:
    """The interval Function and its derivatives (:func:`interval_derivatives`).

    Compiled (from the disk cache, :mod:`cranectl.compiled`) with ``compile``: then the
    NLP's cost and rows, not only its derivatives, are evaluated by compiled code. Returns
    the four Functions (three without ``hessian``: for a solver that approximates it) and
    whether they came from the cache (``None`` uncompiled).
    """
    names = ["interval", "interval_grad", "interval_jac", "interval_hess"][: 4 if hessian else 3]

    def build() -> list[ca.Function]:
        return [interval, *interval_derivatives(interval, hessian)]  # named "interval"

    if not compile:
        return build(), None
    # The code is determined by the interval Function and the recipes below.
    recipes = [interval_derivatives, interval_functions]
    key = interval.serialize() + "".join(inspect.getsource(r) for r in recipes) + str(names)

    return compiled("collocation", key, build, names)


def structured_derivatives(
    nlp: NLP,
    layout: Layout,
    functions: list[ca.Function],
    map_options: tuple = (),
    function_options: dict | None = None,
) -> dict[str, ca.Function]:
    """``grad_f``, ``jac_g`` and ``hess_lag`` for nlpsol (see the module docstring); no
    ``hess_lag`` when ``functions`` holds no interval Hessian (a limited-memory solver)."""
    interval, grad_fun, jac_fun, hess_fun = (*functions, None)[:4]
    w, p = nlp.w, nlp.p
    N, n_w, n_g = layout.N, layout.n_w, nlp.n_g
    zi = layout.interval_indices()  # (nz, N)
    n_rows = interval.numel_out(0)
    n_local = nlp.interval_rows.size
    # NLP row of interval row r of interval k (the interval rows come first in g).
    row_of = np.empty(n_rows * N, dtype=int)
    row_of[nlp.interval_rows] = np.arange(n_local)
    row_of = row_of.reshape(n_rows, N, order="F")

    Z = ca.reshape(w[zi.ravel(order="F").tolist()], *zi.shape)
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", n_g)
    # Everything below is in the block order of the rows; g = g_blocks[g_order].
    identity, lam_blocks = _in_block_order(nlp, lam_g)
    Lam = ca.reshape(lam_blocks[row_of.ravel(order="F").tolist()], n_rows, N)
    k_of = np.arange(N)[None, :]

    def triplets(fun: ca.Function) -> tuple[NDArray[np.int_], NDArray[np.int_]]:
        """Local (row, col) of every nonzero of fun's output, for all intervals."""
        r, c = (np.asarray(v, dtype=int) for v in fun.sparsity_out(0).get_triplet())
        return np.tile(r[:, None], (1, N)), np.tile(c[:, None], (1, N))

    r, _ = triplets(grad_fun)
    grad = _assemble(grad_fun.map(N, *map_options)(Z, p), zi[r, k_of], 0 * r, (n_w, 1))
    grad += ca.gradient(nlp.rest_f, w)

    r, c = triplets(jac_fun)
    jac = _assemble(
        jac_fun.map(N, *map_options)(Z, p), row_of[r, k_of], zi[c, k_of], (n_local, n_w)
    )
    jac = ca.vertcat(jac, ca.jacobian(nlp.rest_g, w))
    if not identity:
        jac = jac[nlp.g_order.tolist(), :]

    opts = function_options or {}
    f, g = nlp.f, nlp.g
    out = {
        "grad_f": ca.Function("nlp_grad_f", [w, p], [f, grad], ["x", "p"], ["f", "grad_f_x"], opts),
        "jac_g": ca.Function("nlp_jac_g", [w, p], [g, jac], ["x", "p"], ["g", "jac_g_x"], opts),
    }
    if hess_fun is None:  # the solver approximates the Hessian (limited-memory)
        return out
    r, c = triplets(hess_fun)
    rows, cols = zi[r, k_of], zi[c, k_of]
    hess = _assemble(
        hess_fun.map(N, *map_options)(Z, p, lam_f, Lam), rows, cols, (n_w, n_w), rows <= cols
    )
    rest_lagrangian = lam_f * nlp.rest_f + ca.dot(lam_blocks[n_local:], nlp.rest_g)
    hess += ca.triu(ca.hessian(rest_lagrangian, w)[0])
    names = (["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    out["hess_lag"] = ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [hess], *names, opts)
    return out


def _in_block_order(nlp: NLP, lam_g: ca.MX) -> tuple[bool, ca.MX]:
    """Whether ``g`` is in block order, and ``lam_g`` in the block order of the rows."""
    n_g = nlp.n_g
    if np.array_equal(nlp.g_order, np.arange(n_g)):
        return True, lam_g
    position = np.empty(n_g, dtype=int)
    position[nlp.g_order] = np.arange(n_g)
    return False, lam_g[position.tolist()]


def interval_derivatives(local: ca.Function, hessian: bool = True) -> list[ca.Function]:
    r"""Gradient of the quadrature, Jacobian of the rows and Hessian of the Lagrangian.

    For one interval ``(z, p) -> (rows, quad)``:
    :math:`\nabla_z q`, :math:`\partial r / \partial z` and (with ``hessian``)
    :math:`\nabla_z^2 (\lambda_f q + \lambda^\top r)`, formed symbolically.
    """
    sym = ca.SX if local.is_a("SXFunction") else ca.MX
    z, p = sym.sym("z", local.numel_in(0)), sym.sym("p", local.numel_in(1))
    lam_f, lam = sym.sym("lam_f"), sym.sym("lam", local.numel_out(0))
    rows, quad = local(z, p)
    out = [
        ca.Function("interval_grad", [z, p], [ca.gradient(quad, z)]),
        ca.Function("interval_jac", [z, p], [ca.jacobian(rows, z)]),
    ]
    if hessian:
        hess = ca.hessian(lam_f * quad + ca.dot(lam, rows), z)[0]
        out.append(ca.Function("interval_hess", [z, p, lam_f, lam], [hess]))
    return out


def _assemble(
    values: ca.MX,
    rows: NDArray[np.int_],
    cols: NDArray[np.int_],
    shape: tuple[int, int],
    keep: NDArray[np.bool_] | None = None,
) -> ca.MX:
    """Sparse matrix with nonzero ``i`` of ``values`` at ``(rows[i], cols[i])``.

    ``rows`` and ``cols`` are in the nonzero order of ``values`` (column-major, as
    from ``sparsity.get_triplet()``); entries with ``keep`` false are dropped and
    entries at the same position are summed.
    """
    rows, cols = np.asarray(rows).ravel(order="F"), np.asarray(cols).ravel(order="F")
    source = np.arange(rows.size)
    if keep is not None:
        keep = np.asarray(keep).ravel(order="F")
        rows, cols, source = rows[keep], cols[keep], source[keep]
    nrow, ncol = shape
    key = cols.astype(np.int64) * nrow + rows  # column-major position
    unique, target = np.unique(key, return_inverse=True)
    nz = values.nz[source.tolist()]
    if unique.size == key.size:  # a permutation
        order = np.empty_like(target)
        order[target] = np.arange(target.size)
        nz = nz[order.tolist()]
    else:  # sum the duplicates with a constant 0/1 matrix
        sum_sp = ca.Sparsity.triplet(unique.size, key.size, target.tolist(), list(range(key.size)))
        nz = ca.mtimes(ca.DM(sum_sp, 1.0), nz)
    u_rows, u_cols = (unique % nrow).astype(int), (unique // nrow).astype(int)
    colind = np.concatenate([[0], np.cumsum(np.bincount(u_cols, minlength=ncol))])
    return ca.MX(ca.Sparsity(nrow, ncol, colind.tolist(), u_rows.tolist()), nz)
