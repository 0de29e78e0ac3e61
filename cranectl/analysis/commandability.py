"""Whether a strategy's commands are executable: checked on its re-simulated trajectory.

A converter can only deliver references within its frequency range, and an induction motor
holds its torque only on the stable branch of its Kloss curve, ``|Δω| < Δω_cr`` with the
slip speed ``Δω = ω₀ f/f_n − i ω`` (:func:`cranectl.model.drives.slip_ratio`). A
speed-controlled (vector) drive runs its motor at the slip its torque needs
(:func:`cranectl.model.drives.field_oriented_slip`), below breakdown by its torque limit; its
reference is a speed in the same Hz.
"""

from __future__ import annotations

import numpy as np

from ..model import drives
from ..problem import Problem
from ..problem.parameters import motor_parameters
from ..simulation.trajectory import Trajectory


def commandability(tr: Trajectory, problem: Problem, t_from: float = 0.0) -> dict:
    """Peak ``|Δω/Δω_cr|`` of both motors and peak ``|f|`` over ``t >= t_from``.

    ``commandable`` is true when both motors stay on the stable branch and (with an
    ``optimal`` section) the references within ``optimal.limits.frequency_max``.
    """
    keep = tr.t >= t_from - 1e-12
    out = {}
    speeds = {"slew": tr["alpha_dot"], "hoist": tr["beta_dot"]}
    for k, name in enumerate(("slew", "hoist"), start=1):
        motor = getattr(problem.motors, name)
        d = motor_parameters(motor)
        if motor.control == "speed":  # the slip the vector drive runs its motor at
            M_c = tr[f"M{k}"][keep] / (d["i"] * d["eta"])
            ratio = drives.field_oriented_slip(M_c, d)
        else:
            ratio = drives.slip_ratio(tr[f"f{k}"][keep], speeds[name][keep], d)
        out[f"max_slip_ratio_{name}"] = float(np.max(np.abs(ratio)))
    out["max_reference_Hz"] = float(np.max(np.abs(np.concatenate([tr["f1"], tr["f2"]]))))
    f_max = problem.optimal.limits.frequency_max if problem.optimal else np.inf
    out["commandable"] = bool(
        out["max_slip_ratio_slew"] < 1 and out["max_slip_ratio_hoist"] < 1
        and out["max_reference_Hz"] <= f_max + 1e-9
    )  # fmt: skip
    return out
