"""Step-time distribution of the closed loop against its sample time, per scenario.

    python -m benchmarks.mpc [problems/mpc_gust.yaml ...] [--set KEY=VALUE ...]

Runs each problem's closed loop (``mpc.solver``: warm IPOPT re-solves of the full model's
collocation OCP, or the real-time iteration on the control model, whose preparation phase
is timed apart from the step) with ``realtime`` on (an overrunning step falls back to the
previous plan, as on the crane) and prints, per scenario, the sample time, the step times'
median, 90th and 99th percentiles and maximum, the overruns and fallbacks, IPOPT's
iterations per step, and the targets (every step below the sample time, the 99th percentile
below half of it). The machine is shared: run the scenarios in one invocation and compare
them side by side.
"""

from __future__ import annotations

import argparse
import platform
import time
import warnings

import numpy as np

from cranectl.problem import load_problem
from cranectl.studies.mpc import run_mpc_study

DEFAULT = (
    "problems/mpc_gust.yaml",
    "problems/mpc_rti_gust.yaml",
    "problems/mpc_startup.yaml",
    "problems/mpc_operator.yaml",
    "problems/mpc_sidewind.yaml",
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*", default=list(DEFAULT))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}")  # fmt: skip
    head = "| scenario | solver | T_s [s] | median | p90 | p99 | max | overruns | fallbacks "
    print(head + "| iter med/max | real time | preparation med / p99 / max |")
    print("|" + "---|" * 12)
    for path in args.problems:
        problem = load_problem(path, args.set)
        study = run_mpc_study(problem)
        loop = study["loop"]
        st, Ts = loop.step_times_s, problem.mpc.sample_time
        it = np.array([r.iterations for r in loop.steps])
        p50, p90, p99 = np.percentile(st, [50, 90, 99])
        ok = st.max() < Ts and p99 < 0.5 * Ts
        fallbacks = sum(r.fallback for r in loop.steps)
        prep = loop.preparation_s
        phase = (
            "-"
            if prep is None
            else (f"{np.median(prep):.4f} / {np.percentile(prep, 99):.4f} / {prep.max():.4f}")
        )
        iters = f"{int(np.median(it))}/{it.max()}"
        print(f"| {problem.name} | {problem.mpc.solver} | {Ts:g} | {p50:.4f} | {p90:.4f} "
              f"| {p99:.4f} | {st.max():.4f} | {len(loop.overruns)}/{st.size} | {fallbacks} "
              f"| {iters} | {'yes' if ok else 'no'} | {phase} |")  # fmt: skip
        for key, m in study["metrics"].items():
            extra = {k: m.get(k) for k in ("gust_recovery_s", "residual_radial_sway_rad")}
            print(f"|   {key} | residual sway {m['residual_sway_rad']:.3g} rad | {extra} |")


if __name__ == "__main__":
    main()
