"""Figures of merit of a trajectory; the one place every reported number is computed.

The simulator, the optimiser and the comparison all call :func:`compute_metrics` on
(re-)simulated trajectories, and :data:`DEFINITIONS` is the text the README and the
reports print for each name.
"""

from __future__ import annotations

import math

import numpy as np

from ..simulation.trajectory import Trajectory

#: Speed band of the settle time, as a fraction of the peak column speed.
SETTLE_BAND = 0.02
#: Calm: residual sway at most this [rad] and the column speed within CALM_SPEED_BAND.
CALM_SWAY = 1e-3
CALM_SPEED_BAND = 0.01

DEFINITIONS: dict[str, str] = {
    "final_speed_slew_rad_s": (
        "mean column speed φ̇ over the last third of the hold phase [rad/s]: the speed the "
        "manoeuvre ends at"
    ),
    "peak_sway_rad": "max over the run of the rope deviation ν = √(ν_r² + ν_t²) [rad]",
    "residual_sway_rad": (
        "max over the hold phase of the distance of (ν_r, ν_t) from the model's steady "
        "position at the final commands (centrifugal ν_r; ν_t ≈ 2Ωẋ/g, the Coriolis tilt "
        "while the rope pays out) [rad]; for a sway A·sin ωt about the steady position it is A"
    ),
    "calm_time_s": (
        f"first time after which the distance of (ν_r, ν_t) from the steady position stays "
        f"≤ {CALM_SWAY:g} rad and |φ̇ − Ω_ss| ≤ {CALM_SPEED_BAND:.0%} of the peak column "
        "speed [s]"
    ),
    "settle_time_slew_s": (
        f"first time after which |φ̇ − Ω_ss| stays ≤ {SETTLE_BAND:.0%} of the peak column "
        "speed (Ω_ss: the model's steady slewing speed at the final commands) [s]"
    ),
    "peak_elastic_torque_slew_Nm": "max |M_el1|, M_el1 = C₁(φ − α) [N·m]",
    "steady_elastic_torque_slew_Nm": (
        "|M_el1| in the model's steady motion at the final commands [N·m]"
    ),
    "dynamic_factor_slew": (
        "max |M_el1| / max |M_rigid|, M_rigid = M₀ + J/(I₁ + J)(M₁ − M₀), J = I₃ + m x²: the "
        "transmission torque the same drive torque would cause with rigid links [-]"
    ),
    "peak_drive_torque_slew_Nm": "max |M₁| at the column axis [N·m]",
    "peak_drive_torque_hoist_Nm": "max |M₂| at the drum axis [N·m]",
    "peak_elastic_torque_hoist_Nm": "max |M_el2|, M_el2 = C₂ r (n u − β r) [N·m]",
    "peak_power_slew_W": "max |P₁|, P₁ = M₁ α̇ [W]",
    "energy_slew_J": "∫ P₁ dt over the run [J]",
    "energy_hoist_J": "∫ P₂ dt over the run, P₂ = M₂ β̇ (negative: regenerated) [J]",
    "final_time_s": "end of the commanded manoeuvre (direct-on-line: the settle time) [s]",
}


def compute_metrics(
    tr: Trajectory, hold_start: float | None = None, manoeuvre_end: float | None = None
) -> dict[str, float | None]:
    """All metrics of :data:`DEFINITIONS` for one trajectory.

    Parameters
    ----------
    tr
        The (re-)simulated trajectory; ``tr.steady`` must hold the model's steady motion.
    hold_start
        Start of the hold phase for ``residual_sway_rad`` (default: the last third).
    manoeuvre_end
        End of the commanded manoeuvre (default: the settle time).

    Returns
    -------
    dict
        Metric name -> value; ``None`` where a time is never reached in the run.
    """
    t = tr.t
    omega = tr["phi_dot"]
    omega_ss = tr.steady.get("phi_dot", omega[-1])
    peak_speed = float(np.max(np.abs(omega)))
    speed_dev = np.abs(omega - omega_ss)
    sway_dev = sway_deviation(tr)
    if hold_start is None:
        hold_start = t[0] + 2 * (t[-1] - t[0]) / 3
    hold = t >= hold_start - 1e-12
    settle = last_exit_time(t, speed_dev <= SETTLE_BAND * peak_speed)
    calm = last_exit_time(t, (sway_dev <= CALM_SWAY) & (speed_dev <= CALM_SPEED_BAND * peak_speed))
    m_rigid = float(np.max(np.abs(tr["M_rigid1"])))
    late = t >= hold_start + 2 * (t[-1] - hold_start) / 3 - 1e-12
    values = {
        "final_speed_slew_rad_s": float(np.mean(omega[late])),
        "peak_sway_rad": float(np.max(tr["nu"])),
        "residual_sway_rad": float(np.max(sway_dev[hold])),
        "calm_time_s": calm,
        "settle_time_slew_s": settle,
        "peak_elastic_torque_slew_Nm": float(np.max(np.abs(tr["M_el1"]))),
        "steady_elastic_torque_slew_Nm": abs(tr.steady.get("M_el1", math.nan)),
        "dynamic_factor_slew": float(np.max(np.abs(tr["M_el1"]))) / m_rigid,
        "peak_drive_torque_slew_Nm": float(np.max(np.abs(tr["M1"]))),
        "peak_drive_torque_hoist_Nm": float(np.max(np.abs(tr["M2"]))),
        "peak_elastic_torque_hoist_Nm": float(np.max(np.abs(tr["M_el2"]))),
        "peak_power_slew_W": float(np.max(np.abs(tr["P1"]))),
        "energy_slew_J": trapezoid(tr["P1"], t),
        "energy_hoist_J": trapezoid(tr["P2"], t),
        "final_time_s": settle if manoeuvre_end is None else float(manoeuvre_end),
    }
    return {k: (None if v is None or not math.isfinite(v) else v) for k, v in values.items()}


def sway_deviation(tr: Trajectory) -> np.ndarray:
    """Distance of ``(ν_r, ν_t)`` from the steady position ``(ν_r_ss, ν_t_ss)`` at each time:
    ``√(Δν_r² + Δν_t²)`` of :func:`sway_components`."""
    return np.hypot(*sway_components(tr))


def sway_components(tr: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """``(ν_r − ν_r_ss, ν_t − ν_t_ss)`` at each time, about the steady motion in ``tr.steady``.

    ``ν_r_ss`` follows the rope length while the load is still being lowered (to first
    order, from the slope in ``tr.steady``).
    """
    nu_r_ss = tr.steady.get("nu_r", 0.0)
    if "nu_r_du" in tr.steady:
        nu_r_ss = nu_r_ss + tr.steady["nu_r_du"] * (tr["u"] - tr.steady["u"])
    return tr["nu_r"] - nu_r_ss, tr["nu_t"] - tr.steady.get("nu_t", 0.0)


def last_exit_time(t: np.ndarray, inside: np.ndarray) -> float | None:
    """First time after which ``inside`` holds to the end; ``None`` if it fails at the end."""
    if not inside[-1]:
        return None
    outside = np.nonzero(~inside)[0]
    return float(t[0]) if outside.size == 0 else float(t[outside[-1] + 1])


def trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """``∫ y dt`` by the trapezoidal rule."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))
