"""The closed loop: plant, sensors, EKF and MPC, one sample at a time.

At each sample ``t_k``: the sensors measure the plant, ``y_k = h(x_k) + noise`` (delayed
as configured); the EKF corrects its estimate with ``y_k``; the MPC solves from the
estimate and returns the reference rates ``w_k``, applied over ``[t_k, t_k + T_s)``; the EKF
predicts to ``t_{k+1}``; the plant advances. The step time is the wall time of the EKF
update and the solve (the prediction is done while the plant moves). A real controller
would apply ``w_k`` once it is computed; the loop applies it at ``t_k``, which is right as
long as the step time is a small part of ``T_s`` (:attr:`ClosedLoop.step_times_s` says).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from ..problem import Problem, Setup, bind
from ..problem.mpc_schema import Estimator
from ..simulation.plant import Plant, plant_problem, wind_disturbance
from ..simulation.sensing import SensorNoise, measurement_function
from ..simulation.trajectory import Trajectory
from .estimator import Ekf
from .mpc import MpcController, StepRecord
from .ocp import horizon_of
from .reference import Reference


@dataclass
class ClosedLoop:
    """A closed-loop run.

    Attributes
    ----------
    trajectory
        The plant's motion (every model output, the wind ``F_r, F_t`` too).
    t
        Sample times [s] (K,).
    estimates
        ``x (12, K)`` and ``d (3, K)`` after each update, and their standard deviations.
    measurements
        ``y (7, K)``.
    rates, references
        Applied rates ``w (2, K)`` [Hz/s] and the references ``f (2, K)`` at each sample.
    steps
        One :class:`StepRecord` per sample; ``step_times_s`` the wall time of each step.
    """

    trajectory: Trajectory
    t: np.ndarray
    estimates: dict[str, np.ndarray]
    measurements: np.ndarray
    rates: np.ndarray
    references: np.ndarray
    steps: list[StepRecord]
    step_times_s: np.ndarray
    overruns: list[int] = field(default_factory=list)
    #: Wall time of each sample's preparation [s] (the real-time iteration's; else ``None``).
    preparation_s: np.ndarray | None = None


def late_step(w, record: StepRecord, realtime: bool, reject):
    """An overrunning step: in real time the shifted plan ``reject()`` is applied instead of
    ``w`` and the step is recorded as a fallback (unless it already was one)."""
    if realtime and not record.fallback:
        return reject(), StepRecord(**{**record.__dict__, "fallback": True})
    return w, record


def make_plant(
    problem: Problem, substeps: int, true: Setup | None = None
) -> tuple[Plant, np.ndarray]:
    """The true plant of ``problem`` and its initial state (its own equilibrium); ``true``:
    the plant's crane bound already (``bind(plant_problem(problem))``)."""
    true = true or bind(plant_problem(problem))
    s, wind = problem.simulation, problem.plant.wind if problem.plant else None
    plant = Plant(
        true.model, true.p, problem.mpc.sample_time, substeps, wind_disturbance(wind),
        s.method, s.rtol, s.atol,
    )  # fmt: skip
    return plant, true.x0


def initial_std(problem: Problem) -> np.ndarray:
    """Initial standard deviations of the EKF's ``z`` (positions, rates, disturbance)."""
    u0, z = problem.initial.u0, problem.crane.z
    sway = (problem.mpc.estimator if problem.mpc else Estimator()).initial_sway
    return np.array(
        [1e-3, 1e-3, 1e-3, sway * u0 / z, sway * u0, 1e-2]
        + [1e-2, 1e-2, 1e-2, 1e-2, 1e-2, 1e-2]
        + [300.0, 300.0, 5e3]
    )


def run_closed_loop(
    problem: Problem | Setup,
    reference: Reference,
    *,
    realtime: bool = True,
    fail_steps: frozenset[int] = frozenset(),
    x0_estimate: np.ndarray | None = None,
    true: Setup | None = None,
) -> ClosedLoop:
    """Run the closed loop of the problem's ``mpc:`` section against its ``plant:``.

    ``realtime``: a step slower than the sample time applies the previous plan (as the
    real crane would have to); off, overruns are only recorded, so a run is reproducible
    on any machine. ``x0_estimate``: the estimator's initial state (default the model's).
    ``problem`` may be bound already, and ``true`` the plant's crane (see :func:`make_plant`).
    """
    # Long: the loop of the module docstring, with its records, reads best in one piece.
    ctrl = problem if isinstance(problem, Setup) else bind(problem)
    problem = ctrl.problem
    settings = problem.mpc
    Ts = settings.sample_time
    K = int(round(settings.t_end / Ts))
    plant, x_true0 = make_plant(problem, int(settings.substeps), true)
    plant.reset(x_true0, ctrl.f0)
    sensors = problem.plant.sensors if problem.plant else None
    noise = SensorNoise(sensors, Ts, int(problem.plant.seed) if problem.plant else 0)
    h = measurement_function(plant.model)
    coords = ctrl.model.coordinates(ctrl.p)
    ekf = Ekf(ctrl.model, ctrl.p, coords, Ts, sensors, settings.estimator, ctrl.X_init)
    x_hat0 = ctrl.x0 if x0_estimate is None else x0_estimate
    est = ekf.initial(x_hat0, np.zeros(3), initial_std(problem))
    mpc = MpcController(ctrl, settings, reference, horizon_of(problem, settings), fail_steps)
    f = ctrl.f0.copy()
    rec: dict[str, list] = {k: [] for k in ("x", "d", "std", "y", "w", "f", "dt")}
    steps, overruns = [], []
    for k in range(K):
        t = k * Ts
        X = plant.state
        y = noise(np.array(h(*plant.model.split(X), plant.p)).ravel())
        start = time.perf_counter()
        est = ekf.update(est, y, f)
        x_hat, d_hat = ekf.model_state(est)
        previous = mpc.plan
        w, record = mpc.solve(t, np.concatenate([x_hat, f]), d_hat)
        elapsed = time.perf_counter() - start
        if elapsed > Ts:
            overruns.append(k)
            w, record = late_step(w, record, realtime, partial(mpc.reject, t, previous))
        values = (x_hat, d_hat, np.sqrt(np.diag(est.P)) * ekf.scale, y, w, f.copy(), elapsed)
        for key, v in zip(rec, values, strict=True):
            rec[key].append(v)
        est = ekf.predict(est, f, w)
        plant.step(w)
        f = f + w * Ts
        steps.append(record)
    est_arrays = {k: np.array(rec[k]).T for k in ("x", "d", "std")}
    return ClosedLoop(
        trajectory=plant.trajectory(),
        t=np.arange(K) * Ts,
        estimates=est_arrays,
        measurements=np.array(rec["y"]).T,
        rates=np.array(rec["w"]).T,
        references=np.array(rec["f"]).T,
        steps=steps,
        step_times_s=np.array(rec["dt"]),
        overruns=overruns,
    )
