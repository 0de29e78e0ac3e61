"""``cranectl robustness``: commands designed on the nominal crane, run on cranes that differ.

Every strategy of ``compare`` (the optimal references and each baseline's program) is
computed once for the nominal crane, then simulated unchanged on cranes whose rope length
(``initial.u0``), load mass (``crane.m``), slewing motor's critical slip (its rotor
resistance, :data:`PERTURBATIONS`) or resistance torque (``crane.M0``) is off by a fraction
``e``; each run starts from that crane's own initial state (under the nominal initial
references: the commands are the same) and is measured against that crane's own steady
motion.
The cranes are independent tasks on the Dask engine (:mod:`cranectl.studies.engine`: a local
cluster, or ``--scheduler``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from ..analysis import fronts
from ..analysis.metrics import compute_metrics
from ..errors import CraneError, ProblemError
from ..optimal import Optimizer
from ..optimal.robust import RobustOptimizer
from ..problem import Problem, bind
from ..problem.setup import under_references
from ..simulation import SupplyProgram, run_program, simulator_for
from ..simulation.baselines import baseline_strategies, design_mode
from ..simulation.strategies import Strategy
from .compare import LABELS
from .engine import EngineOptions, TaskFailure, run_tasks
from .ranges import parse_values

#: Perturbation (a crane quantity off by a fraction) -> (section, key) in the problem;
#: ``critical_slip`` is the slewing motor's rotor resistance
#: (:meth:`cranectl.problem.schema.Motor.with_slip_error`, through ``motors.slew.omega_n``),
#: ``resistance`` the resistance torque ``crane.M0``.
PERTURBATIONS = {
    "rope_length": ("initial", "u0"),
    "mass": ("crane", "m"),
    "critical_slip": ("motors", "slew"),
    "resistance": ("crane", "M0"),
}


def parse_errors(text: str, option: str) -> np.ndarray:
    """``START:STOP:COUNT`` -> relative errors ``e > -1`` (``-0.3:0.3:13``), by the one
    range parser (:func:`cranectl.studies.ranges.parse_values`)."""
    return parse_values(text, option, above=-1.0)


def perturbed(problem: Problem, perturbation: str, error: float) -> Problem:
    """The crane with the quantity ``perturbation`` names scaled by ``1 + error``."""
    section, key = PERTURBATIONS[perturbation]
    part = getattr(problem, section)
    if perturbation == "critical_slip":
        try:
            slew = part.slew.with_slip_error(error)
        except ValueError as exc:
            raise ProblemError("--slip-error", str(exc)) from None
        return problem.replace(motors=dataclasses.replace(part, slew=slew))
    value = getattr(part, key) * (1.0 + error)
    return problem.replace(**{section: dataclasses.replace(part, **{key: value})})


def run_crane(
    problem: Problem, strategies: dict[str, Strategy], grid: np.ndarray, T: float, f0=None
) -> dict[str, dict]:
    """Metrics of every strategy's commands on ``problem``'s crane (runs in a worker), started
    under the nominal initial references ``f0`` (:func:`~cranectl.problem.setup.under_references`;
    None: the crane's own)."""
    setup = bind(problem)
    if f0 is not None:
        setup = under_references(setup, f0)
    sims = {sc: simulator_for(setup, grid, slip_compensation=sc) for sc in (False, True)}
    out = {}
    for key, strategy in strategies.items():
        tr = run_program(setup, strategy.program, grid, simulator=sims[strategy.slip_compensation])
        out[key] = compute_metrics(tr, hold_start=T, manoeuvre_end=None if key == "dol" else T)
    return out


def nominal_strategies(problem: Problem, verbose: bool = False):
    """The optimal references and every baseline program for the nominal crane."""
    setup = bind(problem)
    result = Optimizer(setup, verbose=verbose).solve()
    T, grid = result.final_time, result.trajectory.t
    twin = design_mode(setup, grid, T, compensated=True)  # each shaper on its drive's mode
    built = baseline_strategies(setup, grid, T, design_mode(setup, grid, T), twin)
    strategies = {k: s for k, s in built.items() if s.program is not None}
    refs = np.vstack([result.trajectory["f1"], result.trajectory["f2"]])
    optimal = SupplyProgram.from_samples(grid, refs)
    strategies["optimal"] = Strategy("optimal", LABELS["optimal"], optimal, False)
    if problem.optimal.robust is not None:
        robust = RobustOptimizer(setup, verbose=verbose, nominal=result.solution).solve()
        robust = robust.trajectory
        program = SupplyProgram.from_samples(grid, np.vstack([robust["f1"], robust["f2"]]))
        strategies["robust_optimal"] = Strategy(
            "robust_optimal", LABELS["robust_optimal"], program, False
        )
    return strategies, grid, T


def run_robustness(
    problem: Problem,
    errors: dict[str, np.ndarray],
    options: EngineOptions | None = None,
    progress: Callable[[dict], None] | None = None,
    announce: Callable[[str], None] | None = None,
) -> dict:
    """``robustness.json``: perturbation -> strategy -> curve (error, residual sway, calm
    time, peak elastic torque), plus the nominal design's final time.

    ``progress({"perturbation", "error", "total", "failed"})`` is called as each crane
    finishes. A crane whose task failed (its worker died twice) fails the study.
    """
    if problem.optimal is None:
        raise ProblemError("optimal", "missing: robustness needs the optimal control problem")
    strategies, grid, T = nominal_strategies(problem)
    f0 = bind(problem).f0
    tasks = {
        (name, float(e)): (perturbed(problem, name, float(e)), strategies, grid, T, f0)
        for name, values in errors.items()
        for e in values
    }
    results: dict[tuple[str, float], dict] = {}

    def finished(key: tuple[str, float], outcome) -> None:
        if isinstance(outcome, TaskFailure):
            raise CraneError(f"robustness: the crane {key[0]} {key[1]:+.3f}: {outcome.reason}")
        results[key] = outcome
        if progress:
            progress({"perturbation": key[0], "error": key[1], "total": len(tasks)})

    run_tasks(run_crane, tasks, finished, options or EngineOptions(), announce)
    out: dict = {"final_time_s": T}
    for name, values in errors.items():
        out[name] = {
            key: fronts.robustness_curve(
                [float(e) for e in values], [results[(name, float(e))][key] for e in values]
            )
            for key in strategies
        }
    return out


def robustness_markdown(data: dict, calm: float = 1e-3) -> str:
    """Per strategy and perturbation: worst residual sway over the errors that were run (the
    requested range, not a fixed one) and the error band over which the residual sway
    stays <= ``calm``."""
    lines = [
        "| strategy | perturbation | errors run | worst residual sway there [mrad] "
        f"| residual sway <= {calm * 1e3:g} mrad for errors in |",
        "|---|---|---|---:|---|",
    ]
    for name in PERTURBATIONS:
        for key, curve in data.get(name, {}).items():
            lo, hi = min(curve["error"]), max(curve["error"])
            worst = fronts.worst_over(curve, "residual_sway_rad", lo, hi)
            band = fronts.insensitivity_band(curve, "residual_sway_rad", calm)
            text = "none" if band is None else f"{band[0]:+.1%} … {band[1]:+.1%}"
            span = f"{lo:+.0%} … {hi:+.0%} ({len(curve['error'])})"
            lines.append(f"| {LABELS[key]} | {name} | {span} | {worst * 1e3:.3g} | {text} |")
    return "\n".join(lines) + "\n"
