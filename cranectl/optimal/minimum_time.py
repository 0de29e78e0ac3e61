"""Minimum time, lexicographically: the shortest manoeuvre first, the usual cost second.

A free final time (``optimal.free_final_time``) used to be weighed against the peak-torque
and smoothness terms, so the optimiser traded seconds for smoothness and the "minimum"
time was not the minimum. Here:

1. *time first*: the same OCP with the cost ``T`` alone (plus a ``1e-6`` smoothness term
   that only regularises the otherwise non-unique controls) gives the shortest time
   ``T*`` under every constraint and the residual-sway bound;
2. *the rest second*: the file's cost with ``T ∈ [T*, T* (1 + tolerance)]``.

The bound the OCP enforces holds for the collocation model; the published figure is the
IDAS re-simulation's. When the re-simulated residual sway exceeds the bound, the bound is
tightened by the ratio (times 0.9) and both phases are solved again, at most
``max_rounds`` times (check and tighten): the reported commands meet the file's bound in
the re-simulation, and ``stats`` says with which OCP bound.
"""

from __future__ import annotations

import dataclasses

from ..errors import OCPError, ProblemError
from ..problem import Problem, bind
from .optimizer import OptimalResult, Optimizer

#: Phase 1's smoothness weight: a regulariser, not a trade-off.
_REGULARISER = 1e-6
#: Phase 1's IPOPT options under the file's: no stop at an "acceptable" point (on the
#: paper's crane the plain free-final-time solve stopped there at 14.73 s, 81 iterations,
#: above the minimum).
PHASE_1_IPOPT = {"acceptable_iter": 0, "max_iter": 3000}


def _with(problem: Problem, **changes) -> Problem:
    return problem.replace(optimal=dataclasses.replace(problem.optimal, **changes))


def shortest_time(
    problem: Problem, bound: float, verbose: bool = False, compile: bool = False
) -> OptimalResult:
    """Phase 1: the free-final-time OCP with the cost ``T`` alone (and a ``1e-6``
    smoothness regulariser) and the residual-sway bound ``bound``; its ``final_time`` is
    the shortest manoeuvre ``T*`` under every constraint. Raises :class:`OCPError`."""
    opt = problem.optimal
    time_only = dataclasses.replace(
        opt.weights, sway_rate=0.0, elastic=0.0, torque=0.0, peak_torque=0.0,
        smoothness=_REGULARISER, time=1.0,
    )  # fmt: skip
    ipopt = {**PHASE_1_IPOPT, **opt.ipopt}
    phase_1 = _with(problem, weights=time_only, residual_sway=bound, ipopt=ipopt)
    return Optimizer(bind(phase_1), verbose=verbose, compile=compile).solve()


def minimum_time(
    problem: Problem,
    verbose: bool = False,
    compile: bool = False,
    tolerance: float = 1e-3,
    max_rounds: int = 4,
) -> tuple[OptimalResult, Optimizer]:
    """The minimum-time manoeuvre of a free-final-time problem (see the module docstring).

    Returns the result of phase 2 of the last round (its ``stats`` hold ``minimum_time_s``,
    the OCP's residual-sway bound and every round) and the Optimizer that solved it.

    Raises
    ------
    ProblemError
        If the problem's final time is not free.
    OCPError
        If a phase fails, or no round meets the bound in the re-simulation.
    """
    opt = problem.optimal
    if opt is None or not opt.free_final_time:
        raise ProblemError("optimal.free_final_time", "is false; minimum time needs a free T")
    target, bound = opt.residual_sway, opt.residual_sway
    rounds = []
    for _ in range(max_rounds):
        T_star = shortest_time(problem, bound, verbose, compile).final_time
        second_problem = _with(
            problem,
            residual_sway=bound,
            min_final_time=T_star,
            final_time=T_star * (1 + tolerance),
        )
        optimizer = Optimizer(bind(second_problem), verbose=verbose, compile=compile)
        result = optimizer.solve()
        measured = result.metrics["residual_sway_rad"]
        rounds.append(
            {"ocp_residual_sway_bound_rad": bound, "minimum_time_s": T_star,
             "final_time_s": result.final_time, "resimulated_residual_sway_rad": measured}
        )  # fmt: skip
        if measured <= target:
            stats = {
                "minimum_time_s": T_star,
                "lexicographic_tolerance": tolerance,
                "ocp_residual_sway_bound_rad": bound,
                "rounds": rounds,
            }
            return dataclasses.replace(result, stats={**result.stats, **stats}), optimizer
        bound *= 0.9 * target / measured
    last = rounds[-1]
    raise OCPError(
        f"no minimum-time manoeuvre met optimal.residual_sway = {target:g} rad in the "
        f"re-simulation after {max_rounds} rounds of tightening the OCP's bound (last: "
        f"{last['resimulated_residual_sway_rad']:.3g} rad at bound "
        f"{last['ocp_residual_sway_bound_rad']:.3g} rad)"
    )
