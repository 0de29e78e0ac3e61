"""``cranectl compare``: the optimal start-up against every baseline, side by side.

The baselines are the registered strategies of :mod:`cranectl.simulation.strategies`
(direct-on-line, linear and S-ramps, ZV/ZVD/EI-shaped ramps designed on the identified sway
mode, each shaper with and without slip compensation). All
start from the same state and are simulated by the problem's simulator on the
same grid over the manoeuvre plus the same hold phase; every number comes from
:func:`cranectl.analysis.metrics.compute_metrics` on those trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..analysis.commandability import commandability
from ..analysis.metrics import DEFINITIONS as METRIC_DEFINITIONS
from ..analysis.metrics import compute_metrics
from ..errors import ProblemError
from ..model.modes import SwayMode
from ..optimal import OptimalResult, Optimizer
from ..optimal.robust import RobustOptimizer
from ..problem import Problem, Setup, bind
from ..simulation import Trajectory, run_program, simulator_for
from ..simulation import strategies as registry
from ..simulation.baselines import baseline_strategies, design_mode, drive_configuration
from ..simulation.strategies import LABELS
from .drive_verdict import best_per_drive, slip_sensitivity

__all__ = ["LABELS", "MAIN", "TABLE_METRICS", "Comparison", "compare", "run_baselines"]

#: The three the animation overlays (the figures group the strategies by family).
MAIN = ("dol", "ramp", "optimal")

#: Rows of the comparison table, in order.
TABLE_METRICS = (
    "peak_sway_rad",
    "residual_sway_rad",
    "calm_time_s",
    "peak_elastic_torque_slew_Nm",
    "steady_elastic_torque_slew_Nm",
    "dynamic_factor_slew",
    "peak_drive_torque_slew_Nm",
    "peak_elastic_torque_hoist_Nm",
    "peak_power_slew_W",
    "energy_slew_J",
    "energy_hoist_J",
    "final_time_s",
    "final_speed_slew_rad_s",
    "max_slip_ratio_slew",  # from the commandability check, last
)


#: Definitions of the table's rows: the metrics' and the commandability check's.
DEFINITIONS = {
    **METRIC_DEFINITIONS,
    "max_slip_ratio_slew": (
        "max |Δω/Δω_cr| of the slewing motor, Δω = ω₀ f/f_n − i α̇ [-]: at ≥ 1 the motor runs on "
        "the unstable side of its Kloss curve, a command no converter gives "
        "(cranectl.analysis.commandability)"
    ),
}


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    trajectories
        Strategy key -> re-simulated trajectory (manoeuvre and hold).
    metrics
        Strategy key -> metrics.
    final_time
        Duration of the optimal manoeuvre, which every baseline also takes [s].
    optimal
        The optimiser's result (solver statistics).
    design
        The sway mode the shapers and the S-ramp are designed for
        (:func:`cranectl.simulation.baselines.design_mode`).
    left_out
        Registered baselines that could not be built for this manoeuvre -> why.
    commandability
        Strategy key -> :func:`cranectl.analysis.commandability.commandability` of its
        re-simulation (stable Kloss branch, references within the converter's range).
    designs
        Drive configuration (``vf``, ``vf+slip_compensation``, ``speed``) -> the sway mode
        the shapers running on it are designed for, and the keys that use it.
    notes
        Baselines designed otherwise than documented (e.g. EI at fixed times on a heavily
        damped mode) -> how.
    kind
        The manoeuvre, ``optimal.kind``: ``startup`` or ``braking`` (the report's words).
    slip
        The motor's slip as an error: key -> residual sway at rotor-resistance errors
        (:func:`cranectl.studies.drive_verdict.slip_sensitivity`).
    """

    trajectories: dict[str, Trajectory]
    metrics: dict[str, dict]
    final_time: float
    optimal: OptimalResult
    design: SwayMode
    left_out: dict[str, str]
    commandability: dict[str, dict]
    designs: dict[str, tuple[SwayMode, tuple[str, ...]]] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    kind: str = "startup"
    slip: dict[str, dict] = field(default_factory=dict)

    def __post_init__(self):
        for key in self.metrics:
            registry.spec(key)  # an unregistered strategy is an error, not a dropped column

    @property
    def design_rope_length(self) -> float:
        """Rope length of the shapers' design state [m]."""
        return self.design.rope_length

    @property
    def strategies(self) -> tuple[str, ...]:
        """The keys that ran, in report order."""
        return tuple(k for k in registry.strategy_keys() if k in self.metrics)

    @property
    def manoeuvre(self) -> str:
        """The manoeuvre in the report's words: ``start-up``, ``braking``."""
        return {"startup": "start-up"}.get(self.kind, self.kind)

    @property
    def baselines(self) -> tuple[str, ...]:
        """The strategies that ran and are not optimal solutions, in report order."""
        return tuple(k for k in self.strategies if registry.spec(k).family != "optimal")

    @property
    def best_baseline(self) -> str | None:
        """The commandable baseline with the least residual sway (None: none commandable)."""
        sway = {k: self.metrics[k]["residual_sway_rad"] for k in self.baselines}
        ok = [k for k in sway if self.commandability[k]["commandable"] and sway[k] is not None]
        return min(ok, key=sway.__getitem__) if ok else None

    def table(self) -> dict[str, dict[str, float | None]]:
        """Metric -> strategy -> value (what ``comparison.json`` holds); the peak slip comes
        from :attr:`commandability`."""
        rows = {m: {s: self.metrics[s][m] for s in self.strategies} for m in TABLE_METRICS[:-1]}
        slip = TABLE_METRICS[-1]
        rows[slip] = {s: self.commandability[s][slip] for s in self.strategies}
        return rows


