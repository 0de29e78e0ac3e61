"""The closed loop with the real-time iteration: plant (full model), sensors, EKF and RTI
both on the control model, one sample at a time.

At each sample ``t_k``: the sensors measure the plant (delayed and noisy as configured); the
**step** (timed, what real time is about) is the EKF's update and the RTI's feedback; the
rates are applied over ``[t_k, t_k + T_s)``; then, while the plant moves, the EKF predicts
to ``t_{k+1}`` and the RTI prepares the next sample (shift and linearise, timed apart:
``ClosedLoop.preparation_s``). A step slower than the sample time (``realtime``) is
rejected: the shifted plan's rates are applied (as on the crane).
"""

from __future__ import annotations

import time

import numpy as np

from ..model.reduced import build_reduced_model
from ..problem import Problem, bind
from ..simulation.sensing import SensorNoise, measurement_function
from .estimator_control import ControlEkf, initial_std
from .loop import ClosedLoop, late_step, make_plant
from .mpc import StepRecord
from .ocp import horizon_of
from .reference import Reference
from .rti_mpc import RtiController
from .rti_ocp import initial_state, state_scale


def run_rti_loop(
    problem: Problem,
    reference: Reference,
    *,
    realtime: bool = True,
    fail_steps: frozenset[int] = frozenset(),
    x0_estimate: np.ndarray | None = None,
) -> ClosedLoop:
    """The closed loop of the module docstring (arguments as :func:`.loop.run_closed_loop`)."""
    # Long: the loop of the module docstring, with its records, reads best in one piece.
    settings, ctrl = problem.mpc, bind(problem)
    model = build_reduced_model(problem.model)
    Ts, K = settings.sample_time, int(round(settings.t_end / settings.sample_time))
    plant, x_true0 = make_plant(problem, int(settings.substeps))
    plant.reset(x_true0, ctrl.f0)
    sensors = problem.plant.sensors if problem.plant else None
    noise = SensorNoise(sensors, Ts, int(problem.plant.seed) if problem.plant else 0)
    h = measurement_function(plant.model)
    horizon = horizon_of(problem, settings)
    X0 = initial_state(ctrl, model)
    if x0_estimate is not None:
        X0 = np.concatenate([np.asarray(model.from_full(x0_estimate, ctrl.p)).ravel(), ctrl.f0])
    scale = state_scale(model, X0, horizon)[: model.nx]
    ekf = ControlEkf(model, ctrl.model, ctrl.p, Ts, sensors, settings.estimator, scale)
    sway = settings.estimator.initial_sway
    est = ekf.initial(X0[: model.nx], np.zeros(3), initial_std(model, sway, problem.initial.u0,
                                                                problem.crane.z))  # fmt: skip
    mpc = RtiController(ctrl, model, settings, reference, horizon, fail_steps)
    mpc.start(X0, np.zeros(3))
    f = ctrl.f0.copy()
    rec: dict[str, list] = {k: [] for k in ("x", "d", "std", "y", "w", "f", "dt", "prep")}
    steps: list[StepRecord] = []
    overruns: list[int] = []
    for k in range(K):
        t = k * Ts
        X = plant.state
        y = noise(np.array(h(X[:12], X[12:], plant.p)).ravel())
        start = time.perf_counter()
        est = ekf.update(est, y, f)
        x_hat, d_hat = ekf.model_state(est)
        w, record = mpc.feedback(t, np.concatenate([x_hat, f]))
        elapsed = time.perf_counter() - start
        if elapsed > Ts:
            overruns.append(k)
            w, record = late_step(w, record, realtime, mpc.reject)
        x_full = np.asarray(model.to_full(x_hat, f, ctrl.p)).ravel()
        values = (x_full, d_hat, ekf.std(est), y, w, f.copy(), elapsed, mpc.preparation_s)
        for key, v in zip(rec, values, strict=True):
            rec[key].append(v)
        est = ekf.predict(est, f, w)
        plant.step(w)
        f = f + w * Ts
        steps.append(record)
        mpc.prepare(t + Ts, ekf.model_state(est)[1])
    loop = ClosedLoop(
        trajectory=plant.trajectory(),
        t=np.arange(K) * Ts,
        estimates={k: np.array(rec[k]).T for k in ("x", "d", "std")},
        measurements=np.array(rec["y"]).T,
        rates=np.array(rec["w"]).T,
        references=np.array(rec["f"]).T,
        steps=steps,
        step_times_s=np.array(rec["dt"]),
        overruns=overruns,
        preparation_s=np.array(rec["prep"]),
    )
    return loop
