"""Cross-field rules of a problem file that need no model."""

from __future__ import annotations

import math
import warnings

from ..errors import ProblemError
from .messages import describe
from .schema import Motor, Motors, Optimal, Problem


def check_physics(p: Problem) -> None:
    """Cross-field conditions no single field can express (no model needed)."""
    for name in ("slew", "hoist"):
        _check_motor(p.motors, name)
    c, u0 = p.crane, p.initial.u0
    # The rope's unstretched length beta r = n u - m g/(n C2) must stay positive once it
    # carries the load: the static stretch has to be shorter than the rope.
    stretch = c.m * c.g / (c.n * c.C2)
    if stretch >= c.n * u0:
        raise ProblemError(
            "initial.u0",
            f"is {u0:g} m; the rope (n u0 = {c.n * u0:.4g} m of it) is not longer than its "
            f"static stretch m g/(n C2) = {stretch:.4g} m (crane.m, crane.n, crane.C2): "
            "expected a longer rope or a stiffer one",
        )
    _check_rope(p)
    recalibrate = calibration_warning(p)
    if recalibrate:
        warnings.warn(recalibrate, stacklevel=4)
    s = p.simulation
    if s.dt > s.t_end:
        raise ProblemError("simulation.dt", f"is {s.dt:g} s; must not exceed t_end = {s.t_end:g} s")
    if s.rtol >= 1:
        raise ProblemError("simulation.rtol", f"is {s.rtol:g}; expected a relative tolerance < 1")
    if p.initial.state == "steady":
        _check_steady_possible(p)
    if p.optimal is not None:
        _check_optimal(p, p.optimal)


def _check_motor(motors: Motors, name: str) -> None:
    m: Motor = getattr(motors, name)
    key = f"motors.{name}"
    if m.omega_n >= m.omega_0:
        raise ProblemError(
            f"{key}.omega_n",
            f"is {m.omega_n:g} rad/s; must be below omega_0 = {m.omega_0:g} rad/s "
            "(an induction motor runs below synchronous speed)",
        )
    if m.M_cr <= m.M_n:
        raise ProblemError(
            f"{key}.M_cr",
            f"is {m.M_cr:g} N m; must exceed M_n = {m.M_n:g} N m (overload ratio "
            "lambda = M_cr/M_n > 1)",
        )
    if m.control == "speed" and m.torque_limit * m.M_n >= m.M_cr:
        raise ProblemError(
            f"{key}.torque_limit",
            f"is {m.torque_limit:g} (x M_n = {m.torque_limit * m.M_n:g} N m); a speed loop's "
            f"torque limit must stay below the breakdown torque M_cr = {m.M_cr:g} N m",
        )
    if m.overload is not None:
        if m.overload <= 1:
            raise ProblemError(
                f"{key}.overload", f"is {m.overload:g}; the overload ratio lambda must be > 1"
            )
        ratio = m.M_cr / m.M_n
        # critical_slip_from: overload is a deliberate choice (the paper's printed λ), not
        # a slip of the pen: only an overload the file sets and the model ignores warns
        if abs(m.overload - ratio) > 0.01 * ratio and m.critical_slip_from != "overload":
            warnings.warn(
                f"{key}: overload = {m.overload:g} is ignored, the critical slip uses "
                f"M_cr/M_n = {ratio:.3g} ({key}.critical_slip_from: torque_ratio)",
                stacklevel=4,
            )
    elif m.critical_slip_from == "overload":
        raise ProblemError(
            f"{key}.overload", "missing (critical_slip_from is 'overload'; expected lambda > 1)"
        )


#: Shortest rope the point-mass pendulum of the model stands for [m].
MIN_ROPE = 0.25
#: The paper's crane: the calibrated keys and the geometry they were calibrated for.
PAPER_CALIBRATION = {"I3": 4920738.85, "C1": 6626669.045, "M0": 35983.0}
PAPER_GEOMETRY = {"crane.m": 2000.0, "crane.z": 40.0, "initial.u0": 20.0}


def _check_rope(p: Problem) -> None:
    """The load hangs between the boom tip and the ground: ``1 m ≤ u0 < tip height``."""
    u0, c = p.initial.u0, p.crane
    height = c.tip_height if c.tip_height is not None else c.z
    where = "crane.tip_height" if c.tip_height is not None else "no crane.tip_height: crane.z"
    if u0 >= height:
        raise ProblemError(
            "initial.u0",
            f"is {u0:g} m; the load would hang below the ground: the rope must be shorter "
            f"than the boom-tip height {height:g} m ({where})",
        )
    if u0 < MIN_ROPE:
        raise ProblemError(
            "initial.u0",
            f"is {u0:g} m; at least {MIN_ROPE:g} m of rope must hang below the boom tip (the "
            "model's load is a point mass on a pendulum)",
        )


