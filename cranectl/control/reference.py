"""What the MPC tracks: the open-loop optimal motion, an operator's joystick, or a hold.

A :class:`Reference` gives the four signals of :data:`cranectl.optimal.horizon.TRACKED`
(column speed φ̇ [rad/s], lowering speed u̇ [m/s], converter references f₁, f₂ [Hz]) at any
time, so the controller can fill the horizon's knots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemError
from ..problem.mpc_schema import Operator
from ..simulation.trajectory import Trajectory


@dataclass(frozen=True)
class Reference:
    """Piecewise-linear reference signals through samples ``values (4, n)`` at ``t (n,)``.

    ``preview``: whether the controller may see the future (a planned motion) or only the
    present value (an operator's joystick: held over the horizon).
    ``track_frequencies``: whether the converter references are tracked (the optimal
    start-up) or free (the operator and hold: only the speeds are commanded).
    """

    t: np.ndarray
    values: np.ndarray
    preview: bool = True
    track_frequencies: bool = True
    steps: tuple[float, ...] = ()
    #: The planned motion's sway ``(ν_r, ν_t, ν̇_r, ν̇_t) (4, n)`` at ``t`` (``None``: the
    #: steady sway is the reference), for a controller that tracks the whole motion.
    sway: np.ndarray | None = None

    def at(self, t: np.ndarray) -> np.ndarray:
        """The signals at times ``t`` (held before the first and after the last sample)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.vstack([np.interp(t, self.t, v) for v in self.values])

    def sway_knots(self, t_now: float, offsets: np.ndarray) -> np.ndarray | None:
        """The planned sway's knot values ``(4, len(offsets))`` (``None`` without a plan)."""
        if self.sway is None:
            return None
        t = t_now + np.asarray(offsets)
        return np.vstack([np.interp(t, self.t, v) for v in self.sway])

    def knots(self, t_now: float, offsets: np.ndarray) -> np.ndarray:
        """The knot values ``(4, len(offsets))`` of a horizon starting at ``t_now``."""
        if self.preview:
            return self.at(t_now + np.asarray(offsets))
        return np.tile(self.at(t_now), (1, len(offsets)))


def optimal_reference(tr: Trajectory) -> Reference:
    """Track an open-loop optimal (re-simulated) motion ``tr``."""
    sway = np.vstack([tr["nu_r"], tr["nu_t"], tr["nu_r_dot"], tr["nu_t_dot"]])
    return Reference(tr.t, np.vstack([tr["phi_dot"], tr["u_dot"], tr["f1"], tr["f2"]]), sway=sway)


def hold_reference(model, X0: np.ndarray) -> Reference:
    """Keep the initial motion: its speeds and converter references ``X0 = (x, f)``."""
    x, f = model.split(X0)
    s = model.state(x)
    values = np.array([[s.phi_dot], [s.u_dot], *([fi] for fi in f)])
    # Only the speeds are held: tracking f₀ too would fight the disturbance estimate (a
    # constant wind needs other references for the same speed) and leave a speed offset.
    return Reference(np.zeros(1), values, preview=False, track_frequencies=False)


def _steps(mapping: dict, key: str) -> tuple[np.ndarray, np.ndarray]:
    """Times and speeds of a ``{t: speed}`` mapping, checked (``ProblemError`` by key)."""
    if not mapping:
        raise ProblemError(key, "is empty; expected at least {0: speed}")
    items = []
    for t, v in mapping.items():
        try:
            t_f, v_f = float(t), float(v)
        except (TypeError, ValueError):
            raise ProblemError(f"{key}.{t}", f"is {v!r}; expected numbers {{t: speed}}") from None
        if not (math.isfinite(t_f) and math.isfinite(v_f)) or t_f < 0:
            raise ProblemError(f"{key}.{t}", "expected a time >= 0 and a finite speed")
        items.append((t_f, v_f))
    items.sort()
    return np.array([a for a, _ in items]), np.array([b for _, b in items])


def operator_reference(operator: Operator, t_end: float) -> Reference:
    """The joystick's steps and holds (no preview: the operator's next move is unknown)."""
    ts, vs = _steps(operator.slew, "mpc.operator.slew")
    th, vh = _steps(operator.hoist, "mpc.operator.hoist")
    # A step is a jump: sample each signal just before and at each step time.
    grid = np.unique(np.concatenate([[0.0, t_end], ts, th, ts - 1e-9, th - 1e-9]))
    grid = grid[(grid >= 0) & (grid <= t_end)]

    def held(times, values):
        idx = np.searchsorted(times, grid, side="right") - 1
        return np.where(idx >= 0, values[np.maximum(idx, 0)], 0.0)

    values = np.vstack([held(ts, vs), held(th, vh), np.zeros_like(grid), np.zeros_like(grid)])
    steps = tuple(sorted(set(ts.tolist()) | set(th.tolist())))
    return Reference(grid, values, preview=False, track_frequencies=False, steps=steps)
