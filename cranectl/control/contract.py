"""The controller contract every closed-loop controller implements, and its step record.

A controller (the IPOPT MPC of :mod:`.mpc`, the real-time MPC of :mod:`.rti_mpc`, the LQR of
:mod:`.lqr`) is driven by the one loop of :mod:`.loop`, sample by sample (like scipy's
``OdeSolver`` under ``solve_ivp``):

* ``start(estimate)``: once, at the first estimate (a cold start; untimed);
* ``step(t, estimate) -> (w, StepRecord)``: the **timed** step at sample ``t``: the rates
  ``w`` [Hz/s] to apply over ``[t, t + T_s)`` from the filter's :class:`~.estimator.Estimate`;
  on a failure the controller applies its fallback itself (``record.fallback``);
* ``reject(t) -> w``: the step came too late (it overran the sample time): discard its
  plan and return the fallback's rates for ``t``;
* ``prepare(t_next, predicted) -> seconds``: after ``w`` is applied, while the plant moves:
  work for the next sample that needs no measurement (the real-time iteration's shift and
  linearisation), from the filter's prediction; returns its wall time.

Each controller has ``model`` (the model it plans on, which the filter runs on too).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .estimator import Estimate


@dataclass(frozen=True)
class StepRecord:
    """One control step: what was solved and what was applied.

    Attributes
    ----------
    t
        Sample time [s].
    solve_time_s
        The solver's own wall time [s] (the loop times the whole step apart).
    iterations
        Solver iterations (IPOPT's, the QP's; 0 for a gain).
    success, status
        Whether the step's problem was solved, and the solver's word for it.
    fallback
        Whether the applied rates are the fallback's (a failure, a forced failure, an overrun).
    cost
        The step's cost (``nan`` if none).
    """

    t: float
    solve_time_s: float
    iterations: int
    success: bool
    status: str
    fallback: bool
    cost: float


@runtime_checkable
class Controller(Protocol):
    """The contract of the module docstring."""

    model: object

    def start(self, estimate: Estimate) -> None: ...

    def step(self, t: float, estimate: Estimate) -> tuple[np.ndarray, StepRecord]: ...

    def reject(self, t: float) -> np.ndarray: ...

    def prepare(self, t_next: float, predicted: Estimate) -> float: ...
