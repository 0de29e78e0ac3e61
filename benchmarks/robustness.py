"""Iteration counts over many cold (or warm) solves: ``python -m benchmarks.robustness``.

One solve tells little about an NLP formulation or a solver setting: on this problem
round-off-level changes once moved single solves between 20 and 240 iterations. This
solves the paper's start-up for every grid in ``--N`` and four cranes (nominal, m = 2500,
u0 = 22, m = 1500) and prints each solve and the totals, so settings are compared over the
whole set. ``--ipopt KEY=VALUE`` overrides IPOPT options (e.g. ``mumps_pivot_order=7``,
MUMPS's own ordering choice, against cranectl's default AMD). ``--warm`` instead
warm-starts each changed crane from the nominal solution, with ``--warm-option KEY=VALUE``
overriding :data:`cranectl.optimal.CRANE_WARM_START`. ``--crane KEY=VALUE`` adds a crane
(a problem override such as ``crane.m=2100``) to the four.
"""

from __future__ import annotations

import argparse

from cranectl.optimal import CRANE_WARM_START, build_crane_ocp
from cranectl.problem import bind
from cranectl.transcription import Transcription

from .optimal_control import problem_for

CRANES = {
    "nominal": (),
    "m=2500": ("crane.m=2500",),
    "u0=22": ("initial.u0=22",),
    "m=1500": ("crane.m=1500",),
}


def _options(pairs: list[str]) -> dict:
    out = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        for kind in (int, float):
            try:
                out[key] = kind(value)
                break
            except ValueError:
                continue
        else:
            out[key] = value
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.robustness", description=__doc__)
    ap.add_argument("--N", type=int, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--ipopt", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--warm", action="store_true", help="warm re-solves from the nominal crane")
    ap.add_argument("--warm-option", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--compile", action="store_true", help="compiled derivatives (cached)")
    ap.add_argument("--crane", nargs="*", default=[], metavar="KEY=VALUE", help="more cranes")
    args = ap.parse_args(argv)
    cranes = {**CRANES, **{override: (override,) for override in args.crane}}
    ipopt = {"max_iter": 400, "tol": 1e-8, **_options(args.ipopt)}
    warm_options = {**CRANE_WARM_START, **_options(args.warm_option)}
    total_it = total_time = failures = 0
    for N in args.N:
        statement = build_crane_ocp(bind(problem_for(N)))  # built once; each crane changes P
        nominal = statement.numbers(bind(problem_for(N)))
        tr = Transcription(
            statement.ocp,
            statement.method,
            ipopt,
            verbose=False,
            warm_start_options=warm_options,
            parallel=2,
            compile=args.compile,
        )
        base = tr.solve(p=nominal.parameters, guess=nominal.guess) if args.warm else None
        for name, overrides in cranes.items():
            if args.warm and name == "nominal":
                continue
            other = bind(problem_for(N, *overrides))
            cocp = nominal if name == "nominal" else statement.numbers(other)
            if args.warm:
                res = tr.solve(p=cocp.parameters, warm_start=base)
            else:
                res = tr.solve(p=cocp.parameters, guess=cocp.guess)
            total_it += res.iterations
            total_time += res.solve_time_s
            failures += res.status != "Solve_Succeeded"
            print(
                f"N={N:4d} {name:13s} {res.iterations:4d} it {res.solve_time_s:7.2f} s "
                f"{res.status:28s} cost {res.cost:.6f}",
                flush=True,
            )
    mode = "warm" if args.warm else "cold"
    print(f"{mode}: {total_it} iterations, {total_time:.1f} s of IPOPT, {failures} not succeeded")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
