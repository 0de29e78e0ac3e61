"""The steady reference a trajectory's metrics are measured against.

A documented helper of the analysis: it runs the model's equilibrium (Newton) at the final
commands, so :mod:`cranectl.analysis.metrics` only reads numbers.
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError
from ..model import CraneModel, equilibrium

#: Keys of :func:`steady_reference` (``nu_r_du`` and ``u`` only while lowering goes on).
STEADY_KEYS = (
    "phi_dot", "alpha_dot", "u_dot", "x_dot", "nu_r", "nu_t", "nu", "M_el1", "M_el2", "M1", "M2",
    "P1",
)  # fmt: skip


def steady_reference(
    model: CraneModel, p: np.ndarray, u: float, f: np.ndarray, d: np.ndarray | None = None
) -> dict:
    """Steady motion at supply frequencies ``f`` and rope length ``u``, if there is one;
    ``d``: under the steady disturbance (a plant's steady wind, :data:`model.disturbance`
    order; None: calm).

    Returns the model's outputs in that motion (:data:`STEADY_KEYS`), and the slope
    ``nu_r_du`` of the steady radial sway with the rope length; empty if the model has
    no steady motion there.

    The motion is :func:`cranectl.model.equilibrium.paying_out`: while the rope pays out the
    load's radius grows with it (``ẋ = (dx/du) U``, the Coriolis tilt ``ν_t ≈ 2Ωẋ/g``), the
    same steady motion the OCP's end rows aim at. Under a tangential wind it holds the lean
    (``ν_t ≈ −F_t/(m g)``) and the slewing speed and centrifugal radius the wind's torque
    on the column gives the drive.
    """
    du, u = 0.5, float(u)
    try:
        st, shorter = equilibrium.paying_out(model, p, u, f, du, d=d)
    except ProblemError:
        return {}
    y = np.array(model.outputs(st.x, st.tau, p)).ravel()
    out = dict(zip(model.output_names, y, strict=True))
    summary = {k: float(out[k]) for k in STEADY_KEYS}
    if shorter is not None:
        # While lowering goes on, the steady sway position moves with the rope length; its
        # slope lets the metrics follow it (ν_r,ss(u) = ν_r,ss(u_end) + slope (u − u_end)).
        z = model.params(p).z
        summary["nu_r_du"] = (summary["nu_r"] - (model.state(shorter.x).x - z) / (u - du)) / du
        summary["u"] = u
    return summary
