"""Cross-field rules of a problem file that need no model."""

from __future__ import annotations

import math
import warnings

from ..errors import ProblemError
from .messages import describe
from .mpc_schema import Mpc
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
    _check_drives_can_move(p)
    if p.optimal is not None:
        _check_optimal(p, p.optimal)
    if p.mpc is not None:
        _check_mpc(p.mpc)


#: Keys of ``mpc:`` the real-time iteration does not read (one Gauss–Newton QP per sample
#: on multiple shooting: no collocation degree, no IPOPT).
RTI_UNUSED = ("degree", "max_iter")


def _check_mpc(mpc: Mpc) -> None:
    """The closed loop's timing, and settings its solver would silently ignore."""
    if mpc.sample_time >= mpc.t_end:
        raise ProblemError(
            "mpc.sample_time",
            f"is {mpc.sample_time:g} s; must be below the run's mpc.t_end = {mpc.t_end:g} s",
        )
    if mpc.horizon is not None and mpc.horizon < mpc.sample_time:
        raise ProblemError(
            "mpc.horizon",
            f"is {mpc.horizon:g} s; must cover at least one sample, mpc.sample_time = "
            f"{mpc.sample_time:g} s",
        )
    if mpc.solver == "rti":
        defaults = Mpc()
        unused = [k for k in RTI_UNUSED if getattr(mpc, k) != getattr(defaults, k)]
        for key in unused:
            warnings.warn(
                f"mpc.{key} = {getattr(mpc, key):g} is not used by mpc.solver 'rti' (one "
                "Gauss-Newton QP per sample on multiple shooting); it applies to 'ipopt'",
                stacklevel=5,
            )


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
#: Longest rope any boom crane could hang [m]: the tallest boom tips stand about 250 m high.
MAX_ROPE = 300.0
#: The paper's crane: the calibrated keys and the geometry they were calibrated for.
PAPER_CALIBRATION = {"I3": 4920738.85, "C1": 6626669.045, "M0": 35983.0}
PAPER_GEOMETRY = {"crane.m": 2000.0, "crane.z": 40.0, "initial.u0": 20.0}


def run_length(p: Problem) -> tuple[float, str]:
    """Length of the run the problem asks for [s] and the keys it comes from: the optimal
    manoeuvre and its hold (default 2.5 pendulum periods), else ``simulation.t_end``."""
    opt = p.optimal
    if opt is None or opt.kind == "cycle":
        return p.simulation.t_end, "simulation.t_end"
    hold = 2.5 * p.pendulum_period if opt.hold is None else opt.hold
    return opt.final_time + hold, "optimal.final_time + optimal.hold"


def lowered_rope(p: Problem) -> tuple[float, str]:
    """Rope length at the end of the run if the hoist lowers at its synchronous load speed
    throughout, ``u0 + ω₀ r t_run / (i n)`` [m] (an estimate: slower while it starts, a
    little faster while it regenerates), and the keys of ``t_run``."""
    h, c = p.motors.hoist, p.crane
    t_run, keys = run_length(p)
    return p.initial.u0 + h.omega_0 / h.i * c.r / c.n * t_run, keys


