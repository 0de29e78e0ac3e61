"""``python -m benchmarks [--quick] [--only sim|ocp]``: run and print every benchmark.

Benchmarks are not tests: they assert no timings. They print medians over repeats and
ratios measured side by side in the same run (each repeat runs every contender once), so
a busy shared machine slows both sides of a ratio alike.
"""

from __future__ import annotations

import argparse
import sys
import time

from . import compiled, optimal_control, simulation
from .common import machine


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="N = 25, 50 only; fewer repeats")
    ap.add_argument("--only", choices=("sim", "ocp"), help="run one benchmark")
    ap.add_argument("--repeats", type=int, help="repeats per measurement (default 5 / 3)")
    ap.add_argument("--no-peer", action="store_true", help="skip the rockit comparison")
    ap.add_argument("--target", type=float, default=1e-6, help="simulation accuracy target")
    args = ap.parse_args(argv)

    start = time.perf_counter()
    info = machine()
    cmd = "python -m benchmarks" + (" " + " ".join(sys.argv[1:]) if argv is None else "")
    print(f"# cranectl benchmarks\n\ncommand: `{cmd.strip()}`")
    print(f"machine: {info['cpu']}, {info['cores']} cores (shared); date: {info['date']}")
    print("versions: " + ", ".join(f"{k} {v}" for k, v in info["versions"].items()) + "\n")

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    out = []
    if args.only in (None, "sim"):
        reps = args.repeats or (3 if args.quick else 7)
        b = simulation.run(target=args.target, repeats=reps, log=log)
        out.append(simulation.report(b))
        print(out[-1] + "\n", flush=True)
    if args.only in (None, "ocp"):
        Ns = (25, 50) if args.quick else (25, 50, 100, 200, 400)
        reps = args.repeats or 3
        peer_N = () if args.no_peer else ((25,) if args.quick else (25, 50, 100))
        b = optimal_control.run(
            Ns,
            repeats=reps,
            peer_N=peer_N,
            peer_repeats=1 if args.quick and not args.repeats else None,
            cold_of_warm_cases=not args.quick,
            log=log,
        )
        out.append(optimal_control.report(b))
        print(out[-1] + "\n", flush=True)
        # One compile per grid (~30 s each): --quick compiles N = 25 only.
        c = compiled.run((25,) if args.quick else Ns, repeats=reps, log=log)
        out.append(compiled.report(c))
        print(out[-1] + "\n", flush=True)
    print(f"total wall time {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
