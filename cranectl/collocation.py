r"""Direct-collocation transcription of optimal control problems (model agnostic).

The problem is stated with CasADi Functions only, so this module knows nothing
about cranes.  It solves

.. math::

    \min_{x(\cdot),\,u(\cdot),\,T}\;
        \Phi\big(x(T), p, T\big) + \int_0^T L\big(x, u, p\big)\,dt
        + \int_0^T \dot u^\top R\,\dot u\,dt

    \text{s.t.}\quad
        E(x, u, p)\,\dot x = f(x, u, p),\qquad
        g_{lb} \le g(x, u, p) \le g_{ub},\qquad
        x_{lb} \le x \le x_{ub},\qquad u_{lb} \le u \le u_{ub},

        x(0) = x_0 \ \text{(or free)},\qquad h_0\big(x(0), p\big) = 0,\qquad
        h_{lb} \le h_f\big(x(T), u(T), p\big) \le h_{ub},\qquad
        \dot u_{lb} \le \dot u \le \dot u_{ub},

with a fixed final time :math:`T` or :math:`T \in [T_{min}, T_{max}]`.  The mass
matrix :math:`E` is the identity unless given (``OCP.mass``): mechanical models
:math:`M(q)\ddot q = r(q, \dot q)` are then stated without the symbolic inverse
:math:`M^{-1}`, whose first and second derivatives dominate the cost of the NLP
(see *Implicit dynamics* below).

Discretisation
--------------
Time is normalised, :math:`t = T\tau` with :math:`\tau \in [0, 1]`, split into
:math:`N` equal intervals of length :math:`h = T/N`.  A free final time therefore
only scales :math:`h` (the usual time-scaling trick) and the mesh stays fixed.

* **Controls are piecewise constant**: :math:`u(t) = u_k` on
  :math:`[t_k, t_{k+1})`.  The control rate is the finite difference
  :math:`\dot u_k \approx (u_{k+1} - u_k)/h` between neighbouring intervals.
* **States are polynomials** of degree :math:`d` on each interval, interpolating
  the interval start :math:`x_{k,0} = x_k` and the :math:`d` collocation states
  :math:`x_{k,j}` at :math:`\tau_j` (Radau IIA or Gauss-Legendre points):

  .. math::

      x(t_k + \tau h) = \sum_{r=0}^{d} \ell_r(\tau)\, x_{k,r},
      \qquad \ell_r(\tau) = \prod_{s \ne r} \frac{\tau - \tau_s}{\tau_r - \tau_s}.

* **Collocation (defect) equations**, for :math:`j = 1..d`:

  .. math:: \sum_{r=0}^{d} C_{rj}\, x_{k,r} = h\, f(x_{k,j}, u_k, p),
            \qquad C_{rj} = \ell_r'(\tau_j).

  With a mass matrix the defects are
  :math:`E(x_{k,j}, u_k, p) \sum_r C_{rj} x_{k,r} = h\, f(x_{k,j}, u_k, p)`.
* **Continuity**: :math:`x_{k+1} = \sum_r D_r x_{k,r}` with :math:`D_r = \ell_r(1)`.
  Radau's last point is the interval end (:math:`\tau_d = 1`, :math:`D = e_d`), so
  there the last collocation state *is* the next grid state: the NLP has no
  variable :math:`x_{k,d}` and no continuity row, only :math:`x_{k+1}`.
* **Quadrature**: :math:`\int_{t_k}^{t_{k+1}} L\,dt \approx h \sum_j B_j L(x_{k,j}, u_k, p)`
  with :math:`B_j = \int_0^1 \ell_j(\tau)\,d\tau`.

Radau IIA of degree :math:`d` is of order :math:`2d-1` at the grid points,
Gauss-Legendre of order :math:`2d`, as long as the solution is smooth *and the
optimal control is representable*; a continuous optimal control approximated by
piecewise constants limits the cost error to :math:`O(h^2)`.

Implicit dynamics
-----------------
With ``OCP.mass`` the defect rows are linear in :math:`\dot x` and only
:math:`E` and :math:`f` are differentiated (twice, for the exact Hessian), never
:math:`E^{-1} f`.  The path and terminal functions may take the state
derivative as a fourth input (``g(x, u, p, xdot)``), so a constraint on, say, a
torque rate does not re-evaluate the dynamics: at the collocation points it
receives the collocation polynomial's derivative :math:`\sum_r C_{rj} x_{k,r}/h`
(equal to :math:`E^{-1}f` wherever the defects vanish, i.e. at every feasible
point), at the interval starts and the final time the exact :math:`E^{-1} f`
(a symbolic solve, but at one point per interval instead of one per node).

Scaling
-------
The NLP variables are :math:`\tilde x = x / s_x` and :math:`\tilde u = u / s_u`, and
the defect and continuity rows are divided by :math:`s_x`, so that with good scale
factors all variables and equality rows are :math:`O(1)` for IPOPT.  With a mass
matrix the defect rows have the units of :math:`E x` (e.g. forces and torques),
so they are divided by ``OCP.defect_scale`` instead (default :math:`s_x`, right
only if :math:`E` is :math:`O(1)`).
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .compiled import compiled

__all__ = [
    "OCP",
    "Collocation",
    "ControlRate",
    "Guess",
    "OCPResult",
    "Transcription",
    "Violation",
]

FloatArray = NDArray[np.float64]
#: A guess for a trajectory: an array on the grid or a function of time.
TrajectoryGuess = ArrayLike | Callable[[float], ArrayLike]


# --------------------------------------------------------------------------- #
# Problem statement
# --------------------------------------------------------------------------- #
@dataclass(frozen=True, eq=False)
class ControlRate:
    r"""Smoothness of the piecewise-constant controls.

    With :math:`\Delta_k = (u_{k+1} - u_k)/h`, :math:`k = 0..N-2`:

    .. math::
        J_{rate} = \sum_k h\, \Delta_k^\top \operatorname{diag}(R)\, \Delta_k
        \;\approx\; \int_0^T \dot u^\top R\, \dot u\, dt,
        \qquad \dot u_{lb} \le \Delta_k \le \dot u_{ub}.

    Parameters
    ----------
    weight
        Per-control penalty weight :math:`R` (length ``nu``); ``None`` for no penalty.
    lb, ub
        Per-control bounds on the rate (e.g. jerk limits when ``u`` is an
        acceleration); ``None`` for unbounded.
    """

    weight: ArrayLike | None = None
    lb: ArrayLike | None = None
    ub: ArrayLike | None = None


@dataclass(frozen=True, eq=False)  # eq=False: numpy fields make == ambiguous
class OCP:
    r"""An optimal control problem in terms of CasADi Functions.

    Array fields accept any array-like; ``None`` means the neutral default
    given below.  Dimensions are taken from ``dynamics``.

    Parameters
    ----------
    dynamics
        :math:`f(x, u, p) \to \dot x` (or the right-hand side of
        :math:`E\dot x = f` if ``mass`` is given).  ``nx``, ``nu`` and ``n_p`` are
        read from its inputs; ``nu`` and ``n_p`` may be 0.
    T
        Fixed final time, or ``(T_min, T_max)`` with ``0 < T_min <= T_max < inf``
        for a free final time (``T`` becomes a decision variable).
    stage_cost
        :math:`L(x, u, p) \to` scalar, integrated with the collocation quadrature.
    terminal_cost
        :math:`\Phi(x_f, p, T) \to` scalar.
    path, path_lb, path_ub
        :math:`g(x, u, p) \to` vector with ``path_lb <= g <= path_ub``, enforced at
        every interval start and every collocation point (and, for Gauss-Legendre
        whose points exclude :math:`\tau = 1`, also at the final time).  With Radau,
        rows that depend on neither ``u`` nor ``xdot`` are not repeated at the interval
        starts after the first, where the previous interval's last point already
        holds them (see ``Transcription._path_start_rows``).
        Defaults: ``path_lb = -inf``, ``path_ub = 0`` (i.e. :math:`g \le 0`).
        ``g(x, u, p, xdot)`` with a fourth input receives the state derivative
        (see *Implicit dynamics* in the module docstring).
    x_lb, x_ub, u_lb, u_ub
        Simple bounds, enforced on all grid and collocation states and on all
        controls.  Default :math:`\mp\infty`.
    x0
        Fixed initial state; ``None`` leaves it free (use ``initial`` to constrain it).
    initial
        :math:`h_0(x_0, p) \to` vector, constrained to :math:`h_0 = 0`.
    terminal, terminal_lb, terminal_ub
        :math:`h_f(x_f, u_f, p) \to` vector with bounds (``u_f = u_{N-1}``).
        Default bounds 0, i.e. an equality.  ``h_f(x_f, u_f, p, xdot_f)`` with a
        fourth input receives the exact state derivative at the final time.
    x_scale, u_scale
        Positive scale factors; the NLP works on ``x / x_scale``, ``u / u_scale``.
        Default ones.
    control_rate
        Optional :class:`ControlRate` penalty and/or bounds.
    mass
        :math:`E(x, u, p) \to` ``nx x nx`` non-singular mass matrix of the implicit
        dynamics :math:`E\dot x = f`; ``None`` for the identity (explicit ODE).
    defect_scale
        Positive scale of the defect rows :math:`E\dot x - f` (typical magnitude
        of :math:`E x`, per row); default ``x_scale``.  Only used with ``mass``.
    """

    dynamics: ca.Function
    T: float | tuple[float, float]
    stage_cost: ca.Function | None = None
    terminal_cost: ca.Function | None = None
    path: ca.Function | None = None
    path_lb: ArrayLike | None = None
    path_ub: ArrayLike | None = None
    x_lb: ArrayLike | None = None
    x_ub: ArrayLike | None = None
    u_lb: ArrayLike | None = None
    u_ub: ArrayLike | None = None
    x0: ArrayLike | None = None
    initial: ca.Function | None = None
    terminal: ca.Function | None = None
    terminal_lb: ArrayLike | None = None
    terminal_ub: ArrayLike | None = None
    x_scale: ArrayLike | None = None
    u_scale: ArrayLike | None = None
    control_rate: ControlRate | None = None
    mass: ca.Function | None = None
    defect_scale: ArrayLike | None = None

    def __post_init__(self) -> None:
        f = self.dynamics
        if f.n_in() != 3 or f.n_out() != 1:
            raise ValueError("dynamics must be f(x, u, p) -> xdot (3 inputs, 1 output)")
        if f.numel_out(0) != self.nx:
            raise ValueError(f"dynamics returns {f.numel_out(0)} values for nx={self.nx}")
        # Check every user function against the dimensions of f, so a mistake is
        # reported here by name instead of as an obscure CasADi error later.
        xup = [self.nx, self.nu, self.n_p]
        expected = {
            "stage_cost": (self.stage_cost, [xup]),
            "terminal_cost": (self.terminal_cost, [[self.nx, self.n_p, 1]]),
            "path": (self.path, [xup, [*xup, self.nx]]),
            "initial": (self.initial, [[self.nx, self.n_p]]),
            "terminal": (self.terminal, [xup, [*xup, self.nx]]),
            "mass": (self.mass, [xup]),
        }
        for name, (fun, allowed) in expected.items():
            if fun is None:
                continue
            got = [fun.numel_in(i) for i in range(fun.n_in())]
            if got not in allowed or fun.n_out() != 1:
                sizes = " or ".join(str(dims) for dims in allowed)
                raise ValueError(f"{name} must take inputs of sizes {sizes} and return one output")
        if self.mass is not None and self.mass.size_out(0) != (self.nx, self.nx):
            raise ValueError(f"mass must return an {self.nx} x {self.nx} matrix")
        if self.defect_scale is not None and np.size(self.defect_scale) not in (1, self.nx):
            raise ValueError(f"defect_scale must have {self.nx} entries")
        for name in ("stage_cost", "terminal_cost"):
            fun = getattr(self, name)
            if fun is not None and fun.numel_out(0) != 1:
                raise ValueError(f"{name} must return a scalar")
        if self.x0 is not None and np.size(self.x0) != self.nx:
            raise ValueError(f"x0 must have {self.nx} entries")
        if isinstance(self.T, tuple):
            t_min, t_max = self.T
            if not 0 < t_min <= t_max < np.inf:
                raise ValueError("free final time needs 0 < T_min <= T_max < inf")
        elif not 0 < self.T < np.inf:
            raise ValueError("T must be positive and finite")

    @property
    def nx(self) -> int:
        """Number of states."""
        return int(self.dynamics.numel_in(0))

    @property
    def nu(self) -> int:
        """Number of controls."""
        return int(self.dynamics.numel_in(1))

    @property
    def n_p(self) -> int:
        """Number of parameters (NLP parameters, changeable without rebuild)."""
        return int(self.dynamics.numel_in(2))

    @property
    def free_time(self) -> bool:
        """Whether the final time is a decision variable."""
        return isinstance(self.T, tuple)

    @property
    def implicit(self) -> bool:
        """Whether the dynamics are ``E(x, u, p) xdot = f(x, u, p)`` (``mass`` given)."""
        return self.mass is not None


def _takes_xdot(fun: ca.Function | None) -> bool:
    """Whether a path or terminal function has the optional fourth input ``xdot``."""
    return fun is not None and fun.n_in() == 4


@dataclass(frozen=True)
class Collocation:
    """Collocation method: ``N`` equal intervals, polynomial ``degree``, ``scheme``.

    ``scheme`` is ``"radau"`` (Radau IIA, includes the interval end, order
    ``2*degree - 1``) or ``"legendre"`` (Gauss-Legendre, order ``2*degree``).
    """

    N: int = 50
    degree: int = 3
    scheme: Literal["radau", "legendre"] = "radau"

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
            basis = _lagrange_basis(tau, r)
            C[r, :] = basis.deriv()(tau)
            D[r] = basis(1.0)
        B = np.zeros(n)
        for j in range(1, n):
            integral = _lagrange_basis(tau[1:], j - 1).integ()
            B[j] = integral(1.0) - integral(0.0)
        return C, D, B


def _lagrange_basis(tau: FloatArray, r: int) -> np.polynomial.Polynomial:
    """Lagrange polynomial that is 1 at ``tau[r]`` and 0 at the other nodes."""
    others = np.delete(tau, r)
    if others.size == 0:  # a single node: the constant 1
        return np.polynomial.Polynomial([1.0])
    poly = np.polynomial.Polynomial.fromroots(others)
    return poly / poly(tau[r])


@dataclass(frozen=True, eq=False)
class Guess:
    """Initial guess for a cold start.

    ``x`` is an ``(nx, N+1)`` array on the grid, an ``(nx,)`` constant, or a
    callable ``x(t) -> (nx,)``; the collocation states are interpolated linearly
    from the grid values (or evaluated by the callable).  ``u`` is ``(nu, N)``,
    ``(nu,)`` or ``u(t)`` (evaluated at interval midpoints).  ``T`` is the final
    time guess when it is free (default: middle of the range).
    """

    x: TrajectoryGuess | None = None
    u: TrajectoryGuess | None = None
    T: float | None = None


# --------------------------------------------------------------------------- #
# Result
# --------------------------------------------------------------------------- #
@dataclass(frozen=True)
class Violation:
    """Largest violation of one constraint component, in physical units.

    ``group`` is one of ``dynamics`` (collocation defects), ``continuity``,
    ``path``, ``initial``, ``terminal``, ``control_rate``, ``x_bound``,
    ``u_bound``, ``T_bound``; ``index`` is the component (state, control or
    constraint row); ``interval`` is where the maximum occurs (``None`` if not
    tied to an interval).
    """

    group: str
    index: int
    max_violation: float
    interval: int | None = None

    def __str__(self) -> str:
        where = "" if self.interval is None else f" (interval {self.interval})"
        return f"{self.group}[{self.index}] violated by {self.max_violation:.3g}{where}"


@dataclass(frozen=True, eq=False)
class OCPResult:
    """Solution of a transcribed OCP (also returned, with ``success=False``, on failure).

    Attributes
    ----------
    success, status, message
        IPOPT success flag, return status and a readable summary (naming the
        violated constraint groups on failure).
    iterations, cost, T
        IPOPT iterations, objective value and final time.
    t_grid, x_grid
        Grid times ``(N+1,)`` and states ``(nx, N+1)``.
    u
        Piecewise-constant controls ``(nu, N)``.
    t_colloc, x_colloc
        All collocation times ``(N*d,)`` and states ``(nx, N*d)``.
    tau
        Normalised interval nodes ``[0, tau_1..tau_d]`` (for :meth:`x_at`).
    violations
        Constraint components violated by more than the tolerance at the
        returned point (empty on success).
    stats
        ``solver.stats()`` of CasADi/IPOPT.
    build_time_s, solve_time_s
        Time to build NLP + nlpsol, and wall time of this solve.
    w, lam_x, lam_g, p
        Raw (scaled) primal point, multipliers and parameter, for warm starts.
    """

    success: bool
    status: str
    message: str
    iterations: int
    cost: float
    T: float
    t_grid: FloatArray
    x_grid: FloatArray
    u: FloatArray
    t_colloc: FloatArray
    x_colloc: FloatArray
    tau: FloatArray
    violations: list[Violation]
    stats: dict[str, Any]
    build_time_s: float
    solve_time_s: float
    w: FloatArray = field(repr=False)
    lam_x: FloatArray = field(repr=False)
    lam_g: FloatArray = field(repr=False)
    p: FloatArray = field(repr=False)

    @property
    def N(self) -> int:
        """Number of intervals."""
        return int(self.u.shape[1])

    def _locate(self, t: ArrayLike) -> tuple[NDArray[np.int_], FloatArray]:
        """Interval index and normalised time in it; the last interval is closed."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = t / self.T * self.N
        # Grid times like t_grid[k] map to k - 1e-15 in floating point; the small
        # shift keeps u_at right-continuous there (x_at is continuous anyway).
        k = np.clip(np.floor(s + 1e-9).astype(int), 0, self.N - 1)
        return k, s - k

    def x_at(self, t: ArrayLike) -> FloatArray:
        """States ``(nx, len(t))`` from the collocation polynomial of each interval."""
        k, sigma = self._locate(t)
        d = self.tau.size - 1
        nx = self.x_grid.shape[0]
        # Nodes of interval k as (nx, d+1): grid start, then the d collocation states.
        nodes = np.concatenate(
            [self.x_grid[:, :-1, None], self.x_colloc.reshape(nx, self.N, d)], axis=2
        )
        basis = np.stack([_lagrange_basis(self.tau, r)(sigma) for r in range(d + 1)])
        return np.einsum("ink,kn->in", nodes[:, k, :], basis)

    def u_at(self, t: ArrayLike) -> FloatArray:
        """Piecewise-constant controls ``(nu, len(t))`` (right-continuous)."""
        k, _ = self._locate(t)
        return self.u[:, k]


