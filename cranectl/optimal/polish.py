"""Polish of a control-model optimum on the full model, where its re-simulation needs it.

An optimum computed on the control model (``optimal.model: control``) is re-simulated on
the full model like any other (:mod:`.resimulation`). Where the full model's residual sway
over the hold then exceeds ``optimal.residual_sway`` (the reduction's error shows at the
end, where the sway should be nil), the optimum is polished by a full-model collocation
solve whose initial guess is the control optimum mapped to the full model's states
(:attr:`~cranectl.model.reduced.ReducedModel.to_full`, rope-stretch coordinates). What was
done is recorded in ``solver.json`` (``polish``), with both residuals.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import OCPError
from ..model import Names
from ..model.reduced import build_reduced_model
from ..problem import Problem, bind
from ..transcription import Guess, Transcription
from .blocks import PEAK, REFERENCES
from .resimulation import OptimalResult, resimulated
from .statement import CraneOCP, build_crane_ocp
from .terminal import settings


def polished(problem: Problem, result: OptimalResult, compile: bool = False) -> OptimalResult:
    """``result`` if its full-model residual sway is within the bound, else polished."""
    opt = settings(problem)
    residual = float(result.metrics["residual_sway_rad"])
    note = {
        "residual_sway_bound_rad": opt.residual_sway,
        "control_optimum_residual_sway_rad": residual,
    }
    if residual <= opt.residual_sway:
        stats = {**result.stats, **note, "polish": "none: within optimal.residual_sway"}
        return dataclasses.replace(result, stats=stats)
    full = problem.replace(
        optimal=dataclasses.replace(opt, model="full", transcription="collocation", solver="ipopt")
    )
    setup = bind(full)
    cocp = build_crane_ocp(setup)
    options = {"max_iter": 1000, "tol": 1e-8, **opt.ipopt}
    tr = Transcription(cocp.ocp, cocp.method, options, verbose=False, compile=compile)
    P = cocp.numbers(setup).parameters
    sol = tr.solve(p=P, guess=full_guess(problem, result, cocp, setup.p))
    if not sol.success:
        raise OCPError(
            f"the control-model optimum left {residual:.3g} rad of residual sway on the full "
            f"model (bound {opt.residual_sway:g}) and its full-model polish failed: "
            f"IPOPT says {sol.status} after {sol.iterations} iterations"
        )
    out = resimulated(
        setup, cocp, sol, result.build_time_s + tr.build_time_s,
        solver="ipopt", transcription=f"{result.transcription} + collocation polish",
        model="control + full polish",
    )  # fmt: skip
    stats = {
        **note,
        "polish": "full-model collocation warm-started from the control optimum",
        "control_solve_time_s": result.solve_time_s,
        "polish_solve_time_s": sol.solve_time_s,
        "polish_iterations": sol.iterations,
    }
    return dataclasses.replace(
        out, solve_time_s=result.solve_time_s + sol.solve_time_s, stats=stats
    )


def full_guess(problem: Problem, result: OptimalResult, cocp: CraneOCP, p) -> Guess:
    """The control optimum as a guess of the full model's OCP (rope-stretch coordinates)."""
    control = build_reduced_model(problem.model)
    X = np.asarray(result.solution.x_grid)
    # The control OCP's state (blocks.variables): the model's, the references, the peak.
    states = Names((*control.state_names, *REFERENCES, PEAK), None, "control OCP state")
    x_c, f = states.take(X, control.state_names), states.take(X, REFERENCES)
    rest = states.take(X, [*REFERENCES, PEAK])  # as in the full OCP
    x_full = np.array(control.to_full.map(X.shape[1])(x_c, f, p))
    Y = cocp.variables.coords.from_model(np.vstack([x_full, rest]))
    return Guess(x=Y, u=np.asarray(result.solution.u), T=float(result.solution.T))
