"""The closed-loop study's numbers, files and figures (the verb is :mod:`cranectl.cli.mpc`).

Scenario metrics (beside :func:`cranectl.analysis.metrics.compute_metrics`), all about the
plant's own steady motion in ``tr.steady`` (:func:`cranectl.studies.mpc.plant_steady`: the
true crane under the steady wind, from the model's equilibrium): its lean
``ν_t,lean ≈ −F_t/(m g)`` and its centrifugal radius, which the wind's torque on the column
moves too (the drive slews faster or slower under it):

* ``lean_rad`` (``ν_t`` of that motion); ``residual_radial_sway_rad`` and
  ``residual_tangential_sway_rad``: the largest components of the residual sway after
  ``hold_start`` (the planned motion's end; else the run's last third) about that motion
  (:func:`~cranectl.analysis.metrics.sway_components`: the radial one following the rope
  length); ``residual_sway_about_lean_rad`` their largest ``√(Δν_r² + Δν_t²)``;
* ``gust_recovery_s``: after the tangential gust's end, the time until ``|ν_t − ν_t,end|``
  stays ≤ 1e-3 rad (``ν_t,end``: the mean over the run's last 2 s), against
  ``pendulum_period_s``;
* speed tracking: ``speed_asked_rad_s`` (the last commanded column speed),
  ``speed_reached_rad_s`` (the mean over the run's last 2 s), ``speed_error_fraction``
  (their difference over the command, or over the largest command for a stop) and
  ``motion_reached`` (that error ≤ 5 %), the same for the lowering speed (``hoist_speed_*``, m/s);
* ``operator_steps``: per joystick step of the slewing speed, when the column speed reached
  the new value (within 5 % of it, or of the largest command for a stop), when the sway
  ``√((ν_r − z φ̇²/g)² + (ν_t − ν_t,lean)²)`` stayed ≤ 1e-3 rad after that, and the largest
  speed error from then (else from one pendulum period after reaching) until the next step,
  as a fraction of the command (of the largest command for a stop; ``None`` if the step
  ends first).
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure

from ..analysis.metrics import CALM_SWAY, last_exit_time, sway_components
from ..problem import Problem
from ..simulation.trajectory import Trajectory

SPEED_BAND = 0.05
#: The run's last seconds whose means are its end: the speeds reached, the references the
#: plant's steady motion is solved at, the gust recovery's end value [s].
END_WINDOW_S = 2.0


def scenario_metrics(problem: Problem, tr: Trajectory, reference, hold_start=None) -> dict:
    """The scenario metrics of the module docstring for one trajectory (``tr.steady``: the
    plant's steady motion)."""
    t = tr.t
    start = hold_start if hold_start is not None else t[0] + 2 * (t[-1] - t[0]) / 3
    last = t >= start - 1e-12
    nu_lean = float(tr.steady.get("nu_t", 0.0))
    d_r, d_t = (c[last] for c in sway_components(tr))
    out = {
        "pendulum_period_s": problem.pendulum_period,
        "lean_rad": nu_lean,
        "residual_radial_sway_rad": float(np.max(np.abs(d_r))),
        "residual_tangential_sway_rad": float(np.max(np.abs(d_t))),
        "residual_sway_about_lean_rad": float(np.max(np.hypot(d_r, d_t))),
    }
    wind = problem.plant.wind if problem.plant else None
    if wind is not None and wind.gust_tangential is not None:
        end = wind.gust_tangential.start + wind.gust_tangential.duration
        after = t >= end
        steady = float(np.mean(tr["nu_t"][t >= t[-1] - END_WINDOW_S]))
        calm = last_exit_time(t[after], np.abs(tr["nu_t"][after] - steady) <= CALM_SWAY)
        out["gust_end_s"] = end
        out["gust_recovery_s"] = None if calm is None else calm - end
    out.update(_speed_tracking(tr, reference))
    if reference.steps and not reference.track_frequencies:
        out["operator_steps"] = _operator_steps(problem, tr, reference, nu_lean)
    return out


def _speed_tracking(tr: Trajectory, reference) -> dict:
    """The speeds reached at the end against the last ones asked (module docstring)."""
    end = tr.t >= tr.t[-1] - END_WINDOW_S
    out = {}
    for key, row, signal, unit in (("speed", 0, "phi_dot", "rad_s"),
                                   ("hoist_speed", 1, "u_dot", "m_s")):  # fmt: skip
        asked = float(reference.values[row, -1])
        biggest = float(np.max(np.abs(reference.values[row])))
        reached = float(np.mean(tr[signal][end]))
        error = abs(reached - asked) / (abs(asked) or biggest or 1.0)
        out[f"{key}_asked_{unit}"] = asked
        out[f"{key}_reached_{unit}"] = reached
        out[f"{key}_error_fraction"] = error
        out[f"{key}_reached_ok"] = bool(error <= SPEED_BAND or (not biggest and not asked))
    out["motion_reached"] = bool(out["speed_reached_ok"] and out["hoist_speed_reached_ok"])
    return out


def _operator_steps(problem: Problem, tr: Trajectory, reference, nu_lean: float) -> list[dict]:
    t, omega = tr.t, tr["phi_dot"]
    radial = tr["nu_r"] - problem.crane.z * omega**2 / problem.crane.g
    sway = np.hypot(radial, tr["nu_t"] - nu_lean)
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
            # Tracking, not the approach (at `reached` the error is the band's edge): from
            # the load's calm (else one pendulum period after reaching) to the next step.
            settled = row["calm_after_reached_s"]
            since = reached + (problem.pendulum_period if settled is None else settled)
            held = window & (t >= since)
            row["speed_error_fraction"] = (
                float(np.max(np.abs(omega[held] - v)) / (abs(v) or v_max)) if held.any() else None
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


def _gust_window(problem: Problem, *axes) -> None:
    """Shade the tangential gust on each axis (labelled on the first)."""
    wind = problem.plant.wind if problem.plant else None
    gust = wind.gust_tangential if wind else None
    if gust is None:
        return
    for k, ax in enumerate(axes):
        ax.axvspan(gust.start, gust.start + gust.duration, color="0.85", zorder=0,
                   label="gust" if k == 0 else None)  # fmt: skip


def figures(problem: Problem, study: dict) -> dict[str, Figure]:
    """Plant vs estimate, sway per strategy (about the lean), speed, commands, the load-mass
    estimate, step times against the sample time."""
    out = {
        "estimate": _estimate_figure(problem, study),
        "sway": _sway_figure(problem, study),
        "commands": _commands_figure(problem, study),
        "step_times": _steps_figure(problem, study),
    }
    if "m" in study["loop"].estimated:
        out["mass"] = _mass_figure(problem, study)
    return out


def _estimate_figure(problem: Problem, study: dict) -> Figure:
    loop, tr = study["loop"], study["trajectories"]["closed_loop"]
    fig = Figure(figsize=(9, 6))
    axes = fig.subplots(2, 2)
    labels = {"phi_dot": "column speed φ̇ [rad/s]", "phi": "column angle φ [rad]",
              "x": "load radius x [m]", "u": "rope length u [m]"}  # fmt: skip
    for ax, (k, name) in zip(
        axes.ravel(), ((8, "phi_dot"), (2, "phi"), (4, "x"), (5, "u")), strict=True
    ):
        ax.plot(tr.t, tr[name], label="plant")
        ax.plot(loop.t, loop.estimates["x"][k], "--", label="estimate")
        ax.set_title(labels[name])
        ax.set_xlabel("t [s]")
    axes[0, 0].legend()
    fig.suptitle(f"{problem.name}: plant and estimate ({problem.mpc.solver} closed loop)")
    fig.tight_layout()
    return fig


def _sway_figure(problem: Problem, study: dict) -> Figure:
    fig = Figure(figsize=(9, 7))
    ax_t, ax_r, ax_v = fig.subplots(3, 1, sharex=True)
    nu_lean = study["metrics"]["closed_loop"]["lean_rad"]
    for key, t in study["trajectories"].items():
        ax_t.plot(t.t, 1e3 * (t["nu_t"] - nu_lean), label=key)
        ax_r.plot(t.t, 1e3 * (t["nu_r"] - t.steady.get("nu_r", 0.0)), label=key)
        ax_v.plot(t.t, t["phi_dot"], label=key)
    ax_t.set_ylabel("ν_t − lean [mrad]")
    ax_r.set_ylabel("ν_r − steady [mrad]")
    ax_v.set_ylabel("φ̇ [rad/s]")
    ax_v.plot(study["reference"].t, study["reference"].values[0], "k:", label="asked")
    ax_v.set_xlabel("t [s]")
    _gust_window(problem, ax_t, ax_r, ax_v)
    ax_t.legend(fontsize="small", ncol=2)
    ax_v.legend(fontsize="small", ncol=2)
    ax_t.set_title(f"{problem.name}: sway about the steady lean ({1e3 * nu_lean:.2f} mrad) "
                   "and column speed per strategy")  # fmt: skip
    fig.tight_layout()
    return fig


def _commands_figure(problem: Problem, study: dict) -> Figure:
    loop = study["loop"]
    fig = Figure(figsize=(9, 4))
    ax = fig.subplots()
    ax.plot(loop.t, loop.references[0], label="f1 (slewing)")
    ax.plot(loop.t, loop.references[1], label="f2 (hoist)")
    ax.set_ylabel("converter reference [Hz]")
    ax.set_xlabel("t [s]")
    ax.set_title(f"{problem.name}: the {problem.mpc.solver} closed loop's converter references")
    _gust_window(problem, ax)
    ax.legend()
    return fig


def _steps_figure(problem: Problem, study: dict) -> Figure:
    loop, Ts = study["loop"], problem.mpc.sample_time
    fig = Figure(figsize=(9, 4))
    ax = fig.subplots()
    ax.plot(loop.t, 1e3 * loop.step_times_s, ".", label="step time")
    fb = [k for k, r in enumerate(loop.steps) if r.fallback]
    if fb:
        ax.plot(loop.t[fb], 1e3 * loop.step_times_s[fb], "rx", label=f"fallback ({len(fb)})")
    ax.axhline(1e3 * Ts, color="r", label="sample time")
    ax.axhline(0.5e3 * Ts, color="r", ls="--", label="half the sample time")
    ax.set_ylabel("[ms]")
    ax.set_xlabel("t [s]")
    ax.set_title(f"{problem.name}: {problem.mpc.solver} step times (update + feedback)")
    ax.legend()
    return fig


def _mass_figure(problem: Problem, study: dict) -> Figure:
    loop = study["loop"]
    fig = Figure(figsize=(9, 4))
    ax = fig.subplots()
    ax.plot(loop.t, loop.estimates["p"][loop.estimated.index("m")], label="estimate")
    me = study["metrics"]["closed_loop"].get("mass_estimate", {})
    if me:
        ax.axhline(me["true_kg"], color="k", ls=":", label="plant")
    ax.axhline(problem.crane.m, color="0.5", ls="--", label="nominal (the model's)")
    ax.set_ylabel("load mass [kg]")
    ax.set_xlabel("t [s]")
    ax.set_title(f"{problem.name}: the load mass learnt online")
    ax.legend()
    return fig
