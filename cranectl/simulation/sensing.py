r"""What a real crane measures, and the noise and delay of each sensor.

The measurement model (the same for the plant and the estimator)

.. math:: y = h(x, f_s, p) = \big(i_1\dot\alpha,\ \varphi,\ \beta,\ \nu_r,\ \nu_t,\
          M_1(x, f_s),\ M_2(x, f_s)\big),

slewing motor shaft speed, column angle, drum angle, the two rope-angle components at the
boom tip (an inclinometer or gyro on the rope) and the drive torques at the mechanism axes
(estimated from the motor current). :class:`SensorNoise` adds white Gaussian noise of each
sensor's standard deviation and delays each by its whole number of samples.
"""

from __future__ import annotations

import functools
from collections import deque

import casadi as ca
import numpy as np

from ..model import CraneModel
from ..problem.mpc_schema import Sensors

#: Signals of :func:`measurement_function`, in order; the ``Sensors`` fields of the same names.
SENSOR_NAMES = (
    "slew_motor_speed",
    "column_angle",
    "drum_angle",
    "rope_angle_radial",
    "rope_angle_tangential",
    "torque_slew",
    "torque_hoist",
)
SENSOR_UNITS = ("rad/s", "rad", "rad", "rad", "rad", "N·m", "N·m")


@functools.lru_cache(maxsize=8)
def measurement_function(model: CraneModel) -> ca.Function:
    """``h(x, f_supply, p) -> y[7]`` (:data:`SENSOR_NAMES`)."""
    x, fs, p = (
        ca.SX.sym(n, k) for n, k in (("x", model.nx), ("f_supply", model.nu), ("p", model.n_p))
    )
    s, sway, tau = model.state(x), model.sway_signals(x, p), model.torques(x, fs, p)
    y = ca.vertcat(
        model.params(p).i1 * s.alpha_dot, s.phi, s.beta, sway["nu_r"], sway["nu_t"],
        tau["M1"], tau["M2"],
    )  # fmt: skip
    return ca.Function("h", [x, fs, p], [y], ["x", "f_supply", "p"], ["y"])


class SensorNoise:
    """Noise and delay of the sensors, sample by sample (deterministic for a seed).

    Parameters
    ----------
    sensors
        The problem file's ``plant.sensors`` (``None``: perfect, undelayed sensors).
    sample_time
        Control sample time [s]; each delay is rounded to a whole number of samples.
    seed
        Seed of the noise generator.
    """

    def __init__(self, sensors: Sensors | None, sample_time: float, seed: int = 0):
        specs = [getattr(sensors, n) for n in SENSOR_NAMES] if sensors else []
        self.std = np.array([s.noise for s in specs]) if specs else np.zeros(len(SENSOR_NAMES))
        delays = [int(round(s.delay / sample_time)) for s in specs] if specs else []
        self.delays = np.array(delays or [0] * len(SENSOR_NAMES), dtype=int)
        self._rng = np.random.default_rng(int(seed))
        self._history: deque[np.ndarray] = deque(maxlen=int(self.delays.max()) + 1)

    def __call__(self, y_true: np.ndarray) -> np.ndarray:
        """The measurement of this sample from the true signals ``y_true`` (7,)."""
        self._history.append(np.asarray(y_true, dtype=float).copy())
        past = list(self._history)
        delayed = np.array([past[max(len(past) - 1 - d, 0)][k] for k, d in enumerate(self.delays)])
        return delayed + self.std * self._rng.standard_normal(len(SENSOR_NAMES))
