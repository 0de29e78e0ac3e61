"""Where one cold OCP solve spends its time: ``python -m benchmarks.profile_ocp [N] [--compile]``.

Builds and solves the paper's start-up OCP once and prints, per IPOPT iteration, the time
in each NLP function (CasADi's timers: calls and wall time per call) and the rest, which
is IPOPT itself (MUMPS factorisations and solves, line search, bookkeeping).
"""

from __future__ import annotations

import argparse

from cranectl.optimal import Optimizer
from cranectl.problem import bind

from .common import machine, per_call_ms
from .optimal_control import problem_for


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.profile_ocp", description=__doc__)
    ap.add_argument("N", nargs="?", type=int, default=100, help="collocation intervals")
    ap.add_argument("--compile", action="store_true", help="compiled derivatives (cached)")
    ap.add_argument("--threads", type=int, default=None, help="derivative threads")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="problem override"
    )
    args = ap.parse_args(argv)
    problem = problem_for(args.N, *args.set)
    opt = Optimizer(bind(problem), verbose=False, threads=args.threads, compile=args.compile)
    res = opt.solve()
    stats = res.solution.stats
    it = max(res.solution.iterations, 1)
    info = machine()
    print(f"N = {args.N}, compile = {args.compile}; {info['cpu']}, {info['date']}")
    print(
        f"build {opt.build_time_s:.3f} s, cold solve {res.solve_time_s:.3f} s, "
        f"{res.solution.iterations} iterations, {1e3 * res.solve_time_s / it:.1f} ms each"
    )
    functions = 0.0
    for key in sorted(k for k in stats if k.startswith("t_wall_nlp")):
        name = key.removeprefix("t_wall_")
        calls = stats.get(f"n_call_{name}", 0)
        if not calls:
            continue
        functions += stats[key]
        print(
            f"  {name:12s} {calls:4d} calls, {per_call_ms(stats, name):7.2f} ms a call, "
            f"{1e3 * stats[key] / it:7.2f} ms per iteration"
        )
    print(
        f"  {'IPOPT itself':12s} {1e3 * (res.solve_time_s - functions) / it:36.2f} ms per iteration"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
