r"""Direct collocation and multiple shooting of optimal control problems (model agnostic).

Solver backends: IPOPT, Fatrop and an SQP (:mod:`.solvers`); multiple shooting:
:mod:`.shooting` and :class:`MultipleShooting`; the real-time iteration on it (Gauss-Newton
QP per sample, preparation / feedback, shifted warm start): :mod:`.rti`.

Layer rule: knows no crane; imports only :mod:`cranectl.compiled` outside itself.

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

from .layout import Layout
from .result import OCPResult, Violation
from .rti import RealTimeIteration, RtiStep
from .rti_qp import LeastSquares, half_squares
from .schemes import TRANSCRIPTIONS, Collocation, MultipleShooting
from .solvers import DEFAULT_IPOPT_OPTIONS, SOLVERS, WARM_START_OPTIONS
from .statement import OCP, ControlRate, Guess
from .transcription import Transcription

__all__ = [
    "DEFAULT_IPOPT_OPTIONS",
    "TRANSCRIPTIONS",
    "OCP",
    "SOLVERS",
    "WARM_START_OPTIONS",
    "Collocation",
    "ControlRate",
    "Guess",
    "Layout",
    "LeastSquares",
    "MultipleShooting",
    "OCPResult",
    "RealTimeIteration",
    "RtiStep",
    "Transcription",
    "Violation",
    "half_squares",
]
