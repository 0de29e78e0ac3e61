"""The closed loop: plant, sensors, estimator and a controller, one sample at a time.

One loop for every controller of the contract (:mod:`.contract`: the IPOPT MPC, the
real-time MPC, the LQR) and the one filter (:mod:`.estimator`, on the controller's model).
At each sample ``t_k``: the sensors measure the plant, ``y_k = h(x_k) + noise`` (delayed
as configured); the **step** (timed: what real time is about) is the filter's update with
``y_k`` and ``controller.step``, which returns the reference rates ``w_k``, applied over
``[t_k, t_k + T_s)``; a step slower than ``T_s`` is rejected (``realtime``: the controller's
fallback is applied, as on the crane). Then, while the plant moves, the filter predicts to
``t_{k+1}`` and the controller prepares the next sample from that prediction (timed apart,
``ClosedLoop.preparation_s``). A real controller would apply ``w_k`` once it is computed;
the loop applies it at ``t_k``, which is right as long as the step time is a small part of
``T_s`` (:attr:`ClosedLoop.step_times_s` says).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from ..errors import ProblemError
from ..model import equilibrium
from ..model.reduced import build_reduced_model
from ..optimal.horizon import horizon_of
from ..problem import Problem, Setup, bind
from ..simulation.plant import Plant, plant_problem, steady_wind, wind_disturbance
from ..simulation.sensing import SensorNoise, measurement_function
from ..simulation.trajectory import Trajectory
from .contract import Controller, StepRecord
from .estimator import Ekf, initial_std
from .lqr import LqrController
from .mpc import MpcController
from .reference import Reference
from .rti_mpc import RtiController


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
        ``x (12, K)`` (the full state the estimate stands for), ``d (3, K)`` and the
        estimated parameters ``p (n_θ, K)`` after each update, and the filter's standard
        deviations per entry of its state (``std``).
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
    #: Wall time of each sample's preparation [s] (the real-time iteration's; else 0).
    preparation_s: np.ndarray | None = None
    #: Names of the estimated parameters (rows of ``estimates["p"]``).
    estimated: tuple[str, ...] = ()
    #: The controller (:data:`SOLVERS`).
    solver: str = "ipopt"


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
    return plant, settled_start(problem, true)


def check_settled(problem: Problem) -> None:
    """A settled wind needs a steady initial motion to settle on (``plant.wind.settled``)."""
    wind = problem.plant.wind if problem.plant else None
    if wind is not None and wind.settled and problem.initial.state != "steady":
        raise ProblemError(
            "plant.wind.settled",
            f"is true with initial.state {problem.initial.state!r}: a settled wind starts "
            "the plant on its steady motion under the wind; expected initial.state: steady",
        )  # fmt: skip


def settled_start(problem: Problem, true: Setup) -> np.ndarray:
    """The plant's initial state: its own steady motion under the steady wind where the wind
    has settled (``plant.wind.settled``, :func:`~cranectl.model.equilibrium.paying_out`
    with the wind), else the problem's (the wind starts at t = 0)."""
    wind = problem.plant.wind if problem.plant else None
    if wind is None or not wind.settled:
        return true.x0
    check_settled(problem)
    u0 = problem.initial.u0
    motion, _ = equilibrium.paying_out(true.model, true.p, u0, true.f0, d=steady_wind(wind))
    return motion.x


def build_controller(solver: str, ctrl: Setup, model, reference: Reference, horizon: float,
                     fail_steps: frozenset[int]) -> Controller:  # fmt: skip
    """The controller of ``mpc.solver`` (:data:`SOLVERS`)."""
    settings = ctrl.problem.mpc
    if solver == "ipopt":
        return MpcController(ctrl, settings, reference, horizon, fail_steps)
    if solver == "rti":
        return RtiController(ctrl, model, settings, reference, horizon, fail_steps)
    if solver == "lqr":
        return LqrController(ctrl, model, settings, reference)
    raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")


#: The controllers by ``mpc.solver`` name (and ``lqr``, the baseline).
SOLVERS = ("ipopt", "rti", "lqr")


