"""The drive in the verdict: results per drive configuration, and the motor's slip as an error.

The comparison runs every shaper on the drive it is designed for (:attr:`Comparison.designs`:
V/f, V/f with slip compensation, or a speed loop). :func:`slip_sensitivity` runs the commands
of the optimal start-up(s) and of the best commandable shaper on each drive, unchanged, on
cranes whose slewing motor's rotor resistance is off by ``±SLIP_ERROR``
(:meth:`cranectl.problem.schema.Motor.with_slip_error`: the critical slip moves with it, about
±20 % between a cold and a hot motor), each started as a robustness run starts it
(:func:`cranectl.problem.setup.under_references`); :mod:`.verdict` puts the numbers into
words (a baseline that wins somewhere is said so).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..analysis.metrics import compute_metrics
from ..problem import Setup, bind
from ..problem.setup import under_references
from ..simulation import SupplyProgram, run_program, simulator_for
from ..simulation.strategies import is_twin, spec

#: The rotor-resistance error the report measures [-] (a cold against a hot motor).
SLIP_ERROR = 0.2


def best_per_drive(designs: dict, metrics: dict, commandability: dict) -> dict[str, str]:
    """Drive configuration -> its commandable shaper with the least residual sway
    (``designs`` as :attr:`cranectl.studies.compare.Comparison.designs`)."""
    sway = {k: m["residual_sway_rad"] for k, m in metrics.items()}
    out = {}
    for config, (_, keys) in designs.items():
        ok = [k for k in keys if commandability[k]["commandable"] and sway[k] is not None]
        if ok:
            out[config] = min(ok, key=sway.__getitem__)
    return out


def slip_sensitivity(
    setup: Setup, trajectories: dict, metrics: dict, final_time: float, keys: list[str],
    error: float = SLIP_ERROR,
) -> dict:  # fmt: skip
    """Residual sway [rad] of the strategies ``keys`` (their re-simulated ``trajectories``
    replayed) on cranes whose slewing motor's slip is off by ``-error, 0, +error``: key ->
    ``{"error": [...], "residual_sway_rad": [...]}`` (the nominal from ``metrics``). Empty on a
    speed-controlled slewing drive: its loop sets the slip the torque needs, whatever the
    rotor resistance."""
    problem = setup.problem
    if problem.motors.slew.control != "vf":
        return {}
    cranes = {}
    for e in (-error, error):
        motors = dataclasses.replace(problem.motors, slew=problem.motors.slew.with_slip_error(e))
        cranes[e] = under_references(bind(problem.replace(motors=motors)), setup.f0)
    sims: dict = {}
    out = {}
    for key in keys:
        tr = trajectories[key]
        program = SupplyProgram.from_samples(tr.t, np.vstack([tr["f1_ref"], tr["f2_ref"]]))
        twin = spec(key).family != "optimal" and is_twin(key)
        values = {0.0: metrics[key]["residual_sway_rad"]}
        for e, crane in cranes.items():
            if (e, twin) not in sims:
                sims[(e, twin)] = simulator_for(crane, tr.t, slip_compensation=twin)
            other = run_program(crane, program, tr.t, simulator=sims[(e, twin)])
            end = final_time
            values[e] = compute_metrics(other, hold_start=end, manoeuvre_end=end)[
                "residual_sway_rad"
            ]
        errors = sorted(values)
        out[key] = {"error": errors, "residual_sway_rad": [values[e] for e in errors]}
    return out
