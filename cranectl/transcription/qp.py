r"""QP solvers for the real-time iteration, chosen by name (:data:`QP_SOLVERS`).

Each solves the convex QP

.. math::
    \min_{\Delta w}\ \tfrac12 \Delta w^\top H \Delta w + q^\top \Delta w
    \quad\text{s.t.}\quad a_{lb} \le A \Delta w \le a_{ub},\quad
    x_{lb} \le \Delta w \le x_{ub},

with fixed sparsity of ``H`` (block diagonal) and ``A`` (the OCP's stage structure, see
:mod:`.rti_qp`), and returns the step and the multipliers in CasADi's convention (the
Lagrangian :math:`\tfrac12 \Delta w^\top H \Delta w + q^\top \Delta w + \lambda_a^\top A
\Delta w + \lambda_x^\top \Delta w`: positive where an upper bound is active).

* ``hpipm``: CasADi's ``conic`` plugin of HPIPM, a Riccati-recursion interior point on the
  stage structure (its sizes passed, not detected); residual tolerances 1e-8 (1e-10 made
  each QP an order of magnitude slower with the same SQP iterates), ``robust`` mode
  (``speed`` broke the SQP's convergence in a trial), printing off.
* ``piqp``: PIQP (proximal interior point) on the sparse KKT system, from the package
  index; a different algorithm on the same QP, for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

#: HPIPM options (see the module docstring); ``warm_start`` 2 takes primal and dual guesses.
HPIPM_RTI_OPTIONS: dict[str, Any] = {
    "mode": "robust",
    "iter_max": 100,
    "warm_start": 0,
    **dict.fromkeys(("res_g_max", "res_b_max", "res_d_max", "res_m_max"), 1e-8),
}


#: What HPIPM takes for an infinite bound (scaled units: the transcription scales every
#: variable and row to O(1)). CasADi's default, 1e8, kept the complementarity residual
#: above 1e-8 for 100 iterations on the container crane's first QP (N = 5); 1e4: 8.
HPIPM_INF = 1e4


@dataclass(frozen=True)
class QPSolution:
    """A QP's step ``dw``, multipliers ``lam_a``, ``lam_x``, and how the solver ended."""

    dw: np.ndarray
    lam_a: np.ndarray
    lam_x: np.ndarray
    success: bool
    status: str
    iterations: int


class HpipmQP:
    """HPIPM through CasADi's ``conic`` (see the module docstring)."""

    name = "hpipm"

    def __init__(self, H: ca.Sparsity, A: ca.Sparsity, sizes: dict, options: dict | None):
        hpipm = {**HPIPM_RTI_OPTIONS, **(options or {})}
        opts = {**sizes, "inf": HPIPM_INF, "hpipm": hpipm, "print_time": False}
        opts["error_on_fail"] = False
        self._solver = ca.conic("rti_qp", "hpipm", {"h": H, "a": A}, opts)

    def solve(self, H, q, A, lba, uba, lbx, ubx, lam_a0, lam_x0) -> QPSolution:
        sol = self._solver(
            h=H, g=q, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx, lam_a0=lam_a0, lam_x0=lam_x0
        )
        stats = self._solver.stats()
        return QPSolution(
            np.asarray(sol["x"]).ravel(),
            np.asarray(sol["lam_a"]).ravel(),
            np.asarray(sol["lam_x"]).ravel(),
            bool(stats.get("success", False)),
            str(stats.get("return_status", "unknown")),
            int(stats.get("iter_count", -1)),
        )


class PiqpQP:
    """PIQP's sparse solver; the equality rows (``lba == uba``) as ``A x = b``."""

    name = "piqp"

    def __init__(self, H: ca.Sparsity, A: ca.Sparsity, sizes: dict, options: dict | None):
        import piqp  # an optional comparison; imported only when chosen

        self._piqp = piqp
        self._H, self._A = H, A
        self._solver: Any = None
        self._options = {"eps_abs": 1e-8, "eps_rel": 1e-9, "max_iter": 100, **(options or {})}

    def _csc(self, sp: ca.Sparsity, values) -> Any:
        from scipy.sparse import csc_matrix

        colind, row = sp.get_ccs()
        nz = np.asarray(ca.DM(values).nonzeros()) if not isinstance(values, np.ndarray) else values
        return csc_matrix((nz, row, colind), shape=sp.shape)

    def solve(self, H, q, A, lba, uba, lbx, ubx, lam_a0, lam_x0) -> QPSolution:
        P = self._csc(self._H, H)
        P = (P + P.T) * 0.5
        Am = self._csc(self._A, A).tocsr()
        lba, uba = np.asarray(lba).ravel(), np.asarray(uba).ravel()
        eq = lba == uba
        args = {
            "P": P.tocsc(),
            "c": np.asarray(q).ravel(),
            "A": Am[eq].tocsc(),
            "b": lba[eq],
            "G": Am[~eq].tocsc(),
            "h_l": lba[~eq],
            "h_u": uba[~eq],
            "x_l": np.asarray(lbx, dtype=float).ravel(),
            "x_u": np.asarray(ubx, dtype=float).ravel(),
        }
        if not np.any(~eq):
            args = {k: v for k, v in args.items() if k not in ("G", "h_l", "h_u")}
        solver = self._piqp.SparseSolver()
        for key, value in self._options.items():
            setattr(solver.settings, key, value)
        solver.setup(**args)
        status = solver.solve()
        res = solver.result
        lam_a = np.zeros(lba.size)
        lam_a[eq] = np.asarray(res.y)
        if np.any(~eq):
            lam_a[~eq] = np.asarray(res.z_u) - np.asarray(res.z_l)
        lam_x = np.asarray(res.z_bu) - np.asarray(res.z_bl)
        ok = status == self._piqp.PIQP_SOLVED
        return QPSolution(
            np.asarray(res.x).ravel(), lam_a, lam_x, bool(ok), str(status), int(res.info.iter)
        )


#: QP solvers by name.
QP_SOLVERS = {"hpipm": HpipmQP, "piqp": PiqpQP}
