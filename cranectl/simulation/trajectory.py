"""The result type of a simulation: a time grid and named signals on it, and its CSV forms.

CSV files are UTF-8 with one header line; every column name carries its unit in brackets,
``t [s]``, ``M1 [N·m]`` (:data:`UNITS`), so a file read on its own says what it holds.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

#: Columns written to ``trajectory.csv``, in order (every name is a model output).
CSV_COLUMNS = (
    "t", "alpha", "beta", "phi", "psi", "x", "u",
    "alpha_dot", "beta_dot", "phi_dot", "psi_dot", "x_dot", "u_dot",
    "alpha_ddot", "beta_ddot", "phi_ddot", "psi_ddot", "x_ddot", "u_ddot",
    "M1", "M2", "M_el1", "M_el2", "M_rigid1",
    "nu", "nu_dot", "nu_ddot", "nu_r", "nu_t", "nu_r_dot", "nu_t_dot",
    "y", "P1", "P2", "f1", "f2", "energy",
)  # fmt: skip

_ANGLES = ("alpha", "beta", "phi", "psi", "nu", "nu_r", "nu_t")
#: Unit of every signal (SI; angles in rad). ``energy`` is the model's mechanical energy
#: T + P (kinetic plus potential, the Lagrangian's energies) [J]; ``y`` the load's height
#: coordinate of eq. (9) [m].
UNITS: dict[str, str] = {
    "t": "s",
    **{a: "rad" for a in _ANGLES},
    **{f"{a}_dot": "rad/s" for a in _ANGLES},
    **{f"{a}_ddot": "rad/s²" for a in _ANGLES},
    "x": "m", "u": "m", "x_dot": "m/s", "u_dot": "m/s", "x_ddot": "m/s²", "u_ddot": "m/s²",
    "M1": "N·m", "M2": "N·m", "M_el1": "N·m", "M_el2": "N·m", "M_rigid1": "N·m",
    "y": "m", "P1": "W", "P2": "W", "f1": "Hz", "f2": "Hz", "energy": "J",
}  # fmt: skip


def csv_header(columns: tuple[str, ...]) -> str:
    """``t [s],M1 [N·m],...``: each column with its unit (:data:`UNITS`)."""
    return ",".join(f"{c} [{UNITS[c]}]" if c in UNITS else c for c in columns)


def breakpoint_csv(
    t: np.ndarray,
    refs: np.ndarray,
    rated: tuple[tuple[float, float], ...],
    speed: tuple[bool, ...] = (False, False),
) -> str:
    """The converter references as a breakpoint table a drive can take.

    Parameters
    ----------
    t
        Knot times [s]; the references are linear between consecutive knots and constant
        after the last.
    refs
        Supply-frequency references at the knots, shape ``(2, len(t))`` [Hz].
    rated
        ``(f_n [Hz], omega_0 [rad/s])`` of the slewing and the hoist motor: the references
        are also given as the motor's synchronous speed ``f / f_n · omega_0`` [rpm] and as
        a percentage of the rated frequency.
    speed
        Per motor, whether its converter closes a speed loop: its reference is then the motor
        speed itself, ``n{k}_ref [rpm]`` (the same number, ``f / f_n · omega_0``).
    """
    cols = [np.asarray(t, dtype=float)] + [np.asarray(r, dtype=float) for r in refs]
    names = ["t [s]", "f1 [Hz]", "f2 [Hz]"]
    for k, (f_n, omega_0) in enumerate(rated, start=1):
        cols.append(refs[k - 1] / f_n * omega_0 * 60 / (2 * np.pi))
        names.append(f"n{k}_ref [rpm]" if speed[k - 1] else f"n{k}_sync [rpm]")
    for k, (f_n, _) in enumerate(rated, start=1):
        cols.append(100 * refs[k - 1] / f_n)
        names.append(f"f{k} [% of rated]")
    # Fixed decimals a drive's table takes: µs, µHz, 1e-4 rpm, 1e-5 % (solver noise of
    # 1e-28 Hz at a knot is a zero).
    fmt = ["%.6f"] * 3 + ["%.4f"] * len(rated) + ["%.5f"] * len(rated)
    buf = io.StringIO()
    data = np.column_stack(cols) + 0.0
    np.savetxt(buf, np.where(np.abs(data) < 5e-7, 0.0, data), delimiter=",",
               header=",".join(names), comments="", fmt=fmt)  # fmt: skip
    return buf.getvalue()


@dataclass(frozen=True)
class Trajectory:
    """A simulated (or re-simulated) motion.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Output times [s].
    signals : Mapping[str, ndarray]
        Named signals on ``t`` in SI units (see :data:`cranectl.model.OUTPUTS`), plus the
        supply frequencies ``f1, f2`` [Hz].
    steady : Mapping[str, float]
        The model's steady motion for the final supply frequencies (``phi_dot`` [rad/s],
        ``u_dot`` [m/s], ``nu_r`` [rad], ``M_el1`` [N m], ...), used by the metrics.
    method : str
        Integrator that produced it.
    stats : Mapping
        Integrator statistics and wall time.
    """

    t: np.ndarray
    signals: Mapping[str, np.ndarray]
    steady: Mapping[str, float] = field(default_factory=dict)
    method: str = ""
    stats: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "signals", MappingProxyType(dict(self.signals)))
        object.__setattr__(self, "steady", MappingProxyType(dict(self.steady)))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.t if name == "t" else self.signals[name]

    def csv_text(self, columns: tuple[str, ...] = CSV_COLUMNS, dt: float | None = None) -> str:
        """The trajectory as CSV text, one row per output time (every ``dt`` seconds if
        given, see :meth:`resampled`); the header names each column's unit."""
        tr = self if dt is None else self.resampled(dt)
        data = np.column_stack([tr[c] for c in columns])
        buf = io.StringIO()
        np.savetxt(buf, data, delimiter=",", header=csv_header(columns), comments="", fmt="%.10g")
        return buf.getvalue()

    def resampled(self, dt: float) -> Trajectory:
        """The motion every ``dt`` seconds from ``t[0]``: the output samples themselves where
        ``dt`` is a whole multiple of a uniform output step, else linear interpolation.

        Raises
        ------
        ValueError
            If ``dt`` is not positive.
        """
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        t = self.t[0] + np.arange(int(np.floor((self.t[-1] - self.t[0]) / dt + 1e-9)) + 1) * dt
        step = np.diff(self.t)
        ratio = dt / step[0] if step.size else 1.0
        if step.size and np.allclose(step, step[0]) and abs(ratio - round(ratio)) < 1e-6:
            keep = np.arange(0, len(self.t), int(round(ratio)))
            signals = {k: v[keep] for k, v in self.signals.items()}
            return Trajectory(self.t[keep], signals, self.steady, self.method, self.stats)
        signals = {k: np.interp(t, self.t, v) for k, v in self.signals.items()}
        return Trajectory(t, signals, self.steady, self.method, self.stats)

    def with_steady(self, steady: Mapping[str, float]) -> Trajectory:
        """The same motion with the steady reference its metrics are measured against."""
        return Trajectory(self.t, self.signals, steady, self.method, self.stats)

    def window(self, t_from: float) -> Trajectory:
        """The part with ``t >= t_from``."""
        keep = self.t >= t_from - 1e-12
        return Trajectory(
            self.t[keep], {k: v[keep] for k, v in self.signals.items()},
            self.steady, self.method, self.stats,
        )  # fmt: skip