# --------------------------------------------------------------------------- #
# Transcription
# --------------------------------------------------------------------------- #
#: IPOPT defaults under the user's options.  A smaller initial barrier parameter
#: than IPOPT's 0.1: the guess of a collocation NLP (a simulation, an interpolation)
#: is usually near-feasible, and a large mu first pushes it far into the interior.
#: Measured on the crane start-up (N = 100, radau 3; before the AMD ordering and the
#: OCP's rope-stretch coordinate): mu_init = 0.1 stalls at an
#: acceptable point of cost 8.35 (41 iterations), 1e-3 converges to 8.1982
#: (Solve_Succeeded, 36 iterations); at N = 10 0.1 ends infeasible, 1e-3 acceptable.
#:
#: MUMPS orders the KKT matrix by approximate minimum degree (``mumps_pivot_order``
#: 0) instead of letting it choose (7): the collocation KKT matrix is banded, block
#: by block, and AMD keeps its factorisation accurate and cheap.  Measured on the
#: crane start-up at N = 25, 50, 100, 200 times four cranes (16 cold solves,
#: ``python -m benchmarks.robustness [--ipopt mumps_pivot_order=7]``): 308 iterations
#: in all, 16-22 each, against 961 with MUMPS's choice (17-213 each, one only
#: "acceptable"); time inside IPOPT per iteration at N = 100: see ``python -m
#: benchmarks.profile_ocp 100 [--set optimal.ipopt.mumps_pivot_order=7]``.
#:
#: MUMPS does not scale the matrix (``mumps_scaling`` 0 instead of its automatic
#: choice, 77): the transcription already scales variables and rows to O(1), and
#: computing MUMPS's scaling at every factorisation cost a third of IPOPT's time.
#: Same 16 cold solves, compiled derivatives (``python -m benchmarks.robustness
#: --compile [--ipopt mumps_scaling=77]``, before Radau's end state was shared with
#: the next grid point): 306 iterations in 12.6 s of IPOPT against 308 in 18.3 s.
#: With the shared end state: 309 iterations in 7.6 s.
DEFAULT_IPOPT_OPTIONS: dict[str, Any] = {
    "mu_init": 1e-3,
    "mumps_pivot_order": 0,
    "mumps_scaling": 0,
}

