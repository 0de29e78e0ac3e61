"""The robust start-up: one set of converter commands optimised for several cranes at once.

``optimal.robust`` names the scenario cranes (rope length and load mass off by given
fractions, :class:`cranectl.problem.schema.Robust`): the nominal crane and ``scenarios``
cranes evenly spaced on the diagonal from (low rope, low mass) to (high rope, high mass),
then, with ``slip`` given, ``scenarios`` cranes whose slewing motor's critical slip is off
(:meth:`~cranectl.problem.schema.Motor.with_slip_error`), the nominal counted once. Each
scenario is the crane OCP of :func:`~.statement.build_crane_ocp` for that crane (built once,
with its scales), started from that crane's own initial state under the *nominal* initial
converter references (the commands are one and the same; a slip scenario's motor holds its
crane under them only creeping, :func:`cranectl.problem.setup.under_references`);
:func:`cranectl.transcription.scenarios.stack_scenarios` shares the reference rates
among them. The nominal crane must end on its steady motion, and every scenario crane with
its residual sway amplitude bounded by ``optimal.residual_sway`` and its column-speed
error at T held to what leaves a share of that as sway after T
(:func:`~.terminal.terminal_conditions`); the cost is the scenarios' mean. Asking the
other cranes to be steady at T as well (drive speeds, spring deflection) over-constrains
the shared commands: measured, IPOPT stalls in restoration or at ``max_iter`` from any
guess and even at a quarter of the ranges; with the sway bounds alone the paper's robust
start-up solves by continuation (4 warm-started solves). The
commands are then re-simulated on the nominal crane (the problem's).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..errors import OCPError, ProblemError
from ..problem import Problem, Setup, bind
from ..problem.setup import under_references
from ..transcription import Guess, OCPResult, Transcription
from ..transcription.scenarios import stack_scenarios
from .blocks import REFERENCES
from .guess import simulated_guess
from .optimizer import (
    CRANE_WARM_START,
    OptimalResult,
    Optimizer,
    _default_threads,
    resimulated,
)
from .statement import CraneOCP, build_crane_ocp, numeric_parameters

#: The stacked problem stalls near its optimum (measured at 24 s, N = 100: primal
#: infeasibility 3e-7 from iteration ~140 on, dual 0.2, steps cut by the line search for
#: 700 more iterations): an acceptable point is what IPOPT can give.
#: Fractions of the file's error ranges solved in turn (continuation).
CONTINUATION = (0.25, 0.5, 0.75, 1.0)
ROBUST_IPOPT = {"max_iter": 600, "tol": 1e-8, "acceptable_tol": 1e-4, "acceptable_iter": 10}


def scenario_problems(problem: Problem, spread: float = 1.0) -> list[Problem]:
    """The nominal crane first, then the other scenario cranes (see the module docstring);
    ``spread`` scales the error ranges (the continuation of :class:`RobustOptimizer`)."""
    opt = problem.optimal
    if opt is None or opt.robust is None:
        raise ProblemError("optimal.robust", "missing: no scenario cranes are given")
    if opt.kind != "startup" or opt.free_final_time:
        raise ProblemError(
            "optimal.robust",
            "is set, but a robust OCP is offered for a fixed-time start-up only (a braking "
            "crane ends on references that depend on its load)",
        )
    rob = opt.robust
    n = int(rob.scenarios)
    if n < 2:
        raise ProblemError("optimal.robust.scenarios", f"is {n}; need at least 2 scenarios")
    for name, (lo, hi) in (("rope_length", rob.rope_length), ("mass", rob.mass),
                           ("slip", rob.slip)):  # fmt: skip
        if lo <= -1:
            raise ProblemError(f"optimal.robust.{name}", f"is [{lo:g}, {hi:g}]; need errors > -1")
    cranes = [problem]  # the nominal first: its commands are re-simulated and reported
    for s in np.linspace(0.0, 1.0, n):
        rope = spread * (rob.rope_length[0] + s * (rob.rope_length[1] - rob.rope_length[0]))
        mass = spread * (rob.mass[0] + s * (rob.mass[1] - rob.mass[0]))
        if np.isclose(rope, 0.0) and np.isclose(mass, 0.0):
            continue  # the nominal crane, already there
        crane = dataclasses.replace(problem.crane, m=problem.crane.m * (1 + mass))
        initial = dataclasses.replace(problem.initial, u0=problem.initial.u0 * (1 + rope))
        cranes.append(problem.replace(crane=crane, initial=initial))
    if rob.slip != (0.0, 0.0):  # the slewing motor's slip: an axis of its own
        for e in spread * np.linspace(rob.slip[0], rob.slip[1], n):
            if np.isclose(e, 0.0):
                continue
            try:
                slew = problem.motors.slew.with_slip_error(float(e))
            except ValueError as exc:
                raise ProblemError("optimal.robust.slip", str(exc)) from None
            motors = dataclasses.replace(problem.motors, slew=slew)
            cranes.append(problem.replace(motors=motors))
    return cranes


def _scenario_ocps(setups: list[Setup]) -> list[CraneOCP]:
    """The nominal crane ends on its steady motion with its residual sway bounded; the
    others, following its commands, only with their residual sway bounded."""
    return [build_crane_ocp(s, bounded_sway=True, sway_only=k > 0) for k, s in enumerate(setups)]


class RobustOptimizer:
    """The stacked scenario OCP of one problem, built once (the counterpart of
    :class:`~.optimizer.Optimizer`): the continuation changes only the parameters."""

    def __init__(
        self,
        setup: Setup,
        verbose: bool = False,
        compile: bool = False,
        nominal: OCPResult | None = None,
    ):
        start = time.perf_counter()
        self.setup = setup
        self.problem = problem = self.setup.problem
        self.scenarios = scenario_problems(problem)
        setups = [self.setup, *(bind(s) for s in self.scenarios[1:])]
        self._f0 = self.setup.f0  # the nominal references at t = 0: the commands are shared
        self.cocps = _scenario_ocps(setups)
        self.parameters = self._stacked_parameters(setups)
        # Each scenario's guess: its crane simulated under the nominal optimal references
        # (the shared commands' natural start; ramps leave IPOPT far from feasible).
        if nominal is None:  # a caller that solved the nominal OCP already passes it
            nominal = Optimizer(self.setup, verbose=False).solve().solution
        refs = np.vstack([self.cocps[0].sample(nominal, n) for n in REFERENCES])
        coords = self.cocps[0].variables.coords
        guesses = [
            simulated_guess(under_references(s, self._f0), nominal.t_grid, refs, coords)
            for s in setups
        ]
        self.guess = Guess(x=np.vstack([g.x for g in guesses]), u=guesses[0].u, T=guesses[0].T)
        opt = problem.optimal
        self.transcription = Transcription(
            stack_scenarios([c.ocp for c in self.cocps]),
            self.cocps[0].method,
            {**ROBUST_IPOPT, **opt.ipopt},
            verbose=verbose,
            warm_start_options=CRANE_WARM_START,
            parallel=_default_threads(),
            compile=compile,
        )
        self.build_time_s = time.perf_counter() - start
        self.continuation: list[tuple[float, str, int]] = []

    def _stacked_parameters(self, setups: list[Setup]) -> np.ndarray:
        """``P`` of every scenario, with the nominal initial references (shared commands)."""
        fields = self.cocps[0].fields
        shared = [under_references(s, self._f0) for s in setups]
        return np.concatenate([numeric_parameters(s, fields) for s in shared])

    def solve(self) -> OptimalResult:
        """Solve the stacked OCP and re-simulate the shared commands on the nominal crane.

        By continuation (:data:`CONTINUATION`): the scenario spread grows from a quarter of
        the file's ranges to all of it, each solve warm-started from the one before; the
        parameters change, the NLP is not rebuilt.
        """
        sol, self.continuation = None, []
        for spread in CONTINUATION:
            if spread == 1.0:
                p = self.parameters
            else:
                cranes = scenario_problems(self.problem, spread)
                p = self._stacked_parameters([self.setup, *(bind(c) for c in cranes[1:])])
            sol = self.transcription.solve(
                p=p, guess=self.guess if sol is None else None, warm_start=sol
            )
            self.continuation.append((spread, sol.status, sol.iterations))
            if not sol.success:
                break
        nominal = self.cocps[0]
        if not sol.success:
            nx = nominal.ocp.nx
            worst = "; ".join(
                f"scenario {v.index // nx}: {nominal.row_name(v.group, v.index % nx)} violated "
                f"by {v.max_violation:.3g}"
                if v.group in ("x_bound", "dynamics") else str(v)
                for v in sol.violations[:4]
            )  # fmt: skip
            raise OCPError(
                f"the robust optimal control problem ({len(self.scenarios)} scenario cranes) "
                f"was not solved: IPOPT says {sol.status} after {sol.iterations} iterations "
                f"(continuation over the spread: {self.continuation}). "
                f"{worst or 'No constraint violated'}. A longer optimal.final_time or narrower "
                "optimal.robust ranges give the shared commands more room"
            )
        return resimulated(
            self.setup,
            nominal,
            sol,
            self.build_time_s,
            stats={"scenarios": len(self.scenarios), "continuation": self.continuation},
        )
