r"""The real-time iteration: one Gauss-Newton QP per sample, split into preparation and feedback.

On the multiple-shooting NLP of an :class:`~.statement.OCP` with a least-squares cost
(:class:`~.rti_qp.LeastSquares`; the Hessian is :math:`J^\top J` of the residuals, see
:mod:`.rti_qp` for why), the iterate :math:`(\bar w, \bar\lambda)` is improved by one QP
per sample (Diehl, Bock, Schlöder 2005):

* **preparation** (:meth:`RealTimeIteration.prepare`), before the new initial state is
  known: linearise the dynamics, path and terminal rows and the residuals at
  :math:`\bar w` (one compiled Function, :func:`~.rti_qp.compiled_qp_function`) and set
  up the QP's matrices and bounds;
* **feedback** (:meth:`RealTimeIteration.feedback`), once the estimate :math:`\hat x_0`
  arrives: fix :math:`\Delta x_0 = \hat x_0 - \bar x_0` (the initial-value embedding: the
  state enters the QP only through this bound), solve the QP, take the full step
  :math:`\bar w \leftarrow \bar w + \Delta w`, :math:`\bar\lambda \leftarrow \lambda_{QP}`
  and return the first control :math:`u_0`;
* **shift** (:meth:`RealTimeIteration.shift`), for a receding horizon: primal and dual
  values move one stage earlier, :math:`(x_k, u_k) \leftarrow (x_{k+1}, u_{k+1})`, the
  last control is kept and the last state is its simulation,
  :math:`x_N \leftarrow \Phi(x_N, u_{N-1})`, so the shifted point keeps every gap of the
  old one closed; the multipliers of stage ``k`` take those of stage ``k + 1`` (the last
  stage keeps its own).

Repeated on a fixed problem (prepare and feedback with the same :math:`\hat x_0`, no
shift), the iterates are those of a full-step Gauss-Newton SQP, which converges to the NLP's
solution. A QP that fails leaves the iterate where it was (``success`` false in the
:class:`RtiStep`): the caller applies its fallback.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .layout import Layout
from .nlp import _path_bounds
from .qp import QP_SOLVERS
from .rti_qp import (
    LeastSquares,
    check_statement,
    compiled_qp_function,
    stage_function,
    stage_sizes,
    terminal_bounds,
)
from .schemes import MultipleShooting
from .statement import OCP, FloatArray, Guess, as_vector


@dataclass(frozen=True)
class RtiStep:
    """One feedback: its first control, how the QP ended, and the phases' wall times.

    Attributes
    ----------
    success, status, qp_iterations
        Whether the QP was solved (else the iterate is unchanged), its status, iterations.
    u0
        The first control of the new iterate (of the unchanged one on failure).
    preparation_s, feedback_s
        Wall time of the preparation before this feedback, and of the feedback [s].
    cost
        The NLP cost at the linearisation point (from the residuals).
    step_norm
        :math:`\\|\\Delta w\\|_\\infty` of the scaled step (0 on failure).
    """

    success: bool
    status: str
    qp_iterations: int
    u0: FloatArray
    preparation_s: float
    feedback_s: float
    cost: float
    step_norm: float


class RealTimeIteration:
    """The real-time iteration of the module docstring on one OCP.

    Parameters
    ----------
    ocp
        The statement; its stage and terminal costs must be ``½‖r‖²`` of ``residuals``
        (checked at random points). No free final time, control rates or ``initial`` rows.
    method
        The multiple-shooting grid (``N``, RK4 ``substeps``).
    residuals
        The least-squares residuals of the costs.
    qp_solver
        A key of :data:`~.qp.QP_SOLVERS` (``"hpipm"`` or ``"piqp"``).
    qp_options
        Options of that solver (HPIPM's own, on top of :data:`~.qp.HPIPM_RTI_OPTIONS`).
    compile
        Compile the linearisation to C through the disk cache (:mod:`cranectl.compiled`).
    """

    def __init__(
        self,
        ocp: OCP,
        method: MultipleShooting,
        residuals: LeastSquares,
        *,
        qp_solver: str = "hpipm",
        qp_options: Mapping[str, Any] | None = None,
        compile: bool = False,
    ) -> None:
        start = time.perf_counter()
        check_statement(ocp, method, residuals)
        if qp_solver not in QP_SOLVERS:
            raise ValueError(f"qp_solver must be one of {sorted(QP_SOLVERS)}, got {qp_solver!r}")
        self.ocp, self.method, self.residuals = ocp, method, residuals
        self.layout = layout = Layout(ocp, method, order="stages")
        self._qp_data, self.compiled_from_cache = compiled_qp_function(
            ocp, method, layout, residuals, compile
        )
        self._stage = stage_function(ocp, method, layout, residuals)
        sizes = stage_sizes(ocp, layout)
        H_sp, A_sp = self._qp_data.sparsity_out(0), self._qp_data.sparsity_out(2)
        self.qp = QP_SOLVERS[qp_solver](H_sp, A_sp, sizes, dict(qp_options or {}))
        self.lbw, self.ubw, _ = layout.variable_bounds()
        self.lba, self.uba = self._row_bounds(sizes)
        self._x0_index = layout.grid_indices()[:, 0]
        self._row_stage = self._stage_of_rows(sizes)
        per = layout.nx + sizes["ng"][0]
        self._gap_rows = (per * np.arange(layout.N)[:, None] + np.arange(layout.nx)).ravel()
        self.w = layout.initial_point(Guess())
        self.lam_a, self.lam_x = np.zeros(self.lba.size), np.zeros(layout.n_w)
        self._prepared: dict[str, Any] | None = None
        self.build_time_s = time.perf_counter() - start

    # ----------------------------------------------------------------- set-up
    def _row_bounds(self, sizes: dict) -> tuple[FloatArray, FloatArray]:
        """Row bounds in the QP's order: per stage the gaps (0), the path rows; the final rows."""
        nx, N = self.layout.nx, self.layout.N
        lb, ub = [], []
        if self.ocp.path is not None:
            g_lb, g_ub = _path_bounds(self.ocp)
        else:
            g_lb = g_ub = np.zeros(0)
        for _ in range(N):
            lb += [np.zeros(nx), g_lb]
            ub += [np.zeros(nx), g_ub]
        t_lb, t_ub = terminal_bounds(self.ocp)
        return np.concatenate([*lb, t_lb]), np.concatenate([*ub, t_ub])

    def _stage_of_rows(self, sizes: dict) -> np.ndarray:
        """The stage of each QP row."""
        per = [sizes["nx"][0] + sizes["ng"][k] for k in range(self.layout.N)]
        return np.repeat(np.arange(self.layout.N + 1), [*per, sizes["ng"][-1]])

    def initialise(self, guess: Guess | None = None, w: ArrayLike | None = None) -> None:
        """Start from a guess (or a scaled stage-order point ``w``), multipliers zero."""
        if w is not None:
            w = np.asarray(w, dtype=float).ravel()
            if w.size != self.layout.n_w:
                raise ValueError(f"w must have {self.layout.n_w} entries")
            self.w = w.copy()
        else:
            self.w = self.layout.initial_point(guess if guess is not None else Guess())
        self.lam_a[:], self.lam_x[:] = 0.0, 0.0
        self._prepared = None

    # ----------------------------------------------------------------- the iteration
    def prepare(self, p: ArrayLike | None = None) -> float:
        """Linearise at the current iterate for parameter ``p``; return the wall time [s]."""
        start = time.perf_counter()
        p_val = as_vector(p, self.ocp.n_p, 0.0, "p") if self.ocp.n_p else np.zeros(0)
        H, q, A, a, cost = self._qp_data(self.w, p_val)
        a = np.asarray(a).ravel()
        self._prepared = {
            "H": H, "q": q, "A": A,
            "lba": self.lba - a, "uba": self.uba - a,
            "lbx": self.lbw - self.w, "ubx": self.ubw - self.w,
            "cost": float(cost),
        }  # fmt: skip
        self._prepared["time"] = time.perf_counter() - start
        return self._prepared["time"]

    def feedback(self, x0: ArrayLike | None = None) -> RtiStep:
        """Fix the initial state (physical units; default ``ocp.x0``), solve the QP, step."""
        start = time.perf_counter()
        if self._prepared is None:
            raise RuntimeError("feedback before prepare: linearise the iterate first")
        data, self._prepared = self._prepared, None
        if x0 is not None:
            x0s = as_vector(x0, self.layout.nx, 0.0, "x0") / self.layout.sx
            i = self._x0_index
            data["lbx"][i] = data["ubx"][i] = x0s - self.w[i]
        bounds = [data[k] for k in ("lba", "uba", "lbx", "ubx")]
        if not all(np.all(~np.isnan(b)) for b in bounds):  # a linearisation that failed
            elapsed = time.perf_counter() - start
            status = "non-finite linearisation"
            u0, cost = self.first_control(), data["cost"]
            return RtiStep(False, status, 0, u0, data["time"], elapsed, cost, 0.0)
        sol = self.qp.solve(
            data["H"], data["q"], data["A"], *bounds, self.lam_a, self.lam_x,
        )  # fmt: skip
        ok = sol.success and bool(np.all(np.isfinite(sol.dw)))
        step = 0.0
        if ok:
            self.w = self.w + sol.dw
            self.lam_a, self.lam_x = sol.lam_a, sol.lam_x
            step = float(np.max(np.abs(sol.dw), initial=0.0))
        status = sol.status if ok or not sol.success else "non-finite step"
        return RtiStep(
            ok, status, sol.iterations, self.first_control(), data["time"],
            time.perf_counter() - start, data["cost"], step,
        )  # fmt: skip

    def step(self, x0: ArrayLike | None = None, p: ArrayLike | None = None) -> RtiStep:
        """Prepare and feedback in one call (one full Gauss-Newton SQP step)."""
        self.prepare(p)
        return self.feedback(x0)

    def shift(self, p: ArrayLike | None = None, u_last: ArrayLike | None = None) -> None:
        """Move the primal and dual values one stage earlier (see the module docstring).

        ``u_last`` (physical units): the control of the appended interval, default the
        last one repeated.
        """
        lay = self.layout
        nx, ns, N = lay.nx, lay.nx + lay.nu, lay.N
        p_val = as_vector(p, self.ocp.n_p, 0.0, "p") if self.ocp.n_p else np.zeros(0)
        w = self.w
        Z = w[: ns * N].reshape(N, ns)
        xN, uN = w[ns * N :], Z[-1, nx:]
        if u_last is not None:
            uN = as_vector(u_last, lay.nu, 0.0, "u_last") / lay.su
        x_new = np.asarray(self._stage(xN, uN, p_val)[0]).ravel()
        if not np.all(np.isfinite(x_new)):  # the model undefined there: hold the state
            x_new = xN.copy()
        Z = np.vstack([Z[1:], np.concatenate([xN, uN])[None, :]])
        self.w = np.concatenate([Z.ravel(), x_new])
        lx = self.lam_x[: ns * N].reshape(N, ns)
        self.lam_x = np.concatenate([np.vstack([lx[1:], lx[-1:]]).ravel(), self.lam_x[ns * N :]])
        self.lam_a = _shift_rows(self.lam_a, self._row_stage, N)
        self._prepared = None

    # ----------------------------------------------------------------- reading
    def first_control(self) -> FloatArray:
        """:math:`u_0` of the iterate, physical units."""
        idx = self.layout.control_indices()[:, 0]
        return self.w[idx] * self.layout.su

    def trajectory(self) -> tuple[FloatArray, FloatArray]:
        """``(x_grid (nx, N+1), u (nu, N))`` of the iterate, physical units."""
        x_grid, _, u, _ = self.layout.unpack(self.w)
        return x_grid, u


def _shift_rows(lam: np.ndarray, stage: np.ndarray, N: int) -> np.ndarray:
    """Row multipliers of stage ``k`` from stage ``k + 1`` (``k < N - 1``); the rest kept."""
    out = lam.copy()
    for k in range(N - 1):
        out[stage == k] = lam[stage == k + 1]
    return out
