"""The problem-file rule that needs the model: its initial state must exist.

'static' and 'steady' initial states are equilibria the model must have; they are found
by Newton's method on the model's own accelerations, once per crane and process
(:func:`cranectl.problem.setup.steady_initial_motion`, which :func:`~.setup.bind` reuses).
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError
from ..model import build_model, drives
from .messages import last_line
from .parameters import motor_parameters
from .schema import Problem
from .setup import steady_initial_motion


def check_initial_state(p: Problem) -> None:
    """The initial state must exist and lie in the model's domain.

    'paper' is explicit (checked by :func:`~.validation.check_physics`). 'static' and
    'steady' must be equilibria of the model; a steady motion must also run both motors
    on the stable branch of their Kloss curves, ``|Δω| < Δω_cr``.
    """
    if p.initial.state == "paper":
        return
    if p.initial.state == "static":
        try:
            st = steady_initial_motion(p)
        except (ProblemError, RuntimeError) as exc:
            raise ProblemError(
                "initial.state", f"is 'static', but this crane has no rest state: {exc}"
            ) from None
        if not np.all(np.isfinite(st.x)):
            raise ProblemError("initial.state", "is 'static'; the rest state is not finite")
        return
    c = p.crane
    what = (
        "is 'steady', but no steady slewing with steady lowering at the rated frequencies was "
        "found for this crane"
    )
    try:
        st = steady_initial_motion(p)
    except (ProblemError, RuntimeError) as exc:
        raise ProblemError("initial.state", f"{what}: {last_line(str(exc))}") from None
    x = st.x
    radius = build_model(p.model).state(x).x
    if not np.all(np.isfinite(x)):
        raise ProblemError("initial.state", f"{what} (Newton's method gave a non-finite state)")
    if radius <= 0:
        raise ProblemError(
            "initial.state",
            f"{what}: the only solution found has the load radius x = {radius:.4g} m <= 0 "
            f"(crane.z = {c.z:g} m)",
        )
    speeds = (st.slew_speed, c.n * st.lowering_speed / c.r)
    for k, (name, speed) in enumerate(zip(("slew", "hoist"), speeds, strict=True)):
        d = motor_parameters(getattr(p.motors, name))
        slip = float(drives.slip_speed(d["f_n"], speed, d))
        if not abs(slip) < d["domega_cr"]:
            raise ProblemError(
                "initial.state",
                f"{what}: the solution found runs motor {k + 1} (motors.{name}) at slip speed "
                f"{slip:.4g} rad/s, beyond its critical slip speed {d['domega_cr']:.4g} rad/s "
                "(the unstable branch of the Kloss curve)",
            )