def calibration_warning(p: Problem) -> str | None:
    """A crane whose mass, outreach or rope changed while I₃, C₁ and M₀ keep the paper's
    calibrated values (I₃ includes the paper's boom, M₀ was calibrated on its steady 0.07
    rad/s): the keys to recalibrate, in one sentence; None when nothing needs it."""
    values = {"crane.m": p.crane.m, "crane.z": p.crane.z, "initial.u0": p.initial.u0}
    changed = [k for k, v in values.items() if not math.isclose(v, PAPER_GEOMETRY[k], rel_tol=1e-9)]  # noqa: E501
    kept = [
        f"crane.{k}"
        for k, v in PAPER_CALIBRATION.items()
        if math.isclose(getattr(p.crane, k), v, rel_tol=1e-9)
    ]
    if not changed or not kept:
        return None
    return (
        f"{', '.join(changed)} differ from the paper's crane but {', '.join(kept)} keep its "
        "calibration (I3 with the paper's boom, C1 its transmission, M0 fitted to its steady "
        f"0.07 rad/s): recalibrate {', '.join(kept)} for this crane"
    )


def _check_steady_possible(p: Problem) -> None:
    """Necessary conditions for steady slewing with steady lowering (no model needed)."""
    c, slew, hoist = p.crane, p.motors.slew, p.motors.hoist
    if c.M0 >= slew.torque_limit_axis:
        raise ProblemError(
            "crane.M0",
            f"is {c.M0:g} N m; initial.state 'steady' needs the slewing motor to overcome it, "
            f"but it delivers at most i eta M_cr = {slew.torque_limit_axis:.4g} N m at the "
            "column axis: no steady slewing exists",
        )
    hold = c.m * c.g * c.r / c.n
    if hold >= hoist.torque_limit_axis:
        raise ProblemError(
            "crane.m",
            f"is {c.m:g} kg; its static drum torque m g r/n = {hold:.4g} N m exceeds the hoist "
            f"motor's largest torque i eta M_cr = {hoist.torque_limit_axis:.4g} N m: the load "
            "runs away, no steady lowering exists for initial.state 'steady'",
        )


def _check_optimal(p: Problem, opt: Optimal) -> None:
    """The optimal control section against the rest of the file (no model needed)."""
    period = p.pendulum_period
    if opt.hold is not None and opt.hold < 2 * period:
        raise ProblemError(
            "optimal.hold",
            f"is {opt.hold:g} s; must cover at least two pendulum periods "
            f"(2 x 2 pi sqrt(u0/g) = {2 * period:.4g} s)",
        )
    if opt.free_final_time and opt.min_final_time >= opt.final_time:
        raise ProblemError(
            "optimal.min_final_time",
            f"is {opt.min_final_time:g} s; must be below final_time = {opt.final_time:g} s",
        )
    if opt.kind in ("braking", "cycle") and opt.target.slew_angle is None:
        raise ProblemError(
            "optimal.target.slew_angle", f"missing (needed for kind '{opt.kind}') [rad]"
        )
    if opt.kind == "cycle" and p.initial.state == "steady":
        raise ProblemError(
            "initial.state", "is 'steady'; a rest-to-rest cycle (optimal.kind) starts at rest"
        )
    if opt.kind == "braking" and p.initial.state != "steady":
        raise ProblemError(
            "initial.state",
            f"is {p.initial.state!r}; braking (optimal.kind) starts from 'steady'",
        )
    if opt.kind == "braking" and p.model.resistance == "constant":
        raise ProblemError(
            "model.resistance",
            "is 'constant'; a crane braked to rest (optimal.kind 'braking') needs "
            "'smooth_sign' (a constant -M0 would keep turning the column backwards at rest)",
        )
    if opt.kind in ("startup", "braking"):
        for name in ("slew", "hoist"):
            f_n = getattr(p.motors, name).f_n
            if opt.limits.frequency_max < f_n:
                raise ProblemError(
                    "optimal.limits.frequency_max",
                    f"is {opt.limits.frequency_max:g} Hz; kind '{opt.kind}' runs at the rated "
                    f"frequency motors.{name}.f_n = {f_n:g} Hz, so it must be >= that",
                )
    if opt.collocation.degree > 9:
        raise ProblemError(
            "optimal.collocation.degree",
            f"is {opt.collocation.degree:g}; CasADi's collocation points exist for degrees 1 to 9",
        )
    for key, value in opt.ipopt.items():
        where = f"optimal.ipopt.{key}"
        if not isinstance(key, str):
            raise ProblemError(where, "an IPOPT option name must be text")
        if isinstance(value, float) and not math.isfinite(value):
            raise ProblemError(where, f"is {value}; expected a finite number")
        if not isinstance(value, (str, int, float)):
            raise ProblemError(where, f"is {describe(value)}; expected text or a number")
