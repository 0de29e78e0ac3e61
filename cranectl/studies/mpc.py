"""``cranectl mpc``: the closed loop against open-loop commands on the same disturbed plant.

Strategies, all on the problem's ``plant:`` (true parameters, wind):

* ``closed_loop``: EKF + the controller of ``mpc.solver`` (:mod:`cranectl.control`);
* ``lqr``: EKF + the LQR baseline (:mod:`cranectl.control.lqr`), the same loop;
* ``open_loop_optimal``: the optimal start-up designed on the nominal model (``track:
  optimal``), or the plain commands (``hold``: the references held; ``operator``: the
  joystick's speeds as converter ramps at the frequency-rate limit);
* the best shaper: of the baselines' shapers and S-ramps, the one with the least residual
  sway on the nominal model (start-up), or the joystick ramps ZV-shaped (operator).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..analysis.metrics import CALM_SWAY, compute_metrics, last_exit_time
from ..control.loop import ClosedLoop, check_settled, make_plant, run_closed_loop
from ..control.reference import hold_reference, operator_reference, optimal_reference
from ..errors import ProblemError
from ..optimal import Optimizer
from ..optimal.horizon import TRACKED, check_intervals, horizon_of
from ..problem import Problem, Setup, bind
from ..simulation import shapers
from ..simulation import strategies as registry
from ..simulation.baselines import baseline_strategies, design_mode
from ..simulation.plant import plant_problem, steady_wind
from ..simulation.run import output_grid, with_steady
from ..simulation.trajectory import Trajectory
from .mpc_outputs import END_WINDOW_S, scenario_metrics


def shaper_keys() -> tuple[str, ...]:
    """The registered shapers without slip compensation (that would need the converter's
    filter in the plant): the baselines the closed loop is compared with."""
    keys = registry.strategy_keys()
    return tuple(k for k in keys if registry.spec(k).family == "shaper" and not registry.is_twin(k))


def open_loop(problem: Problem, f_of_t, x0=None, true: Setup | None = None) -> Trajectory:
    """The disturbed plant under converter references ``f_of_t(t) -> (2, n)`` [Hz]
    (``true``: the plant's crane bound already)."""
    settings = problem.mpc
    plant, x_true0 = make_plant(problem, int(settings.substeps), true)
    K = int(round(settings.t_end / settings.sample_time))
    dt = settings.sample_time / settings.substeps
    t = np.arange(K * int(settings.substeps) + 1) * dt
    f = f_of_t(t)
    plant.reset(x_true0 if x0 is None else x0, f[:, 0])
    rates = np.diff(f, axis=1) / dt
    n = int(settings.substeps)
    for k in range(K):
        plant.step(rates[:, k * n : (k + 1) * n])
    return plant.trajectory()


def _interp(t_src, f_src):
    return lambda t: np.vstack([np.interp(t, t_src, row) for row in f_src])


def _startup_baselines(setup: Setup, progress) -> tuple[dict, object, float]:
    """The optimal start-up (nominal model) and the best shaper, as reference functions."""
    progress("solving the open-loop optimal start-up on the nominal model ...")
    problem = setup.problem
    result = Optimizer(setup, verbose=False).solve()
    tr, T = result.trajectory, result.final_time
    optimal = _interp(tr.t, np.vstack([tr["f1"], tr["f2"]]))
    grid = output_grid(problem, problem.mpc.t_end)
    mode = design_mode(setup, grid, T)
    best, best_sway = None, math.inf
    for key, strat in baseline_strategies(setup, grid, T, mode).items():
        if key not in shaper_keys() or strat.program is None:
            continue
        f = strat.program.f0[:, None] + np.hstack(
            [np.zeros((2, 1)), np.cumsum(strat.program.rate * np.diff(grid), axis=1)]
        )
        sim = _nominal_sway(setup, grid, f, T)
        if sim < best_sway:
            best, best_sway = (key, _interp(grid, f)), sim
    return {"open_loop_optimal": optimal, best[0]: best[1]}, optimal_reference(tr), T


def _nominal_sway(setup, grid, f, T) -> float:
    from ..simulation import SupplyProgram, run_program

    tr = run_program(setup, SupplyProgram.from_samples(grid, f), grid)
    return compute_metrics(tr, hold_start=T)["residual_sway_rad"] or math.inf


def _operator_baselines(setup: Setup, reference) -> dict:
    """The joystick's speeds as converter ramps, raw and ZV-shaped."""
    problem = setup.problem
    lim = problem.optimal.limits
    from ..model import equilibrium

    rated = equilibrium.steady_motion(
        setup.model, setup.p, problem.initial.u0, setup.rated_frequencies
    )
    t = np.arange(0, problem.mpc.t_end + 1e-9, 0.01)
    speeds = dict(zip(TRACKED, reference.at(t), strict=True))
    steady, model = setup.model.state(rated.x), setup.model
    f_n, f_0 = model.input(setup.rated_frequencies), model.input(setup.f0)
    f1 = speeds["phi_dot"] / steady.phi_dot * f_n.f1
    f2 = f_0.f2 + speeds["u_dot"] / steady.u_dot * (f_n.f2 - f_0.f2)
    raw = np.vstack(
        [_rate_limited(t, f1, lim.frequency_rate), _rate_limited(t, f2, lim.frequency_rate)]
    )
    omega = shapers.pendulum_frequency(problem.initial.u0, problem.crane.g)
    zv = shapers.shape(shapers.zv(float(omega)), t, raw[0])
    return {"open_loop": _interp(t, raw), "zv": _interp(t, np.vstack([zv, raw[1]]))}


def _rate_limited(t, target, rate):
    out = np.empty_like(target)
    out[0] = target[0]
    for k in range(1, len(t)):
        step = rate * (t[k] - t[k - 1])
        out[k] = out[k - 1] + np.clip(target[k] - out[k - 1], -step, step)
    return out


def run_mpc_study(problem: Problem, progress=lambda text: None, realtime: bool = True) -> dict:
    """Every strategy on the problem's disturbed plant; the closed loop's records."""
    if problem.mpc is None:
        raise ProblemError("mpc", "missing: this problem file has no mpc section")
    settings = problem.mpc
    check_events(problem)
    check_intervals(settings, horizon_of(problem, settings), settings.solver)  # before any solve
    setup = bind(problem)
    T = None
    if settings.track == "optimal":
        baselines, reference, T = _startup_baselines(setup, progress)
    elif settings.track == "operator":
        reference = operator_reference(settings.operator, settings.t_end)
        baselines = _operator_baselines(setup, reference)
    else:
        reference = hold_reference(setup.model, setup.X_init)
        f0 = setup.f0
        baselines = {"open_loop": lambda t: np.tile(f0[:, None], (1, np.size(t)))}
    true = bind(plant_problem(problem))  # the plant's crane, bound once like the model's
    progress(f"closed loop ({settings.solver}) ...")
    start = time.perf_counter()
    loop = run_closed_loop(setup, reference, realtime=realtime, true=true)
    wall = time.perf_counter() - start
    trajectories = {"closed_loop": plant_steady(loop.trajectory, problem, true)}
    progress("closed loop (lqr) ...")
    lqr = run_closed_loop(setup, reference, solver="lqr", realtime=realtime, true=true)
    trajectories["lqr"] = plant_steady(lqr.trajectory, problem, true)
    for key, f_of_t in baselines.items():
        progress(f"open loop: {key} ...")
        trajectories[key] = plant_steady(open_loop(problem, f_of_t, true=true), problem, true)
    m_true = float(true.problem.crane.m)
    metrics = {
        key: {**compute_metrics(tr, hold_start=T), **scenario_metrics(problem, tr, reference, T)}
        for key, tr in trajectories.items()
    }  # fmt: skip
    for key, run in (("closed_loop", loop), ("lqr", lqr)):
        metrics[key].update(loop_metrics(run, problem.mpc.sample_time, m_true))
    return {"loop": loop, "lqr_loop": lqr, "trajectories": trajectories, "metrics": metrics,
            "reference": reference, "wall_time_s": wall, "final_time": T}  # fmt: skip


def plant_steady(tr: Trajectory, problem: Problem, true: Setup) -> Trajectory:
    """``tr`` with the plant's own steady motion, the reference of every sway metric: on the
    true crane, under the steady wind (the lean, and the slewing speed and centrifugal
    radius the wind's torque on the column gives the drive), at the final rope length and at
    the references held over the run's last :data:`~.mpc_outputs.END_WINDOW_S` (a closed
    loop's last sample of a noisy command is not the command it holds)."""
    last = tr.t >= tr.t[-1] - END_WINDOW_S
    f_end = np.array([np.mean(tr["f1"][last]), np.mean(tr["f2"][last])])
    wind = problem.plant.wind if problem.plant else None
    return with_steady(tr, true, d=steady_wind(wind), f_end=f_end)


def check_events(problem: Problem) -> None:
    """An end time that cuts an event short is a bad input (``mpc.t_end``, exit 2), so is a
    settled wind without a steady motion to settle on (``plant.wind.settled``)."""
    settings = problem.mpc
    check_settled(problem)
    wind = problem.plant.wind if problem.plant else None
    events = []
    for name in ("gust_tangential", "gust_radial"):
        gust = getattr(wind, name, None) if wind else None
        if gust is not None:
            end = gust.start + gust.duration
            what = f"the {name.split('_')[1]} gust (plant.wind.{name}, ends at {end:g} s)"
            events.append((what, end))
    if settings.track == "operator":
        for key in ("slew", "hoist"):
            for t in getattr(settings.operator, key):
                try:
                    events.append((f"the joystick step mpc.operator.{key}.{t}", float(t)))
                except (TypeError, ValueError):
                    continue  # reported by key where the steps are read
    if settings.track == "optimal":
        events.append((f"the start-up (optimal.final_time = {problem.optimal.final_time:g} s)",
                       float(problem.optimal.final_time)))  # fmt: skip
    for what, end in events:
        if end >= settings.t_end:
            raise ProblemError(
                "mpc.t_end", f"is {settings.t_end:g} s: it cuts {what} short; "
                "expected a longer run (the metrics need the time after it)",
            )  # fmt: skip


def loop_metrics(loop: ClosedLoop, Ts: float, m_true: float) -> dict:
    """A loop's own figures: steps, fallbacks, real time, the mass estimate's convergence."""
    st = loop.step_times_s
    fallbacks = sum(r.fallback for r in loop.steps)
    timing = bool(st.max() < Ts and np.percentile(st, 99) < 0.5 * Ts)
    out = {
        "solver": loop.solver,
        "step_time_median_s": float(np.median(st)),
        "step_time_p99_s": float(np.percentile(st, 99)),
        "step_time_max_s": float(st.max()),
        "fallback_count": int(fallbacks),
        "fallback_fraction": fallbacks / len(loop.steps),
        "real_time": timing and fallbacks == 0,
    }
    if "m" in loop.estimated:
        m_hat = loop.estimates["p"][loop.estimated.index("m")]
        within = last_exit_time(loop.t, np.abs(m_hat - m_true) <= 0.05 * m_true)
        out["mass_estimate"] = {
            "true_kg": m_true, "initial_kg": float(m_hat[0]), "final_kg": float(m_hat[-1]),
            "error_fraction": float(abs(m_hat[-1] - m_true) / m_true),
            "within_5_percent_from_s": within,
        }  # fmt: skip
    return out


def summary(problem: Problem, study: dict) -> dict:
    """Content of ``mpc.json``."""
    loop: ClosedLoop = study["loop"]
    st = loop.step_times_s
    closed = study["metrics"]["closed_loop"]
    return {
        "problem": problem.name,
        "solver": problem.mpc.solver,
        "sample_time_s": problem.mpc.sample_time,
        "intervals": int(problem.mpc.intervals),  # both solvers (rti: checked = T_h/T_s)
        "step_times_s": st.tolist(),
        "step_time_median_s": closed["step_time_median_s"],
        "step_time_p99_s": closed["step_time_p99_s"],
        "step_time_max_s": closed["step_time_max_s"],
        "real_time": closed["real_time"],
        "iterations": [r.iterations for r in loop.steps],
        "failures": [k for k, r in enumerate(loop.steps) if not r.success],
        "fallbacks": [k for k, r in enumerate(loop.steps) if r.fallback],
        "fallback_count": closed["fallback_count"],
        "fallback_fraction": closed["fallback_fraction"],
        "overruns": loop.overruns,
        "closed_loop_wall_time_s": study["wall_time_s"],
        "calm_sway_rad": CALM_SWAY,
        "metrics": study["metrics"],
    }  # fmt: skip


#: The largest share of a run's steps that may fall back before the run is a failure.
MAX_FALLBACK_FRACTION = 0.05


def verdict(data: dict) -> str | None:
    """Why the closed loop did not do its job (``None``: it did): more than
    :data:`MAX_FALLBACK_FRACTION` of the steps fell back, or the commanded motion was not
    reached."""
    closed, n = data["metrics"]["closed_loop"], len(data["step_times_s"])
    reasons = []
    if closed["fallback_fraction"] > MAX_FALLBACK_FRACTION:
        reasons.append(f"{closed['fallback_count']} of {n} steps fell back "
                       f"(more than {MAX_FALLBACK_FRACTION:.0%})")  # fmt: skip
    if not closed["motion_reached"]:
        c = closed
        reasons.append(
            f"the commanded motion was not reached (column speed {c['speed_reached_rad_s']:.4g}"
            f" rad/s for {c['speed_asked_rad_s']:.4g}, lowering "
            f"{c['hoist_speed_reached_m_s']:.4g} m/s for {c['hoist_speed_asked_m_s']:.4g})"
        )  # fmt: skip
    return "; ".join(reasons) or None