#: IPOPT options used on top of the user's for warm starts.  The earlier point and
#: its multipliers are taken as they are (tiny pushes into the interior), and the
#: barrier parameter starts near its final value: with the default mu_init = 0.1
#: IPOPT first moves away from the converged complementarity and needs about as
#: many iterations as a cold start.  Measured on the container crane with target
#: x1(t_f) = p, warm from p = 10: 0 iterations for the same p, 3-8 for p in
#: [8, 14], against 21-22 cold.  Pass warm_start_options to tune (e.g. a larger
#: mu_init if warm starts from far-off points fail).
WARM_START_OPTIONS: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-8,
}


@dataclass(frozen=True)
class _Rows:
    """Labels of the entries of a constraint or variable vector (for violations)."""

    group: NDArray[np.str_]
    index: NDArray[np.int_]
    interval: NDArray[np.int_]  # -1: not tied to an interval
    scale: FloatArray  # multiply the NLP value by this to get physical units


class _RowBuilder:
    """Collect constraint blocks with their bounds and labels."""

    def __init__(self) -> None:
        self.expr: list[ca.MX] = []
        self.lb: list[FloatArray] = []
        self.ub: list[FloatArray] = []
        self.labels: list[tuple[list[str], FloatArray, FloatArray, FloatArray]] = []

    def add(
        self,
        group: str,
        block: ca.MX,
        lb: FloatArray,
        ub: FloatArray,
        intervals: ArrayLike,
        scale: FloatArray | None = None,
        index: ArrayLike | None = None,
    ) -> None:
        """Add ``block`` (m x ncol), each column with bounds ``lb``/``ub`` (m,).

        ``index`` labels the m rows (default ``0..m-1``), e.g. when a block holds a
        selection of a function's outputs.
        """
        m, ncol = block.shape
        if m * ncol == 0:
            return
        intervals = np.broadcast_to(np.asarray(intervals), (ncol,))
        scale = np.ones(m) if scale is None else scale
        index = np.arange(m) if index is None else np.asarray(index, dtype=int)
        self.expr.append(ca.vec(block))
        self.lb.append(np.tile(lb, ncol))
        self.ub.append(np.tile(ub, ncol))
        # vec() is column-major: entry i is row i % m of column i // m.
        self.labels.append(
            (
                [group] * (m * ncol),
                np.tile(index, ncol),
                np.repeat(intervals, m),
                np.tile(scale, ncol),
            )
        )

    def build(self) -> tuple[ca.MX, FloatArray, FloatArray, _Rows]:
        if not self.expr:
            empty = np.zeros(0)
            rows = _Rows(np.zeros(0, dtype=str), np.zeros(0, int), np.zeros(0, int), empty)
            return ca.MX(0, 1), empty, empty, rows
        rows = _Rows(
            np.array([g for lab in self.labels for g in lab[0]]),
            np.concatenate([lab[1] for lab in self.labels]).astype(int),
            np.concatenate([lab[2] for lab in self.labels]).astype(int),
            np.concatenate([lab[3] for lab in self.labels]).astype(float),
        )
        return ca.vertcat(*self.expr), np.concatenate(self.lb), np.concatenate(self.ub), rows


