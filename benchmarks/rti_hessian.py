"""The RTI's Gauss–Newton Hessian along a closed loop: its largest entry per sample.

    python -m benchmarks.rti_hessian [problems/mpc_startup.yaml] [--set KEY=VALUE ...]

Runs the scenario's closed loop with the real-time iteration (``realtime`` off, uncompiled)
and records, at every preparation, the largest ``|H|`` of the QP. With the control model's
exact stable-branch slip a plant heavier than the model drove it to 1.6e18 near breakdown;
with the slips' bounded tangent continuation (:mod:`cranectl.model.quasistatic`) it stays
bounded. Prints the maximum and median over the run and the fallbacks.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from cranectl.control.loop import run_closed_loop
from cranectl.control.reference import hold_reference, operator_reference
from cranectl.problem import bind, load_problem
from cranectl.studies.mpc import _startup_baselines
from cranectl.transcription import rti


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem", nargs="?", default="problems/mpc_startup.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    problem = load_problem(args.problem, ["mpc.solver=rti", "mpc.compile=false", *args.set])
    setup = bind(problem)
    if problem.mpc.track == "optimal":
        reference = _startup_baselines(setup, lambda text: None)[1]
    elif problem.mpc.track == "operator":
        reference = operator_reference(problem.mpc.operator, problem.mpc.t_end)
    else:
        reference = hold_reference(setup.model, setup.X_init)
    largest: list[float] = []
    prepare = rti.RealTimeIteration.prepare

    def recorded(self, p=None):
        out = prepare(self, p)
        largest.append(float(np.max(np.abs(np.array(self._prepared["H"])))))
        return out

    rti.RealTimeIteration.prepare = recorded
    try:
        loop = run_closed_loop(setup, reference, realtime=False)
    finally:
        rti.RealTimeIteration.prepare = prepare
    print(f"{problem.name}: {len(loop.steps)} steps, "
          f"{sum(r.fallback for r in loop.steps)} fallbacks; largest |H| over the run "
          f"{max(largest):.3g}, median {np.median(largest):.3g}")  # fmt: skip


if __name__ == "__main__":
    main()
