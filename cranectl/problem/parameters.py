"""A problem's numbers in the order the model's Functions take them."""

from __future__ import annotations

import numpy as np

from ..model import build_model, drives, energies
from .schema import Motor, Problem


def motor_parameters(motor: Motor) -> dict[str, float]:
    """The drive's numbers by :data:`cranectl.model.drives.DRIVE_PARAMETERS` name."""
    values = (
        motor.i, motor.eta, motor.M_cr, motor.omega_0, motor.s_cr * motor.omega_0, motor.f_n,
        motor.speed_bandwidth, motor.speed_damping, motor.torque_limit * motor.M_n,
        motor.current_lag,
    )  # fmt: skip
    return dict(zip(drives.DRIVE_PARAMETERS, values, strict=True))


def parameter_vector(problem: Problem) -> np.ndarray:
    """Numeric ``p`` for a problem, packed by name in the model's own order
    (:attr:`cranectl.model.CraneModel.parameter_names`)."""
    c = problem.crane
    named = {name: getattr(c, name) for name in energies.CRANE_PARAMETERS}
    named["eps_nu"] = problem.model.sway_regularisation
    named["w_M0"] = problem.model.resistance_speed_scale
    for suffix, motor in (("1", problem.motors.slew), ("2", problem.motors.hoist)):
        named.update({f"{k}{suffix}": v for k, v in motor_parameters(motor).items()})
    layout = build_model(problem.model).parameters
    missing = set(layout.names) - set(named)
    assert not missing, f"the problem gives no value for the model parameters {missing}"
    return layout.pack(named)