def _vector(value: ArrayLike | None, n: int, default: float, name: str) -> FloatArray:
    """``value`` as a float vector of length ``n`` (scalars broadcast)."""
    if value is None:
        return np.full(n, default)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        return np.full(n, arr[0])
    if arr.size != n:
        raise ValueError(f"{name} must have {n} entries, got {arr.size}")
    return arr


class Transcription:
    r"""Direct-collocation NLP of an :class:`OCP`, built once and solved many times.

    The NLP decision vector is

    .. math:: w = \big[\operatorname{vec}(\tilde X_{grid}),\;
                      \operatorname{vec}(\tilde X_{colloc}),\;
                      \operatorname{vec}(\tilde U),\; T/T_s\big]

    (the last entry only for a free final time); with Radau points
    :math:`\tilde X_{colloc}` holds the first :math:`d-1` collocation states of
    each interval, the last one being the next grid state.  One interval is a CasADi
    Function, mapped over the ``N`` intervals with :meth:`casadi.Function.map`,
    so the expression graph does not grow with ``N``.  The OCP parameter ``p``
    is the NLP parameter: :meth:`solve` with another ``p`` reuses the solver.

    Parameters
    ----------
    ocp
        Problem statement.
    method
        Collocation settings.
    ipopt_options
        IPOPT options (e.g. ``{"max_iter": 200, "tol": 1e-10}``); an ``ipopt.``
        prefix is accepted and stripped.
    verbose
        IPOPT progress output (print_level 5) if true, silent otherwise.
    warm_start_options
        IPOPT options for warm starts, on top of :data:`WARM_START_OPTIONS`.
    violation_tol
        Absolute tolerance (physical units) above which a constraint is reported
        in :attr:`OCPResult.violations`.
    derivatives
        ``"structured"``: gradient, Jacobian and Hessian assembled interval by
        interval (see :meth:`_structured_derivatives`); ``"casadi"``: CasADi's own.
    parallel
        Threads that evaluate the mapped interval Function and its derivatives.
    compile
        Compile the interval Function and its derivatives to C
        (:mod:`cranectl.compiled`): the first
        build for a model compiles (tens of seconds), later builds load the cached
        library. Only with ``derivatives="structured"``.

    Attributes
    ----------
    solver
        The cold-start ``nlpsol`` (built in the constructor).
    build_time_s
        Time to build the NLP and the cold-start solver.
    compiled_from_cache
        With ``compile``: whether the compiled library came from the cache.
    warm_build_time_s
        Time to build the warm-start solver (built on the first warm start,
        since IPOPT options are fixed per nlpsol instance); 0 until then.
    """

    def __init__(
        self,
        ocp: OCP,
        method: Collocation | None = None,
        ipopt_options: Mapping[str, Any] | None = None,
        verbose: bool = True,
        *,
        warm_start_options: Mapping[str, Any] | None = None,
        violation_tol: float = 1e-6,
        derivatives: Literal["structured", "casadi"] = "structured",
        parallel: int = 1,
        compile: bool = False,
    ) -> None:
        start = time.perf_counter()
        self.ocp = ocp
        self.method = method if method is not None else Collocation()
        self.violation_tol = violation_tol
        if derivatives not in ("structured", "casadi"):
            raise ValueError("derivatives must be 'structured' or 'casadi'")
        if compile and derivatives != "structured":
            raise ValueError("compile needs derivatives='structured'")
        if parallel < 1:
            raise ValueError("parallel must be >= 1")
        self._parallel = int(parallel)
        self._compile = bool(compile)
        self.compiled_from_cache: bool | None = None
        self._nlp_function_options: dict[str, Any] = {}
        self._ipopt = self._ipopt_options(ipopt_options, verbose)
        self._warm_ipopt = {**self._ipopt, **WARM_START_OPTIONS, **_strip(warm_start_options)}
        self._verbose = verbose
        # Collocation states stored per interval: Radau's last point is the interval end,
        # whose state is the next grid state (no variable, no continuity row for it).
        self._n_colloc = self.method.degree - (self.method.scheme == "radau")
        self._normalise_data()
        self._nlp = self._build_nlp()
        self._derivative_functions = (
            self._structured_derivatives() if derivatives == "structured" else {}
        )
        self.solver: ca.Function = self._nlpsol(self._ipopt, "collocation")
        self._warm_solver: ca.Function | None = None
        self.build_time_s = time.perf_counter() - start
        self.warm_build_time_s = 0.0

    # ----------------------------------------------------------------- setup
    @staticmethod
    def _ipopt_options(options: Mapping[str, Any] | None, verbose: bool) -> dict[str, Any]:
        quiet = {"print_level": 0, "sb": "yes"}
        return {
            **DEFAULT_IPOPT_OPTIONS,
            **({"print_level": 5} if verbose else quiet),
            **_strip(options),
        }

    def _nlpsol(self, ipopt: dict[str, Any], name: str) -> ca.Function:
        # error_on_fail=False: failures are reported in the result, the caller decides.
        opts = {
            "ipopt": ipopt,
            "print_time": self._verbose,
            "error_on_fail": False,
            **self._no_nlp_grad(),
            **self._derivative_functions,
        }
        return ca.nlpsol(name, "ipopt", self._nlp, opts)

    def _no_nlp_grad(self) -> dict[str, bool]:
        """nlpsol options that take f, g and the multipliers from IPOPT as they are.

        By default nlpsol differentiates the whole NLP once more after the solve
        (its ``nlp_grad``: the multipliers of the bounds and of ``p``).  With the
        structured derivatives that is a build-time cost for nothing, and the
        compiled interval has no derivatives of its own to build it from.
        """
        if not self._derivative_functions:
            return {}
        keys = ("calc_f", "calc_g", "calc_lam_x", "calc_lam_p")
        return {"no_nlp_grad": True, **dict.fromkeys(keys, False)}

    def _map_options(self) -> tuple[Any, ...]:
        """``Function.map`` arguments: serial, or threads over the intervals."""
        return ("thread", self._parallel) if self._parallel > 1 else ()

    def _normalise_data(self) -> None:
        """Turn the OCP's optional array-likes into float vectors once."""
        ocp = self.ocp
        nx, nu = ocp.nx, ocp.nu
        self._sx = _vector(ocp.x_scale, nx, 1.0, "x_scale")
        self._su = _vector(ocp.u_scale, nu, 1.0, "u_scale")
        if np.any(self._sx <= 0) or np.any(self._su <= 0):
            raise ValueError("scale factors must be positive")
        self._x_lb = _vector(ocp.x_lb, nx, -np.inf, "x_lb")
        self._x_ub = _vector(ocp.x_ub, nx, np.inf, "x_ub")
        self._u_lb = _vector(ocp.u_lb, nu, -np.inf, "u_lb")
        self._u_ub = _vector(ocp.u_ub, nu, np.inf, "u_ub")
        self._x0 = None if ocp.x0 is None else _vector(ocp.x0, nx, 0.0, "x0")
        # Defect rows: in units of x for an ODE, of E x for implicit dynamics.
        self._sdef = _vector(ocp.defect_scale, nx, 1.0, "defect_scale") if ocp.implicit else None
        if ocp.implicit and ocp.defect_scale is None:
            self._sdef = self._sx
        if self._sdef is not None and np.any(self._sdef <= 0):
            raise ValueError("defect_scale must be positive")
        if isinstance(ocp.T, tuple):
            self._T_range = (float(ocp.T[0]), float(ocp.T[1]))
        else:
            self._T_range = (float(ocp.T), float(ocp.T))
        # Scale the free final time by the middle of its range, so the variable is O(1).
        self._T_scale = 0.5 * (self._T_range[0] + self._T_range[1])

    def _build_nlp(self) -> dict[str, ca.MX]:
        ocp, meth = self.ocp, self.method
        nx, nu, n_p, N, d = ocp.nx, ocp.nu, ocp.n_p, meth.N, meth.degree
        C, D, B = meth.coefficients()
        self._start_rows = self._path_start_rows()
        local = self._local_function(C, D, B)
        self._interval_functions = self._interval_functions_of(local)
        # The NLP evaluates the interval through the compiled copy when there is one.
        local_eval = self._interval_functions[0]

        # Decision vector layout (see class docstring).
        sizes = [nx * (N + 1), nx * N * self._n_colloc, nu * N, int(ocp.free_time)]
        offsets = np.concatenate([[0], np.cumsum(sizes)])
        self._offsets = offsets
        w = ca.MX.sym("w", int(offsets[-1]))
        p = ca.MX.sym("p", n_p)
        Xg = ca.reshape(w[int(offsets[0]) : int(offsets[1])], nx, N + 1)
        U = ca.reshape(w[int(offsets[2]) : int(offsets[3])], nu, N)
        T = w[int(offsets[3])] * self._T_scale if ocp.free_time else ca.MX(self._T_range[0])
        h = T / N

        # Interval k sees only its own variables z_k (indices self._z_index[:, k]).
        self._z_index = self._local_indices()
        Z = ca.reshape(w[self._z_index.ravel(order="F").tolist()], *self._z_index.shape)
        local_rows, quad = local_eval.map(N, *self._map_options())(Z, p)

        sx, su = self._sx, self._su
        x_f = Xg[:, N] * sx
        u_f = U[:, N - 1] * su
        # The exact state derivative at the final time, for functions that take it.
        needs_xdot_f = _takes_xdot(ocp.terminal) or (
            meth.scheme == "legendre" and _takes_xdot(ocp.path)
        )
        extra_f = [self._state_derivative()(x_f, u_f, p)] if needs_xdot_f else []
        rows = _RowBuilder()
        zeros_x = np.zeros(nx)
        defect_scale = self._sdef if ocp.implicit else sx
        blocks = self._local_blocks(local_rows)
        rows.add("dynamics", blocks[0], zeros_x, zeros_x, np.arange(N * d) // d, defect_scale)
        rows.add("continuity", blocks[1], zeros_x, zeros_x, np.arange(N), sx)
        if ocp.path is not None:
            ng = ocp.path.numel_out(0)
            g_lb = _vector(ocp.path_lb, ng, -np.inf, "path_lb")
            g_ub = _vector(ocp.path_ub, ng, 0.0, "path_ub")
            start = self._start_rows
            rows.add("path", blocks[2], g_lb[start], g_ub[start], np.arange(N), index=start)
            rows.add("path", blocks[3], g_lb, g_ub, np.arange(N * d) // d)
        # Rows so far are entries of local_rows, which the structured derivatives
        # differentiate interval by interval; the few rows below are not per interval.
        idx = np.arange(local_rows.numel()).reshape(local_rows.shape, order="F")
        self._local_row_order = np.concatenate(
            [b.ravel(order="F") for b in self._local_blocks(idx)[: 4 if ocp.path else 2]]
        )
        n_local_blocks = len(rows.expr)
        rest = rows  # the same builder: rows are labelled in order
        if ocp.path is not None and meth.scheme == "legendre":
            # Legendre points exclude the interval end: the final state gets its own rows.
            extra = extra_f if _takes_xdot(ocp.path) else []
            rest.add("path", ocp.path(x_f, u_f, p, *extra), g_lb, g_ub, N - 1)
        n_path = ocp.path.numel_out(0) if ocp.path is not None else 0
        state_only = np.setdiff1d(np.arange(n_path), self._start_rows)
        if state_only.size:
            # The rows the interval starts leave out, at t = 0 (see _path_start_rows);
            # they do not depend on xdot, so any value will do for it.
            extra = [ca.MX.zeros(nx)] if _takes_xdot(ocp.path) else []
            g0 = ocp.path(Xg[:, 0] * sx, U[:, 0] * su, p, *extra)[state_only.tolist()]
            rest.add("path", g0, g_lb[state_only], g_ub[state_only], 0, index=state_only)
        if ocp.initial is not None:
            h0 = ocp.initial(Xg[:, 0] * sx, p)
            rest.add("initial", h0, np.zeros(h0.numel()), np.zeros(h0.numel()), 0)
        if ocp.terminal is not None:
            hf = ocp.terminal(x_f, u_f, p, *(extra_f if _takes_xdot(ocp.terminal) else []))
            nf = hf.numel()
            hf_lb = _vector(ocp.terminal_lb, nf, 0.0, "terminal_lb")
            hf_ub = _vector(ocp.terminal_ub, nf, 0.0, "terminal_ub")
            rest.add("terminal", hf, hf_lb, hf_ub, N - 1)

        J_rest = ca.MX(0)
        if ocp.terminal_cost is not None:
            J_rest += ocp.terminal_cost(x_f, p, T)
        rate = ocp.control_rate
        if rate is not None and nu > 0 and N > 1:
            du = (U[:, 1:] - U[:, :-1]) * su / h  # (u_{k+1} - u_k) / h, physical units
            if rate.weight is not None:
                R = _vector(rate.weight, nu, 0.0, "control_rate.weight")
                J_rest += h * ca.sum1(ca.sum2(ca.DM(R) * du**2))
            if rate.lb is not None or rate.ub is not None:
                du_lb = _vector(rate.lb, nu, -np.inf, "control_rate.lb")
                du_ub = _vector(rate.ub, nu, np.inf, "control_rate.ub")
                rest.add("control_rate", du, du_lb, du_ub, np.arange(1, N))

        g, self._lbg, self._ubg, self._g_rows = rows.build()
        self._lbw, self._ubw, self._w_rows = self._variable_bounds()
        self._rest = {"f": J_rest, "g": ca.vertcat(ca.MX(0, 1), *rows.expr[n_local_blocks:])}
        return {"x": w, "p": p, "f": ca.sum2(quad) + J_rest, "g": g}

    def _structured_derivatives(self) -> dict[str, ca.Function]:
        """``grad_f``, ``jac_g`` and ``hess_lag`` for nlpsol, assembled interval by interval.

        CasADi differentiates the mapped MX graph by directional derivatives of the
        whole interval Function: each of the ~nz Jacobian (and Hessian) colours
        re-runs it numerically, multiplying by zeros wherever a seed does not reach,
        and differentiating with respect to the parameters as well.  Here the
        derivatives of one interval with respect to its own variables ``z_k`` are
        formed symbolically (SX drops the structural zeros), mapped over the
        intervals and scattered into the NLP's sparse matrices by constant index
        arrays.  The few rows and cost terms that are not per interval (initial and
        terminal conditions, control rates, terminal cost) are differentiated by
        CasADi directly.  Same values as CasADi's own derivatives, to round-off.
        """
        nlp, rest = self._nlp, self._rest
        local, grad_fun, jac_fun, hess_fun = self._interval_functions
        w, p = nlp["x"], nlp["p"]
        N, n_w, n_g = self.method.N, self.n_w, self.n_g
        zi = self._z_index  # (nz, N)
        n_rows = local.numel_out(0)
        n_local = self._local_row_order.size
        # NLP row of local row r of interval k (the local rows come first in g).
        row_of = np.empty(n_rows * N, dtype=int)
        row_of[self._local_row_order] = np.arange(n_local)
        row_of = row_of.reshape(n_rows, N, order="F")

        Z = ca.reshape(w[zi.ravel(order="F").tolist()], *zi.shape)
        lam_f_nlp = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", n_g)
        Lam = ca.reshape(lam_g[row_of.ravel(order="F").tolist()], n_rows, N)
        k_of = np.arange(N)[None, :]

        def triplets(fun: ca.Function) -> tuple[NDArray[np.int_], NDArray[np.int_]]:
            """Local (row, col) of every nonzero of fun's output, for all intervals."""
            r, c = (np.asarray(v, dtype=int) for v in fun.sparsity_out(0).get_triplet())
            return np.tile(r[:, None], (1, N)), np.tile(c[:, None], (1, N))

        parallel = self._map_options()
        r, _ = triplets(grad_fun)
        grad = _assemble(grad_fun.map(N, *parallel)(Z, p), zi[r, k_of], 0 * r, (n_w, 1))
        grad += ca.gradient(rest["f"], w)

        r, c = triplets(jac_fun)
        jac = _assemble(
            jac_fun.map(N, *parallel)(Z, p), row_of[r, k_of], zi[c, k_of], (n_local, n_w)
        )
        jac = ca.vertcat(jac, ca.jacobian(rest["g"], w))

        r, c = triplets(hess_fun)
        rows, cols = zi[r, k_of], zi[c, k_of]
        hess = _assemble(
            hess_fun.map(N, *parallel)(Z, p, lam_f_nlp, Lam), rows, cols, (n_w, n_w), rows <= cols
        )
        rest_lagrangian = lam_f_nlp * rest["f"] + ca.dot(lam_g[n_local:], rest["g"])
        hess += ca.triu(ca.hessian(rest_lagrangian, w)[0])

        f, g = nlp["f"], nlp["g"]
        fun_opts = self._nlp_function_options
        return {
            "grad_f": ca.Function(
                "nlp_grad_f", [w, p], [f, grad], ["x", "p"], ["f", "grad_f_x"], fun_opts
            ),
            "jac_g": ca.Function(
                "nlp_jac_g", [w, p], [g, jac], ["x", "p"], ["g", "jac_g_x"], fun_opts
            ),
            "hess_lag": ca.Function(
                "nlp_hess_l",
                [w, p, lam_f_nlp, lam_g],
                [hess],
                ["x", "p", "lam_f", "lam_g"],
                ["triu_hess_gamma_x_x"],
                fun_opts,
            ),
        }

    def _interval_functions_of(self, local: ca.Function) -> list[ca.Function]:
        """The interval Function and its derivatives (:func:`_interval_derivatives`).

        Compiled (from the disk cache) with ``compile=True``: then the NLP's cost and
        rows, not only its derivatives, are evaluated by compiled code.
        """
        if not self._compile:
            return [local, *_interval_derivatives(local)]
        # The code is determined by the interval Function and the recipes below.
        recipes = [_interval_derivatives, Transcription._interval_functions_of]
        key = local.serialize() + "".join(inspect.getsource(r) for r in recipes)
        names = ["interval", "interval_grad", "interval_jac", "interval_hess"]

        def build() -> list[ca.Function]:
            return [local, *_interval_derivatives(local)]  # local is named "interval"

        functions, self.compiled_from_cache = compiled("collocation", key, build, names)
        return functions

    def _local_blocks(self, rows: Any) -> list[Any]:
        """Split the ``(n_rows, N)`` local rows into the constraint blocks of the NLP.

        Works on the MX rows and on a numpy array of their indices alike, so the
        structured derivatives know which NLP row each local row is.
        """
        ocp, N, d = self.ocp, self.method.N, self.method.degree
        nx = ocp.nx
        ng = ocp.path.numel_out(0) if ocp.path is not None else 0
        n_cont = nx * (self._n_colloc == d)  # no continuity rows with Radau
        ends = np.cumsum([nx * d, n_cont, ng * d, self._start_rows.size])

        def reshape(block: Any, m: int, n: int) -> Any:
            if isinstance(block, np.ndarray):
                return block.reshape(m, n, order="F")
            return ca.reshape(block, m, n)

        return [
            reshape(rows[: ends[0], :], nx, N * d),  # defects, node by node
            rows[ends[0] : ends[1], :],  # continuity
            rows[ends[2] : ends[3], :],  # path at the interval start
            reshape(rows[ends[1] : ends[2], :], ng, N * d),  # path at the nodes
        ]

    def _path_start_rows(self) -> NDArray[np.int_]:
        """Path rows enforced at the interval starts :math:`t_0 .. t_{N-1}`.

        Radau's last point is the interval end, so the state at :math:`t_k` (k >= 1)
        is the previous interval's last collocation state and every row that depends
        on the state alone is already enforced there: repeating it would add an
        identical row at every feasible point, a linearly dependent pair wherever it
        is active (the multipliers are then not unique), and rows for nothing.  Only
        the rows that see the control or the
        state derivative (which jump at :math:`t_k`) are repeated; the state-only
        rows get one more copy at :math:`t_0`.  Gauss-Legendre points exclude both
        interval ends, so there every row is enforced at every interval start.
        """
        path = self.ocp.path
        if path is None:
            return np.zeros(0, dtype=int)
        rows = np.arange(path.numel_out(0))
        if self.method.scheme == "legendre":
            return rows
        inputs = [1, 3] if _takes_xdot(path) else [1]  # u and xdot, not x or p
        seen = {int(r) for i in inputs for r in path.jac_sparsity(0, i).get_triplet()[0]}
        return rows[np.isin(rows, sorted(seen))]

    def _local_indices(self) -> NDArray[np.int_]:
        """Indices in ``w`` of each interval's variables ``z_k``, as columns ``(nz, N)``.

        ``z_k = [x_k, vec(x_{k,1..d'}), u_k, x_{k+1}, (T)]`` (d' = d - 1 with Radau,
        whose x_{k,d} is x_{k+1}; d' = d otherwise): everything the interval's
        defects, continuity, path rows and quadrature depend on.
        """
        ocp, N = self.ocp, self.method.N
        nx, nu = ocp.nx, ocp.nu
        o = self._offsets
        k = np.arange(N)
        xg = o[0] + np.arange(nx)[:, None] + nx * k[None, :]
        dc = self._n_colloc
        xc = o[1] + np.arange(nx * dc)[:, None] + nx * dc * k[None, :]
        uk = o[2] + np.arange(nu)[:, None] + nu * k[None, :]
        parts = [xg, xc, uk, xg + nx]
        if ocp.free_time:
            parts.append(np.full((1, N), o[3]))
        return np.vstack(parts).astype(int)

    def _local_function(self, C: FloatArray, D: FloatArray, B: FloatArray) -> ca.Function:
        """One interval: ``(z_k, p) -> (rows, quadrature)`` (see :meth:`_local_indices`)."""
        return _with_sx_or_mx(lambda sym: self._local_function_with(sym, C, D, B))

    def _state_derivative(self) -> ca.Function:
        r"""``(x, u, p) -> xdot``: ``f`` for an ODE, :math:`E^{-1} f` (symbolic solve) else."""
        ocp = self.ocp
        if not ocp.implicit:
            return ocp.dynamics

        def build(sym: type) -> ca.Function:
            x, u, p = sym.sym("x", ocp.nx), sym.sym("u", ocp.nu), sym.sym("p", ocp.n_p)
            xdot = ca.solve(ocp.mass(x, u, p), ocp.dynamics(x, u, p))
            return ca.Function("xdot", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"])

        return _with_sx_or_mx(build)

    def _local_function_with(
        self, sym: type, C: FloatArray, D: FloatArray, B: FloatArray
    ) -> ca.Function:
        ocp, N, d = self.ocp, self.method.N, self.method.degree
        nx, nu, n_p = ocp.nx, ocp.nu, ocp.n_p
        split = self._offsets_local(nx, nu)
        z = sym.sym("z", int(split[-1]))
        p = sym.sym("p", n_p)
        xk, xc, uk, x_next, t_var = ca.vertsplit(z, split.tolist())
        xc = ca.reshape(xc, nx, self._n_colloc)
        h = t_var * self._T_scale / N if ocp.free_time else sym(self._T_range[0] / N)
        sx = ca.DM(self._sx)
        u = uk * ca.DM(self._su)
        shared_end = self._n_colloc < d  # Radau: the last node is x_{k+1}
        stored = [xc[:, j] for j in range(self._n_colloc)] + ([x_next] if shared_end else [])
        nodes = [xk * sx] + [x * sx for x in stored]  # physical units

        path_xdot = _takes_xdot(ocp.path)
        defects, path_values = [], []
        quad = sym(0)
        for j in range(1, d + 1):
            slope = sum(C[r, j] * nodes[r] for r in range(d + 1))  # d x / d tau at tau_j
            rhs = ocp.dynamics(nodes[j], u, p)
            if ocp.implicit:
                E = ocp.mass(nodes[j], u, p)
                defects.append((h * rhs - ca.mtimes(E, slope)) / ca.DM(self._sdef))
                xdot = slope / h  # = E^-1 f wherever the defect vanishes
            else:
                defects.append((h * rhs - slope) / sx)
                xdot = rhs
            if ocp.stage_cost is not None:
                quad += B[j] * h * ocp.stage_cost(nodes[j], u, p)
            if ocp.path is not None:
                path_values.append(ocp.path(nodes[j], u, p, *([xdot] if path_xdot else [])))
        parts = defects
        if not shared_end:
            parts.append(x_next - sum(D[r] * nodes[r] for r in range(d + 1)) / sx)
        if ocp.path is not None:
            # The interval start is no collocation point of this interval: there the
            # derivative (with this interval's control) has to be computed.
            extra = [self._state_derivative()(nodes[0], u, p)] if path_xdot else []
            g_start = ocp.path(nodes[0], u, p, *extra)[self._start_rows.tolist()]
            parts += [*path_values, g_start]
        return ca.Function(
            "interval", [z, p], [ca.vertcat(*parts), quad], ["z", "p"], ["rows", "quad"]
        )

    def _offsets_local(self, nx: int, nu: int) -> NDArray[np.int_]:
        """Split points of ``z_k`` into ``x_k, x_{k,1..}, u_k, x_{k+1}, T``."""
        sizes = [0, nx, nx * self._n_colloc, nu, nx, int(self.ocp.free_time)]
        return np.cumsum(sizes).astype(int)

    def _variable_bounds(self) -> tuple[FloatArray, FloatArray, _Rows]:
        ocp, N, dc = self.ocp, self.method.N, self._n_colloc
        nx, nu = ocp.nx, ocp.nu
        x_lb = np.tile(self._x_lb / self._sx, (N + 1, 1))  # row per grid point
        x_ub = np.tile(self._x_ub / self._sx, (N + 1, 1))
        x_group = np.full((N + 1, nx), "x_bound", dtype=object)
        if self._x0 is not None:
            # A fixed x0 is a pair of equal bounds; IPOPT then removes the variables.
            x_lb[0] = x_ub[0] = self._x0 / self._sx
            x_group[0] = "initial"
        lb = [
            x_lb.ravel(),
            np.tile(self._x_lb / self._sx, N * dc),
            np.tile(self._u_lb / self._su, N),
        ]
        ub = [
            x_ub.ravel(),
            np.tile(self._x_ub / self._sx, N * dc),
            np.tile(self._u_ub / self._su, N),
        ]
        group = [x_group.ravel(), np.full(nx * N * dc, "x_bound"), np.full(nu * N, "u_bound")]
        index = [
            np.tile(np.arange(nx), N + 1),
            np.tile(np.arange(nx), N * dc),
            np.tile(np.arange(nu), N),
        ]
        interval = [
            np.minimum(np.repeat(np.arange(N + 1), nx), N - 1),
            np.repeat(np.arange(N * dc) // max(dc, 1), nx),
            np.repeat(np.arange(N), nu),
        ]
        scale = [np.tile(self._sx, N + 1), np.tile(self._sx, N * dc), np.tile(self._su, N)]
        if ocp.free_time:
            lb.append(np.array([self._T_range[0] / self._T_scale]))
            ub.append(np.array([self._T_range[1] / self._T_scale]))
            group.append(np.array(["T_bound"]))
            index.append(np.array([0]))
            interval.append(np.array([-1]))
            scale.append(np.array([self._T_scale]))
        rows = _Rows(
            np.concatenate(group).astype(str),
            np.concatenate(index).astype(int),
            np.concatenate(interval).astype(int),
            np.concatenate(scale).astype(float),
        )
        return np.concatenate(lb), np.concatenate(ub), rows

    # ----------------------------------------------------------------- solve
    @property
    def n_w(self) -> int:
        """Number of NLP variables."""
        return int(self._offsets[-1])

    @property
    def n_g(self) -> int:
        """Number of NLP constraints."""
        return int(self._lbg.size)

    def solve(
        self,
        p: ArrayLike | None = None,
        guess: Guess | None = None,
        warm_start: OCPResult | None = None,
    ) -> OCPResult:
        """Solve for parameter ``p``, from ``guess`` or warm-started from an earlier result.

        ``warm_start`` reuses that result's primal point and multipliers (and then
        ``guess`` is ignored).  Never raises on solver failure: check
        :attr:`OCPResult.success` and :attr:`OCPResult.violations`.
        """
        p_val = self._parameter(p)
        args: dict[str, Any] = {
            "p": p_val,
            "lbx": self._lbw,
            "ubx": self._ubw,
            "lbg": self._lbg,
            "ubg": self._ubg,
        }
        if warm_start is not None:
            if warm_start.w.size != self.n_w or warm_start.lam_g.size != self.n_g:
                raise ValueError("warm_start comes from a different transcription")
            solver = self._warm_start_solver()
            args.update(x0=warm_start.w, lam_x0=warm_start.lam_x, lam_g0=warm_start.lam_g)
        else:
            solver = self.solver
            args["x0"] = self._initial_point(guess if guess is not None else Guess())

        start = time.perf_counter()
        sol = solver(**args)
        solve_time = time.perf_counter() - start
        return self._result(solver, sol, p_val, solve_time)

    def _warm_start_solver(self) -> ca.Function:
        if self._warm_solver is None:
            start = time.perf_counter()
            self._warm_solver = self._nlpsol(self._warm_ipopt, "collocation_warm")
            self.warm_build_time_s = time.perf_counter() - start
        return self._warm_solver

    def _parameter(self, p: ArrayLike | None) -> FloatArray:
        n_p = self.ocp.n_p
        if p is None:
            if n_p:
                raise ValueError(f"the OCP has {n_p} parameters: pass p")
            return np.zeros(0)
        return _vector(p, n_p, 0.0, "p")

    def _initial_point(self, guess: Guess) -> FloatArray:
        ocp, N = self.ocp, self.method.N
        nx, nu = ocp.nx, ocp.nu
        T = guess.T if guess.T is not None else self._T_scale
        t_grid = np.linspace(0.0, T, N + 1)
        h = T / N
        # The stored collocation states (Radau's last one is the next grid state).
        tau = self.method.tau[1 : 1 + self._n_colloc]
        t_colloc = (t_grid[:-1, None] + h * tau[None, :]).ravel()

        if guess.x is None:
            start = self._x0 if self._x0 is not None else np.zeros(nx)
            x_grid = np.tile(np.clip(start, self._x_lb, self._x_ub)[:, None], (1, N + 1))
        else:
            x_grid = _sample(guess.x, t_grid, nx, "guess.x")
        if callable(guess.x):
            x_colloc = _sample(guess.x, t_colloc, nx, "guess.x")
        else:
            x_colloc = np.array([np.interp(t_colloc, t_grid, row) for row in x_grid]).reshape(
                nx, -1
            )
        if guess.u is None:
            u = np.tile(np.clip(np.zeros(nu), self._u_lb, self._u_ub)[:, None], (1, N))
        else:
            u = _sample(guess.u, t_grid[:-1] + 0.5 * h, nu, "guess.u")

        parts = [
            (x_grid / self._sx[:, None]).ravel(order="F"),
            (x_colloc / self._sx[:, None]).ravel(order="F"),
            (u / self._su[:, None]).ravel(order="F"),
        ]
        if ocp.free_time:
            parts.append(np.array([T / self._T_scale]))
        return np.concatenate(parts)

    def _unpack(self, w: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, float]:
        ocp, N, d = self.ocp, self.method.N, self.method.degree
        o = self._offsets
        x_grid = w[o[0] : o[1]].reshape(ocp.nx, N + 1, order="F")
        x_stored = w[o[1] : o[2]].reshape(ocp.nx * self._n_colloc, N, order="F")
        if self._n_colloc < d:  # Radau: the last collocation state is the next grid state
            x_stored = np.vstack([x_stored, x_grid[:, 1:]])
        x_colloc = x_stored.reshape(ocp.nx, N * d, order="F") * self._sx[:, None]
        x_grid = x_grid * self._sx[:, None]
        u = w[o[2] : o[3]].reshape(ocp.nu, N, order="F") * self._su[:, None]
        T = float(w[o[3]] * self._T_scale) if ocp.free_time else self._T_range[0]
        return x_grid, x_colloc, u, T

    def _result(
        self, solver: ca.Function, sol: dict[str, ca.DM], p: FloatArray, solve_time: float
    ) -> OCPResult:
        stats = dict(solver.stats())
        w = np.asarray(sol["x"], dtype=float).ravel()
        g = np.asarray(sol["g"], dtype=float).ravel()
        x_grid, x_colloc, u, T = self._unpack(w)
        N = self.method.N
        h = T / N
        t_grid = np.linspace(0.0, T, N + 1)
        t_colloc = (t_grid[:-1, None] + h * self.method.tau[None, 1:]).ravel()
        violations = _violations(g, self._lbg, self._ubg, self._g_rows, self.violation_tol)
        violations += _violations(w, self._lbw, self._ubw, self._w_rows, self.violation_tol)
        success = bool(stats.get("success", False))
        status = str(stats.get("return_status", "unknown"))
        cost = float(sol["f"])
        if success:
            message = f"{status}: cost {cost:.6g}, T {T:.6g}"
        elif violations:
            message = f"{status}: " + "; ".join(str(v) for v in violations)
        else:
            message = f"{status}: feasible within {self.violation_tol:g} but not optimal"
        return OCPResult(
            success=success,
            status=status,
            message=message,
            iterations=int(stats.get("iter_count", -1)),
            cost=cost,
            T=T,
            t_grid=t_grid,
            x_grid=x_grid,
            u=u,
            t_colloc=t_colloc,
            x_colloc=x_colloc,
            tau=self.method.tau,
            violations=violations,
            stats=stats,
            build_time_s=self.build_time_s,
            solve_time_s=solve_time,
            w=w,
            lam_x=np.asarray(sol["lam_x"], dtype=float).ravel(),
            lam_g=np.asarray(sol["lam_g"], dtype=float).ravel(),
            p=p,
        )


def _interval_derivatives(local: ca.Function) -> list[ca.Function]:
    r"""Gradient of the quadrature, Jacobian of the rows and Hessian of the Lagrangian.

    For one interval ``(z, p) -> (rows, quad)``:
    :math:`\nabla_z q`, :math:`\partial r / \partial z` and
    :math:`\nabla_z^2 (\lambda_f q + \lambda^\top r)`, formed symbolically.
    """
    sym = ca.SX if local.is_a("SXFunction") else ca.MX
    z, p = sym.sym("z", local.numel_in(0)), sym.sym("p", local.numel_in(1))
    lam_f, lam = sym.sym("lam_f"), sym.sym("lam", local.numel_out(0))
    rows, quad = local(z, p)
    hess = ca.hessian(lam_f * quad + ca.dot(lam, rows), z)[0]
    return [
        ca.Function("interval_grad", [z, p], [ca.gradient(quad, z)]),
        ca.Function("interval_jac", [z, p], [ca.jacobian(rows, z)]),
        ca.Function("interval_hess", [z, p, lam_f, lam], [hess]),
    ]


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


def _with_sx_or_mx(build: Callable[[type], ca.Function]) -> ca.Function:
    """``build(ca.SX)``, or ``build(ca.MX)`` if the user Functions cannot take SX."""
    # SX gives a faster, flatter graph; user Functions built from MX-only
    # operations cannot be called with SX, then fall back to MX.
    try:
        return build(ca.SX)
    except (RuntimeError, NotImplementedError):
        return build(ca.MX)


def _strip(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """IPOPT options without an optional ``ipopt.`` prefix."""
    return {k.removeprefix("ipopt."): v for k, v in (options or {}).items()}


def _sample(guess: TrajectoryGuess, t: FloatArray, n: int, name: str) -> FloatArray:
    """A guess as an ``(n, len(t))`` array: evaluated if callable, else broadcast."""
    if callable(guess):
        values = np.array([np.asarray(guess(float(ti)), dtype=float).reshape(-1) for ti in t])
        return values.T.reshape(n, t.size)
    arr = np.asarray(guess, dtype=float)
    if arr.ndim <= 1:
        return np.tile(_vector(arr, n, 0.0, name)[:, None], (1, t.size))
    if arr.shape != (n, t.size):
        raise ValueError(f"{name} must have shape {(n, t.size)}, got {arr.shape}")
    return arr


def _violations(
    values: FloatArray, lb: FloatArray, ub: FloatArray, rows: _Rows, tol: float
) -> list[Violation]:
    """Largest violation (physical units) per (group, index) above ``tol``."""
    excess = np.maximum(np.maximum(lb - values, values - ub), 0.0) * rows.scale
    excess = np.nan_to_num(excess, nan=np.inf)  # a NaN constraint counts as violated
    found = []
    for i in np.flatnonzero(excess > tol):
        found.append(
            (str(rows.group[i]), int(rows.index[i]), float(excess[i]), int(rows.interval[i]))
        )
    best: dict[tuple[str, int], tuple[float, int]] = {}
    for group, index, amount, interval in found:
        if (group, index) not in best or amount > best[(group, index)][0]:
            best[(group, index)] = (amount, interval)
    return [
        Violation(group, index, amount, None if interval < 0 else interval)
        for (group, index), (amount, interval) in sorted(best.items(), key=lambda kv: -kv[1][0])
    ]