def _check_rope(p: Problem) -> None:
    """The load hangs between the boom tip and the ground: ``MIN_ROPE ≤ u0``, ``u0 <
    MAX_ROPE`` whatever the crane, and ``u < crane.tip_height`` at the start and (lowered
    at the synchronous speed) at the end of the run where the tip height is given; without
    it, a warning where the rope reaches the outreach."""
    u0, c = p.initial.u0, p.crane
    if u0 < MIN_ROPE:
        raise ProblemError(
            "initial.u0",
            f"is {u0:g} m; at least {MIN_ROPE:g} m of rope must hang below the boom tip (the "
            "model's load is a point mass on a pendulum)",
        )
    if u0 >= MAX_ROPE:
        raise ProblemError(
            "initial.u0",
            f"is {u0:g} m; no boom crane hangs a rope that long (the tallest boom tips stand "
            f"about 250 m high; at most {MAX_ROPE:g} m here)",
        )
    end, keys = lowered_rope(p)
    if c.tip_height is None:
        if max(u0, end) >= c.z:
            warnings.warn(
                f"initial.u0: the rope ({u0:g} m, about {end:.3g} m at the end of the run) "
                f"is not shorter than the outreach crane.z = {c.z:g} m; set crane.tip_height "
                "to check that the load stays above the ground",
                stacklevel=5,
            )
        return
    if u0 >= c.tip_height:
        raise ProblemError(
            "initial.u0",
            f"is {u0:g} m; the load would hang below the ground: the rope must be shorter "
            f"than the boom-tip height crane.tip_height = {c.tip_height:g} m",
        )
    if end >= c.tip_height:
        raise ProblemError(
            "initial.u0",
            f"is {u0:g} m; lowered for the whole run ({keys} = {run_length(p)[0]:.3g} s at "
            f"the hoist's synchronous speed) the rope reaches about {end:.3g} m and the load "
            f"the ground (crane.tip_height = {c.tip_height:g} m): expected a shorter rope or "
            "run",
        )


def calibration_warning(p: Problem) -> str | None:
    """A crane of another outreach while I₃ and M₀ keep the paper's calibrated values (I₃ is
    the column with the paper's 40 m boom, M₀ was fitted on that crane's steady 0.07 rad/s):
    the keys to recalibrate, in one sentence; None when nothing needs it. The load and the
    rope length are operating variables: neither changes I₃, C₁ or M₀ as the model has
    them."""
    if math.isclose(p.crane.z, PAPER_GEOMETRY["crane.z"], rel_tol=1e-9):
        return None
    kept = [
        f"crane.{k}"
        for k in ("I3", "M0")
        if math.isclose(getattr(p.crane, k), PAPER_CALIBRATION[k], rel_tol=1e-9)
    ]
    if not kept:
        return None
    return (
        f"crane.z = {p.crane.z:g} m differs from the paper's {PAPER_GEOMETRY['crane.z']:g} m "
        f"outreach, but {' and '.join(kept)} {'keeps' if len(kept) == 1 else 'keep'} the "
        "paper's calibration (I3 is its column with its boom, M0 was fitted to its steady "
        f"0.07 rad/s): recalibrate {' and '.join(kept)} for this crane"
    )


def _check_drives_can_move(p: Problem) -> None:
    """Each motor's largest torque, ``i η M_cr`` at its axis, must exceed the load it moves:
    the slewing resistance ``M0`` (else the column never turns) and the load's static drum
    torque ``m g r/n`` (else the hoist cannot hold the load, which runs away). No model
    needed; a crane failing either has no motion to simulate or optimise."""
    c, slew, hoist = p.crane, p.motors.slew, p.motors.hoist
    if c.M0 >= slew.torque_limit_axis:
        raise ProblemError(
            "crane.M0",
            f"is {c.M0:g} N m; the slewing motor cannot overcome this resistance: it delivers "
            f"at most i eta M_cr = {slew.torque_limit_axis / 1e3:.4g} kN·m at the column axis "
            "(motors.slew.M_cr, .i, .eta), so the column never turns",
        )
    hold = c.m * c.g * c.r / c.n
    if hold >= hoist.torque_limit_axis:
        raise ProblemError(
            "crane.m",
            f"is {c.m:g} kg; its static drum torque m g r/n = {hold / 1e3:.4g} kN·m exceeds the "
            "hoist motor's breakdown torque at the drum, i eta M_cr = "
            f"{hoist.torque_limit_axis / 1e3:.4g} kN·m (motors.hoist.M_cr, .i, .eta): the hoist "
            "cannot hold the load, it runs away",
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
    if opt.free_final_time and opt.solver in ("sqp", "fatrop"):
        raise ProblemError(
            "optimal.solver",
            f"is {opt.solver!r}; its stage-wise QP cannot carry the free final time "
            "(optimal.free_final_time couples every interval): use ipopt",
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
