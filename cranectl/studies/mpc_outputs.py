"""The closed-loop study's numbers, files and figures (the verb is :mod:`cranectl.cli.mpc`).

Scenario metrics (beside :func:`cranectl.analysis.metrics.compute_metrics`):

* ``gust_recovery_s``: after the tangential gust's end, the time until ``|ν_t − ν_t,end|``
  stays ≤ 1e-3 rad (``ν_t,end``: the mean over the run's last 2 s), against
  ``pendulum_period_s``;
* ``operator_steps``: per joystick step of the slewing speed, when the column speed reached
  the new value (within 5 % of it, or of the largest command for a stop), when the sway
  ``√((ν_r − z φ̇²/g)² + ν_t²)`` stayed ≤ 1e-3 rad after that, and the largest speed error
  until the next step as a fraction of the command;
* ``residual_radial_sway_rad`` and ``residual_tangential_sway_rad``: the components of the
  residual sway over the run's last third (radial: about the steady centrifugal position).
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure

from ..analysis.metrics import CALM_SWAY, last_exit_time
from ..problem import Problem
from ..simulation.trajectory import Trajectory

SPEED_BAND = 0.05


def scenario_metrics(problem: Problem, tr: Trajectory, reference) -> dict:
    """The scenario metrics of the module docstring for one trajectory."""
    t = tr.t
    last = t >= t[0] + 2 * (t[-1] - t[0]) / 3
    nu_r_ss = tr.steady.get("nu_r", 0.0)
    out = {
        "pendulum_period_s": problem.pendulum_period,
        "residual_radial_sway_rad": float(np.max(np.abs(tr["nu_r"][last] - nu_r_ss))),
        "residual_tangential_sway_rad": float(np.max(np.abs(tr["nu_t"][last]))),
    }
    wind = problem.plant.wind if problem.plant else None
    if wind is not None and wind.gust_tangential is not None:
        end = wind.gust_tangential.start + wind.gust_tangential.duration
        after = t >= end
        steady = float(np.mean(tr["nu_t"][t >= t[-1] - 2.0]))
        calm = last_exit_time(t[after], np.abs(tr["nu_t"][after] - steady) <= CALM_SWAY)
        out["gust_end_s"] = end
        out["gust_recovery_s"] = None if calm is None else calm - end
    if reference.steps and not reference.track_frequencies:
        out["operator_steps"] = _operator_steps(problem, tr, reference)
    return out


def _operator_steps(problem: Problem, tr: Trajectory, reference) -> list[dict]:
    t, omega = tr.t, tr["phi_dot"]
    sway = np.hypot(tr["nu_r"] - problem.crane.z * omega**2 / problem.crane.g, tr["nu_t"])
    times = list(reference.steps) + [float(t[-1])]
    v_max = float(np.max(np.abs(reference.values[0]))) or 1.0
    rows = []
    for a, b in zip(times[:-1], times[1:], strict=True):
        v = float(reference.at(a + 1e-6)[0, 0])
        band = SPEED_BAND * (abs(v) if v else v_max)
        window = (t >= a) & (t < b)
        inside = np.abs(omega[window] - v) <= band
        reached = float(t[window][np.argmax(inside)]) if inside.any() else None
        row = {"t_step_s": a, "speed_rad_s": v, "reached_s": reached}
        if reached is not None:
            after = window & (t >= reached)
            calm = last_exit_time(t[after], sway[after] <= CALM_SWAY)
            row["calm_after_reached_s"] = None if calm is None else calm - reached
            row["speed_error_fraction"] = float(
                np.max(np.abs(omega[after] - v)) / (abs(v) or v_max)
            )
        rows.append(row)
    return rows


def _csv(columns: dict[str, np.ndarray]) -> str:
    buf = io.StringIO()
    data = np.column_stack(list(columns.values()))
    np.savetxt(buf, data, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")
    return buf.getvalue()


def estimates_csv(loop) -> str:
    """``estimates.csv``: the EKF's state, disturbance, estimated parameters (the load mass)
    and standard deviations per sample."""
    from ..model import ModelOptions, build_model

    model = build_model(ModelOptions())  # the layout only: every model option shares it
    cols = {"t [s]": loop.t}
    cols.update({f"{n}_hat": v for n, v in model.state(loop.estimates["x"]).dict().items()})
    units = {"F_r": "N", "F_t": "N", "M_d": "N·m"}
    for n, v in model.disturbance(loop.estimates["d"]).dict().items():
        cols[f"{n}_hat [{units[n]}]"] = v
    for k, n in enumerate(loop.estimated):
        cols[f"{n}_hat [kg]" if n == "m" else f"{n}_hat"] = loop.estimates["p"][k]
    cols.update(
        {f"std_z{k}": loop.estimates["std"][k] for k in range(loop.estimates["std"].shape[0])}
    )
    return _csv(cols)


def controls_csv(loop) -> str:
    """``controls.csv``: the applied rates, references, step times and solver outcomes."""
    return _csv({
        "t [s]": loop.t, "f1 [Hz]": loop.references[0], "f2 [Hz]": loop.references[1],
        "f1_dot [Hz/s]": loop.rates[0], "f2_dot [Hz/s]": loop.rates[1],
        "step_time [s]": loop.step_times_s,
        "iterations": np.array([r.iterations for r in loop.steps]),
        "fallback": np.array([int(r.fallback) for r in loop.steps]),
    })  # fmt: skip


def figures(problem: Problem, study: dict) -> dict[str, Figure]:
    """Plant vs estimate, sway per strategy, commands, step times against the sample time."""
    loop, trs = study["loop"], study["trajectories"]
    tr = trs["closed_loop"]
    fig1 = Figure(figsize=(9, 6))
    axes = fig1.subplots(2, 2)
    for ax, (k, name) in zip(
        axes.ravel(), ((8, "phi_dot"), (2, "phi"), (4, "x"), (5, "u")), strict=True
    ):
        ax.plot(tr.t, tr[name], label="plant")
        ax.plot(loop.t, loop.estimates["x"][k], "--", label="estimate")
        ax.set_title(name)
    axes[0, 0].legend()
    fig2 = Figure(figsize=(9, 6))
    ax_t, ax_r = fig2.subplots(2, 1, sharex=True)
    for key, t in trs.items():
        ax_t.plot(t.t, t["nu_t"], label=key)
        ax_r.plot(t.t, t["nu_r"], label=key)
    ax_t.set_ylabel("nu_t [rad]")
    ax_r.set_ylabel("nu_r [rad]")
    ax_r.set_xlabel("t [s]")
    ax_t.legend()
    fig3 = Figure(figsize=(9, 4))
    ax = fig3.subplots()
    ax.plot(loop.t, loop.references.T, label=["f1", "f2"])
    ax.set_ylabel("converter references [Hz]")
    fig4 = Figure(figsize=(9, 4))
    ax = fig4.subplots()
    Ts = problem.mpc.sample_time
    ax.plot(loop.t, loop.step_times_s, ".", label="step time")
    ax.axhline(Ts, color="r", label="sample time")
    ax.axhline(0.5 * Ts, color="r", ls="--", label="half the sample time")
    ax.set_ylabel("[s]")
    ax.legend()
    return {"estimate": fig1, "sway": fig2, "commands": fig3, "step_times": fig4}