def run_closed_loop(
    setup: Setup,
    reference: Reference,
    *,
    solver: str | None = None,
    realtime: bool = True,
    fail_steps: frozenset[int] = frozenset(),
    x0_estimate: np.ndarray | None = None,
    true: Setup | None = None,
) -> ClosedLoop:
    """Run the closed loop of the problem's ``mpc:`` section against its ``plant:``.

    ``solver``: the controller (:data:`SOLVERS`; default ``mpc.solver``). ``realtime``: a
    step slower than the sample time applies the controller's fallback (as the real crane
    would have to); off, overruns are only recorded, so a run is reproducible on any
    machine. ``x0_estimate``: the filter's initial full-model state (default the problem's).
    ``setup``: the problem bound to the full model; ``true`` the plant's crane (see
    :func:`make_plant`).
    """
    # Long: the loop of the module docstring, with its records, reads best in one piece.
    ctrl = setup
    problem = ctrl.problem
    settings = problem.mpc
    solver = solver or settings.solver
    Ts = settings.sample_time
    K = int(round(settings.t_end / Ts))
    plant, x_true0 = make_plant(problem, int(settings.substeps), true)
    plant.reset(x_true0, ctrl.f0)
    sensors = problem.plant.sensors if problem.plant else None
    noise = SensorNoise(sensors, Ts, int(problem.plant.seed) if problem.plant else 0)
    h = measurement_function(plant.model)
    model = ctrl.model if solver == "ipopt" else build_reduced_model(problem.model)
    x_full0 = ctrl.x0 if x0_estimate is None else np.asarray(x0_estimate, float)
    x0 = _in_layout(model, x_full0, ctrl.p)
    ekf = Ekf(model, ctrl.model, ctrl.p, Ts, sensors, settings.estimator, x0)
    est = ekf.initial(
        x0,
        np.zeros(model.nd),
        initial_std(ekf, settings.estimator, problem.initial.u0, problem.crane.z),
    )
    controller = build_controller(solver, ctrl, model, reference, horizon_of(problem, settings),
                                  fail_steps)  # fmt: skip
    f = ctrl.f0.copy()
    controller.start(ekf.estimate(est, f))
    rec: dict[str, list] = {k: [] for k in ("x", "d", "p", "std", "y", "w", "f", "dt", "prep")}
    steps, overruns = [], []
    for k in range(K):
        t = k * Ts
        X = plant.state
        y = noise(np.array(h(*plant.model.split(X), plant.p)).ravel())
        start = time.perf_counter()
        est = ekf.update(est, y, f)
        estimate = ekf.estimate(est, f)
        w, record = controller.step(t, estimate)
        elapsed = time.perf_counter() - start
        if elapsed > Ts:
            overruns.append(k)
            w, record = late_step(w, record, realtime, partial(controller.reject, t))
        theta = estimate.p[[model.parameter_names.index(n) for n in ekf.theta]]
        std = ekf.std(est)
        est = ekf.predict(est, f, w)
        plant.step(w)
        prep = controller.prepare(t + Ts, ekf.estimate(est, f + w * Ts))
        x_rec = _full_state(model, estimate)
        values = (x_rec, estimate.d, theta, std, y, w, f.copy(), elapsed, prep)
        for key, v in zip(rec, values, strict=True):
            rec[key].append(v)
        f = f + w * Ts
        steps.append(record)
    arrays = {k: np.array(rec[k]).T for k in ("x", "d", "p", "std")}
    return ClosedLoop(
        trajectory=plant.trajectory(),
        t=np.arange(K) * Ts,
        estimates=arrays,
        measurements=np.array(rec["y"]).T,
        rates=np.array(rec["w"]).T,
        references=np.array(rec["f"]).T,
        steps=steps,
        step_times_s=np.array(rec["dt"]),
        overruns=overruns,
        preparation_s=np.array(rec["prep"]),
        estimated=ekf.theta,
        solver=solver,
    )


def _in_layout(model, x_full: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A full-model state in ``model``'s layout."""
    if model.kind == "full":
        return np.asarray(x_full, float)
    return np.asarray(model.from_full(x_full, p)).ravel()


def _full_state(model, est) -> np.ndarray:
    """The full-model state an estimate stands for (the records are in its layout)."""
    if model.kind == "full":
        return est.x
    return np.asarray(model.to_full(est.x, est.f, est.p)).ravel()