def run_baselines(
    setup: Setup, grid: np.ndarray, T: float
) -> tuple[dict[str, Trajectory], dict[str, dict], dict, dict[str, str], dict[str, str]]:
    """Simulate every baseline of a manoeuvre of length ``T`` on ``grid`` (one simulator
    with and one without slip compensation); returns trajectories, metrics, the designs
    (drive configuration -> the sway mode its shapers were designed for and their keys,
    :attr:`Comparison.designs`), the baselines left out (key -> reason) and the notes on
    baselines designed otherwise than documented (key -> how)."""
    plain = simulator_for(setup, grid, slip_compensation=False)
    compensated = simulator_for(setup, grid, slip_compensation=True)
    modes = {False: design_mode(setup, grid, T)}
    if setup.problem.motors.slew.control == "vf":  # the twins' own mode
        modes[True] = design_mode(setup, grid, T, compensated=True)
    trajectories, metrics, left_out, notes = {}, {}, {}, {}
    users: dict[bool, list[str]] = {sc: [] for sc in modes}
    built = baseline_strategies(setup, grid, T, modes[False], modes.get(True))
    for key, strategy in built.items():
        if strategy.note:
            notes[key] = strategy.note
        if strategy.program is None:
            left_out[key] = strategy.reason
            continue
        if registry.spec(key).family == "shaper":
            users[strategy.slip_compensation].append(key)
        sim = compensated if strategy.slip_compensation else plain
        tr = run_program(setup, strategy.program, grid, simulator=sim)
        trajectories[key] = tr
        end = None if key == "dol" else T  # direct-on-line: its settle time is its end
        metrics[key] = compute_metrics(tr, hold_start=T, manoeuvre_end=end)
    designs = {drive_configuration(setup, sc): (m, tuple(users[sc])) for sc, m in modes.items()}
    return trajectories, metrics, designs, left_out, notes


def compare(problem: Problem, verbose: bool = False, compile: bool = False) -> Comparison:
    """Solve the problem's OCP and simulate every baseline on the same grid and hold.

    ``verbose`` shows IPOPT's progress; ``compile`` compiles the NLP's interval functions (see
    :class:`cranectl.optimal.Optimizer`).

    Raises
    ------
    ProblemError
        If the problem has no ``optimal`` section or is a rest-to-rest cycle (for which a
        direct-on-line switch or a single ramp is no strategy at all).
    OCPError, IntegrationError
        From the optimiser or the simulator.
    """
    if problem.optimal is None:
        raise ProblemError("optimal", "missing: compare needs the optimal control problem")
    if problem.optimal.kind == "cycle":
        raise ProblemError(
            "optimal.kind",
            "is 'cycle'; compare covers 'startup' and 'braking' (a rest-to-rest cycle has no "
            "direct-on-line or single-ramp counterpart): use cranectl optimize",
        )
    setup = bind(problem)  # once: the optimiser, the baselines and the robust OCP share it
    result = Optimizer(setup, verbose=verbose, compile=compile).solve()
    T = result.final_time  # the solved manoeuvre time (problem.optimal.final_time: its bound)
    run = run_baselines(setup, result.trajectory.t, T)
    trajectories, metrics, designs, left_out, notes = run
    mode = designs[drive_configuration(setup, False)][0]
    trajectories["optimal"], metrics["optimal"] = result.trajectory, result.metrics
    if problem.optimal.robust is not None:
        robust = RobustOptimizer(
            setup, verbose=verbose, compile=compile, nominal=result.solution
        ).solve()
        trajectories["robust_optimal"] = robust.trajectory
        metrics["robust_optimal"] = robust.metrics
    checks = {k: commandability(tr, problem) for k, tr in trajectories.items()}
    kind = problem.optimal.kind
    # the optimal commands and each drive's best shaper on motors whose slip is off
    keys = [k for k in ("optimal", "robust_optimal") if k in trajectories]
    keys += list(best_per_drive(designs, metrics, checks).values())
    slip = slip_sensitivity(setup, trajectories, metrics, T, keys)
    return Comparison(
        trajectories, metrics, T, result, mode, left_out, checks, designs, notes, kind, slip
    )
