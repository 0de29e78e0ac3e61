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

import numpy as np

from ..errors import CraneError, OCPError
from ..io import INTERRUPTS
from ..model import drives
from ..problem import Problem
from ..problem.parameters import motor_parameters
from .optimizer import OptimalResult

#: A limit binds where its signal is within this fraction of the limit.
BINDING = 0.01


def shortest_feasible(problem: Problem) -> OptimalResult | None:
    """The minimum-time manoeuvre of ``problem`` under its limits: phase 1 of the
    lexicographic minimum-time solve (:func:`cranectl.optimal.minimum_time.shortest_time`),
    the final time searched up to ``max(2 T, T + 3 pendulum periods)``; ``None`` if none is
    found (or the problem is not a start-up or braking)."""
    from .minimum_time import shortest_time

    opt = problem.optimal
    if opt is None or opt.kind not in ("startup", "braking"):
        return None
    upper = max(2.0 * opt.final_time, opt.final_time + 3 * problem.pendulum_period)
    free = dataclasses.replace(
        opt,
        free_final_time=True,
        final_time=upper,
        min_final_time=min(opt.min_final_time, 0.5 * opt.final_time),
        # the stage-wise solvers (HPIPM, Fatrop) cannot carry the free final time's column
        solver="ipopt" if opt.solver in ("sqp", "fatrop") else opt.solver,
    )
    try:
        return shortest_time(problem.replace(optimal=free), opt.residual_sway)
    except (CraneError, RuntimeError):  # a hint that cannot be found is no hint, not a crash
        return None


def shortest_feasible_time(problem: Problem) -> float | None:
    """The final time of :func:`shortest_feasible` (None where there is none)."""
    result = shortest_feasible(problem)
    return None if result is None else result.final_time


#: Limit key of ``optimal.limits`` -> (engineering words, unit).
LIMIT_WORDS = {
    "frequency_rate": ("the converters' frequency rate", "Hz/s"),
    "torque_rate_slew": ("the slewing torque rate", "N·m/s"),
    "torque_rate_hoist": ("the hoist torque rate", "N·m/s"),
    "slip_margin": ("the motors' slip on the stable Kloss branch", "of the critical slip"),
    "sway": ("the sway", "rad"),
    "slew_speed": ("the column speed", "rad/s"),
    "elastic_torque_slew": ("the slewing elastic torque", "N·m"),
}


def _limited_signals(tr, keep, problem: Problem) -> dict[str, np.ndarray]:
    """Limit key -> the re-simulated signal it bounds, on ``[0, T]`` (``keep``)."""
    t = tr.t[keep]

    def rate(name: str) -> np.ndarray:
        return np.abs(np.gradient(tr[name][keep], t))

    slips = [
        np.abs(drives.slip_ratio(tr[f][keep], tr[w][keep], motor_parameters(m)))
        for f, w, m in (("f1", "alpha_dot", problem.motors.slew),
                        ("f2", "beta_dot", problem.motors.hoist))
    ]  # fmt: skip
    return {
        "frequency_rate": np.maximum(rate("f1"), rate("f2")),
        "torque_rate_slew": rate("M1"),
        "torque_rate_hoist": rate("M2"),
        "slip_margin": np.maximum(*slips),
        "sway": tr["nu"][keep],
        "slew_speed": np.abs(tr["phi_dot"][keep]),
        "elastic_torque_slew": np.abs(tr["M_el1"][keep]),
    }


def binding_limits(result: OptimalResult, problem: Problem) -> list[str]:
    """The limits of ``optimal.limits`` that bind in ``result``'s manoeuvre, in engineering
    words with the share of ``[0, T]`` where the re-simulated signal is within 1 % of the
    limit, most binding first (what a shorter manoeuvre would have to relax)."""
    tr, lim = result.trajectory, problem.optimal.limits
    keep = tr.t <= result.final_time + 1e-9
    found = []
    for key, signal in _limited_signals(tr, keep, problem).items():
        limit = getattr(lim, key)
        share = 0.0 if limit is None else float(np.mean(signal >= (1 - BINDING) * limit))
        if share > 0:
            words, unit = LIMIT_WORDS[key]
            found.append((share, f"{words} ({limit:g} {unit}) for {share:.0%} of it"))
    return [text for _, text in sorted(found, reverse=True)]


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
        raise OCPError(f"{exc}.{infeasible_hint(problem)}", status=exc.status) from None


def infeasible_hint(problem: Problem) -> str:
    """One sentence for the failure message of an infeasible fixed-time manoeuvre."""
    opt = problem.optimal
    if opt is None or opt.free_final_time or opt.kind not in ("startup", "braking"):
        return ""
    result = shortest_feasible(problem)
    T = None if result is None else result.final_time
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
    binding = binding_limits(result, problem)
    what = f"; what binds there: {'; '.join(binding[:3])}" if binding else ""
    return (
        f" The shortest {word} under these limits takes {T:.2f} s (minimum-time solve, end "
        f"sway ≤ {opt.residual_sway:g} rad){what}. Try --set optimal.free_final_time=true "
        f"(that minimum), or a fixed --set optimal.final_time={_ceil(T)} or longer (a fixed "
        "time ends with the load exactly at rest, which takes a little longer), or relax "
        "what binds."
    )


def _ceil(T: float) -> str:
    """``T`` rounded up to a tenth of a second, as text."""
    return f"{-(-round(T * 10, 6) // 1) / 10:g}"
