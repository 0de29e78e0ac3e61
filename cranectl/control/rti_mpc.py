r"""The MPC step by real-time iteration on the control model, with its fallback.

Per sample ``t_k`` (interval length = sample time, so the plan shifts by one stage):

* after ``w_k`` is applied (while the plant moves): :meth:`RtiController.prepare` shifts
  the iterate (primal and dual values one stage earlier) and linearises it for the next
  sample's parameters: the reference knots at ``t_{k+1}`` and the disturbance the
  estimator predicts;
* at ``t_{k+1}`` (the controller's step, timed): the estimator's update, then
  :meth:`RtiController.step` with the estimate: the QP, and the first rates.

A failed QP leaves the iterate at the shifted plan, whose first rates are applied (the
fallback); a step that overran the sample time (``realtime``) is rejected the same way
(:meth:`RtiController.reject` restores the shifted plan). Implements
:class:`~.contract.Controller`.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..optimal.receding import build_horizon_ocp
from ..problem import Setup, bind
from ..problem.mpc_schema import Mpc
from ..transcription import RealTimeIteration
from .contract import StepRecord
from .estimator import Estimate
from .reference import Reference
from .steady import SteadyMotion


class RtiController:
    """The RTI controller of the module docstring.

    Parameters
    ----------
    setup
        The controller's bound problem (limits, weights, nominal parameters).
    model
        The control model.
    settings, reference, horizon
        The ``mpc:`` section, what to track, the horizon [s].
    fail_steps
        Step indices whose QP is treated as failed (to test the fallback).
    """

    def __init__(self, setup: Setup, model, settings: Mpc, reference: Reference,
                 horizon: float, fail_steps: frozenset[int] = frozenset()):  # fmt: skip
        self.setup, self.model, self.reference = setup, model, reference
        self.layout = build_horizon_ocp(
            bind(setup.problem, model=model.kind), settings, horizon, "rti",
            reference.track_frequencies, sway_reference=True,
        )  # fmt: skip
        self.steady = SteadyMotion(model)
        self._shift_nominal: np.ndarray | None = None
        # The initial-value embedding: the feedback fixes the first state, not a row.
        ocp = dataclasses.replace(self.layout.ocp, initial=None)
        lsq = self.layout.statement.least_squares
        self.rti = RealTimeIteration(ocp, self.layout.method, lsq, compile=bool(settings.compile))
        self.fail_steps = fail_steps
        self._offsets = np.linspace(0.0, self.layout.horizon, self.layout.N + 1)
        self._k = 0
        self._saved: tuple | None = None
        self.preparation_s = 0.0

    def parameters(self, t: float, est: Estimate) -> np.ndarray:
        """``P`` at time ``t`` for the estimate's disturbance and parameters."""
        knots = self.reference.knots(t, self._offsets)
        sway = self._sway_knots(t, est)
        return self.layout.parameters(est.p, est.X, est.d, np.vstack([knots, sway]))

    def _sway_knots(self, t: float, est: Estimate) -> np.ndarray:
        """The sway to hold the load at, ``(ν_r, ν_t, ν̇_r, ν̇_t)`` per knot: the model's own
        steady motion at the commanded speeds under the estimated wind and load
        (:class:`~.steady.SteadyMotion`); with a planned motion, the plan's sway moved by
        as much as the estimate moves the final steady sway."""
        ref = self.reference
        n = self._offsets.size
        if ref.sway is None:
            speeds = ref.knots(t, self._offsets[:1])[:2, 0]
            nu = self.steady.sway(self.steady.target(speeds, est), est)
            return np.vstack([np.tile(nu[:, None], (1, n)), np.zeros((2, n))])
        final = ref.values[:2, -1]
        if self._shift_nominal is None:
            calm = Estimate(est.x, est.f, np.zeros_like(est.d), self.setup.p)
            self._shift_nominal = self.steady.sway(self.steady.target(final, calm), calm)
        shift = self.steady.sway(self.steady.target(final, est), est) - self._shift_nominal
        knots = ref.sway_knots(t, self._offsets)
        knots[:2] += shift[:, None]
        return knots

    def start(self, est: Estimate, iterations: int = 10) -> None:
        """A cold start at the first estimate: the constant guess, iterated to convergence."""
        Y0 = np.append(est.X, 0.0)  # the clock starts at 0
        self.rti.initialise(self.layout.initial_guess(est.X, self.model.coordinates(est.p)))
        P = self.parameters(0.0, est)
        for _ in range(iterations):
            step = self.rti.step(Y0, P)
            if not step.success or step.step_norm < 1e-9:
                break
        self._prepare(0.0, est, shift=False)

    def prepare(self, t_next: float, predicted: Estimate) -> float:
        """Shift and linearise for the sample at ``t_next``; return the wall time."""
        return self._prepare(t_next, predicted, shift=True)

    def _prepare(self, t: float, est: Estimate, shift: bool) -> float:
        start = time.perf_counter()
        P = self.parameters(t, est)
        if shift:
            # The appended interval holds the references (zero rates, no slack): repeating
            # the last rates ramps the plan's tail out of the motors' stable branch.
            self.rti.shift(P, u_last=np.zeros(3))
        self.rti.prepare(P)
        self._saved = (self.rti.w.copy(), self.rti.lam_a.copy(), self.rti.lam_x.copy())
        self.preparation_s = time.perf_counter() - start
        return self.preparation_s

    def step(self, t: float, est: Estimate) -> tuple[np.ndarray, StepRecord]:
        """The rates [Hz/s] from the estimate at ``t``, and the record."""
        step = self.rti.feedback(np.append(est.X, 0.0))
        ok = step.success and self._k not in self.fail_steps
        if step.success and not ok:  # a forced failure: back to the shifted plan
            self._restore()
        self._k += 1
        record = StepRecord(t, step.feedback_s, step.qp_iterations, ok, step.status,
                            not ok, step.cost)  # fmt: skip
        return self.rti.first_control()[:2].copy(), record

    def reject(self, t: float) -> np.ndarray:
        """Discard this step's QP step (it came too late): the shifted plan's first rates."""
        self._restore()
        return self.rti.first_control()[:2].copy()

    def _restore(self) -> None:
        w, lam_a, lam_x = self._saved
        self.rti.w, self.rti.lam_a, self.rti.lam_x = w.copy(), lam_a.copy(), lam_x.copy()
