"""Simulation of the control model (:mod:`cranectl.model.reduced`) with IDAS.

As for the full model (:mod:`.simulator`), the integrated state is the model state
extended by the supply frequencies, ``X = (x, f₁, f₂)``, whose rates are the input,
piecewise constant on the output grid; a :class:`~.programs.SupplyProgram` drives both
models alike. The control model is not stiff (its largest |λ| is ~1.6 1/s), so an
explicit-friendly integrator takes few steps. IDAS, as for the full model: CVODES
(BDF, same tolerances) failed its error test where a braking ramp ends at rest.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..model.reduced import ReducedModel
from .programs import SupplyProgram
from .simulator import call_with_arrays
from .trajectory import Trajectory


class ControlSimulator:
    """IDAS on the control model, built once for a grid; :meth:`run` many times."""

    def __init__(self, model: ReducedModel, t_grid: np.ndarray, rtol=1e-8, atol=1e-10):
        self.model, self.t_grid = model, np.asarray(t_grid, dtype=float)
        nx = model.nx
        X, w = ca.SX.sym("X", nx + 2), ca.SX.sym("w", 2)
        p = ca.SX.sym("p", model.n_p)
        ode = ca.vertcat(model.f(X[:nx], X[nx:], p), w)
        opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 10000}
        dae = {"x": X, "u": w, "p": p, "ode": ode}
        t0, grid = float(self.t_grid[0]), list(self.t_grid[1:])
        self._integrator = ca.integrator("control_sim", "idas", dae, t0, grid, opts)
        signals = ca.Function("signals", [X, p], [model.outputs(X[:nx], X[nx:], p)])
        self._signals = signals.map("signals_on_grid", "serial", len(self.t_grid), [1], [])

    def run(self, x0: np.ndarray, p: np.ndarray, program: SupplyProgram) -> Trajectory:
        """Integrate from the control state ``x0`` under ``program``; every model output."""
        X0 = np.concatenate([np.asarray(x0, dtype=float), program.f0])
        args = {"x0": X0, "p": p, "u": program.inputs}
        (xf,) = call_with_arrays(self._integrator, args, ["xf"])
        X = np.hstack([X0[:, None], xf])
        (y,) = call_with_arrays(self._signals, [X, p], [0])
        signals = dict(zip(self.model.output_names, y, strict=True))
        signals.update(zip(self.model.input_names, self.model.split(X)[1], strict=True))
        return Trajectory(self.t_grid.copy(), signals, {}, "cvodes (control model)")
