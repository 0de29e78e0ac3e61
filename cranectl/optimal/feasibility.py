"""Guidance after an infeasible manoeuvre: the shortest one the crane can make.

A start-up or braking that is infeasible at its final time is usually too short: the
load's pendulum must be brought to rest relative to the column, which takes most of a
period on top of the acceleration, within the motors' stable torque range. A
free-final-time solve of the same problem (same limits, the end's sway bound
``optimal.residual_sway``) finds the shortest time that works.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TypeVar

from ..errors import CraneError, OCPError
from ..io import INTERRUPTS
from ..problem import Problem
from .optimizer import Optimizer


def shortest_feasible_time(problem: Problem) -> float | None:
    """The minimum final time of ``problem``'s start-up or braking under its limits, by a
    free-final-time solve searching up to ``max(2 T, T + 3 pendulum periods)``; ``None``
    if none is found (or the problem is not a start-up or braking)."""
    opt = problem.optimal
    if opt is None or opt.kind not in ("startup", "braking"):
        return None
    upper = max(2.0 * opt.final_time, opt.final_time + 3 * problem.pendulum_period)
    free = dataclasses.replace(
        opt,
        free_final_time=True,
        final_time=upper,
        min_final_time=min(opt.min_final_time, 0.5 * opt.final_time),
    )
    try:
        return Optimizer(problem.replace(optimal=free), verbose=False).solve().final_time
    except CraneError:
        return None


R = TypeVar("R")


def with_hint(problem: Problem, solve: Callable[[], R], say: Callable[[str], None]) -> R:
    """``solve()``; if it raises :class:`OCPError`, the same error with
    :func:`infeasible_hint` appended (``say`` announces the extra solve)."""
    try:
        return solve()
    except OCPError as exc:
        # Ctrl-C stops IPOPT with an error too: that is an interrupt, not an infeasibility
        if problem.optimal is None or problem.optimal.free_final_time or INTERRUPTS.requested:
            raise
        say("the optimal control problem failed; looking for the shortest feasible time ...")
        raise OCPError(f"{exc}.{infeasible_hint(problem)}") from None


def infeasible_hint(problem: Problem) -> str:
    """One sentence for the failure message of an infeasible fixed-time manoeuvre."""
    opt = problem.optimal
    if opt is None or opt.free_final_time or opt.kind not in ("startup", "braking"):
        return ""
    T = shortest_feasible_time(problem)
    upper = max(2.0 * opt.final_time, opt.final_time + 3 * problem.pendulum_period)
    word = {"startup": "start-up"}.get(opt.kind, opt.kind)
    if T is None:
        return (
            f" No {word} of this crane up to {upper:.3g} s satisfies these limits "
            "(free-final-time solve): relax optimal.limits or check the crane's data."
        )
    if T <= opt.final_time:
        return (
            f" A free-final-time solve finds a {word} of {T:.1f} s under the same limits: "
            "the fixed-time problem may need another start (optimal.collocation.intervals)."
        )
    return (
        f" The shortest {word} under these limits takes {T:.1f} s (free-final-time "
        f"solve, end sway ≤ {opt.residual_sway:g} rad): try --set "
        f"optimal.final_time={_ceil(T)} or longer."
    )


def _ceil(T: float) -> str:
    """``T`` rounded up to a tenth of a second, as text."""
    return f"{-(-round(T * 10, 6) // 1) / 10:g}"
