"""The MPC step: a warm-started IPOPT re-solve of the horizon's OCP, with a fallback.

Every step solves the receding-horizon collocation OCP (:mod:`cranectl.optimal.horizon`, the
crane statement's receding-horizon role) from the estimated state, warm-started
from the previous step's primal and dual point (moved by the whole intervals elapsed,
:func:`cranectl.transcription.layout.shift_intervals`). IPOPT on the collocation NLP is the
backend that works on this crane (the fast-solver issue: SQP/HPIPM and the real-time
iteration need multiple shooting, refused here because explicit RK4 is unstable on the
rope's |λ| ≈ 1214 1/s mode). If a solve fails, or (``realtime``) the step overruns the
sample time, the controller applies the previous plan, shifted to the present, and says so
in the step's record. Implements :class:`~.contract.Controller` (no preparation phase).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..optimal import CRANE_WARM_START
from ..optimal.blocks import RATES
from ..optimal.receding import build_horizon_ocp
from ..problem import Setup
from ..problem.mpc_schema import Mpc
from ..transcription import OCPResult, Transcription
from ..transcription.layout import shift_intervals
from .contract import StepRecord
from .estimator import Estimate
from .reference import Reference


@dataclass
class _Plan:
    result: OCPResult
    t0: float


class MpcController:
    """The receding-horizon controller on the controller's model.

    Parameters
    ----------
    setup
        The controller's bound problem (its ``optimal.limits`` are the path constraints).
    settings
        The ``mpc:`` section.
    reference
        What to track.
    horizon
        Prediction horizon [s].
    fail_steps
        Step indices whose solve is treated as failed (to test the fallback).
    threads
        Threads evaluating the intervals' derivatives.
    """

    def __init__(
        self,
        setup: Setup,
        settings: Mpc,
        reference: Reference,
        horizon: float,
        fail_steps: frozenset[int] = frozenset(),
        threads: int = 1,
    ):
        self.setup, self.settings, self.reference = setup, settings, reference
        self.model = setup.model
        self.grid = build_horizon_ocp(
            setup, settings, horizon, "ipopt", reference.track_frequencies,
            sway_reference=reference.sway is not None,
        )  # fmt: skip
        ocp, method = self.grid.ocp, self.grid.method
        options = {"max_iter": int(settings.max_iter), "tol": 1e-6, "acceptable_tol": 1e-4}
        self.transcription = Transcription(
            ocp,
            method,
            options,
            verbose=False,
            warm_start_options=CRANE_WARM_START,
            parallel=threads,
            compile=settings.compile,
        )
        self.fail_steps = fail_steps
        self.plan: _Plan | None = None
        self._warm: _Plan | None = None
        self._previous: _Plan | None = None
        self._offsets = np.linspace(0.0, self.grid.horizon, self.grid.N + 1)
        self._k = 0
        self._rates = slice(0, len(RATES))  # the controls are (f1_dot, f2_dot, slack)

    def parameters(self, t: float, est: Estimate) -> np.ndarray:
        """The OCP's ``P`` for the estimate at time ``t``."""
        knots = self.reference.knots(t, self._offsets)
        if self.grid.sway_reference:
            knots = np.vstack([knots, self.reference.sway_knots(t, self._offsets)])
        return self.grid.parameters(est.p, est.X, est.d, knots)

    def start(self, estimate: Estimate) -> None:
        """Nothing to do: the first step starts cold from a constant guess."""

    def prepare(self, t_next: float, predicted: Estimate) -> float:
        """Nothing to prepare (a full re-solve needs the measurement)."""
        return 0.0

    def step(self, t: float, est: Estimate) -> tuple[np.ndarray, StepRecord]:
        """The reference rates [Hz/s] to apply from ``t`` on, and the step's record."""
        P = self.parameters(t, est)
        self._previous = self.plan
        if self._warm is None:
            guess = self.grid.initial_guess(est.X, self.model.coordinates(est.p))
            sol = self.transcription.solve(P, guess=guess)
        else:
            shifts = int(math.floor((t - self._warm.t0) / self.grid.h + 1e-9))
            warm = self._warm.result
            for _ in range(min(shifts, self.grid.N)):
                warm = _with_w(warm, shift_intervals(self.transcription.layout, warm.w))
            sol = self.transcription.solve(P, warm_start=warm)
        ok = sol.success and self._k not in self.fail_steps
        self._k += 1
        if ok:
            self._warm = self.plan = _Plan(sol, t)
        elif sol.success:
            self._warm = _Plan(sol, t)
        record = StepRecord(
            t, sol.solve_time_s, sol.iterations, ok, sol.status, not ok, float(sol.cost)
        )
        return (self.rate(t) if self.plan else np.zeros(2)), record

    def rate(self, t: float) -> np.ndarray:
        """The current plan's reference rates at time ``t`` (held references past its end)."""
        if self.plan is None:
            return np.zeros(2)
        k = int(math.floor((t - self.plan.t0) / self.grid.h + 1e-9))
        if k >= self.grid.N:
            return np.zeros(2)
        return np.asarray(self.plan.result.u)[self._rates, k].copy()

    def reject(self, t: float) -> np.ndarray:
        """Discard this step's plan (it came too late), keep the previous, return its rate."""
        self.plan = self._previous
        return self.rate(t)


def _with_w(result: OCPResult, w: np.ndarray) -> OCPResult:
    """``result`` with another primal point (for a shifted warm start)."""
    return dataclasses.replace(result, w=w)
