"""Whether two processes solve library points as fast as one on this machine: the ceiling
of the library's 2-worker speed-up that no scheduling can pass.

``python -m benchmarks.two_cores [--repeats K] [--rounds R]``

One library point of the fast path (the paper's start-up at m = 2800 kg, u0 = 20 m, warm
from the optimum at 2200 kg: :func:`cranectl.studies.library.point.solve_point`, the task a
library worker runs) is solved K times in one process, then K times in each of two processes
at once (spawned, started together at a barrier), R rounds of both, alternating. Per solve
the wall and the CPU time of its process. If two busy processes each run slower than one
alone (two CPUs that are one physical core's two threads, or share a power budget, or a
host that gives the VM less than two cores), a build whose points are like this one cannot
be more than ``2 x (wall per solve, one process) / (wall per solve, two at once)`` faster
with 2 workers than with 1, whatever its fixed costs. Run it alone: on a loaded machine the
other processes decide both numbers.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper_startup.yaml"
POINT = ("crane.m=2800.0", "initial.u0=20.0")
START = ("crane.m=2200.0", "initial.u0=20.0")


def solves(repeats: int, barrier=None, queue=None) -> list[tuple[float, float]]:
    """``repeats`` warm solves of :data:`POINT` after one cold solve of :data:`START` (the
    worker's build and its warm start, untimed): [(wall, CPU)] per solve."""
    warnings.simplefilter("ignore")
    from cranectl.studies.library.build import MODELS, manoeuvre_sources
    from cranectl.studies.library.point import solve_point

    source = manoeuvre_sources(PAPER, list(MODELS["control"]), "none")["startup"]
    start = solve_point(source, START)["warm_start"]
    hint = {**start, "from": "m = 2200, u0 = 20"}
    if barrier is not None:
        barrier.wait()
    out = []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        done = solve_point(source, POINT, hint)
        assert done["status"] == "solved", done["reason"]
        out.append((time.perf_counter() - t, time.process_time() - c))
    if queue is not None:
        queue.put(out)
    return out


def together(repeats: int) -> list[tuple[float, float]]:
    """:func:`solves` in two spawned processes at once; both processes' solves."""
    ctx = mp.get_context("spawn")
    barrier, queue = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=solves, args=(repeats, barrier, queue)) for _ in range(2)]
    for p in procs:
        p.start()
    out = queue.get() + queue.get()
    for p in procs:
        p.join()
    return out


def alone(repeats: int) -> list[tuple[float, float]]:
    """:func:`solves` in one spawned process (the same start-up as :func:`together`)."""
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=solves, args=(repeats, None, queue))
    proc.start()
    out = queue.get()
    proc.join()
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.two_cores", description=__doc__)
    parser.add_argument("--repeats", type=int, default=20, help="solves per process")
    parser.add_argument("--rounds", type=int, default=2, help="rounds of one, then two")
    args = parser.parse_args(argv)
    rows = []
    for k in range(args.rounds):
        for name, run in (("one process", alone), ("two at once", together)):
            load = f"{os.getloadavg()[0]:.2f}"
            got = run(args.repeats)
            wall = statistics.median(w for w, _ in got)
            cpu = statistics.median(c for _, c in got)
            rows.append((k + 1, name, load, len(got), wall, cpu))
    one = statistics.mean(r[4] for r in rows if r[1] == "one process")
    two = statistics.mean(r[4] for r in rows if r[1] == "two at once")
    print(f"point {' '.join(POINT)} warm from {' '.join(START)}; {os.cpu_count()} CPUs")
    print("| round | processes | load before | solves | median wall [s] | median CPU [s] |")
    print("|---:|---|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.3f} | {r[5]:.3f} |")
    ceiling = f"2 x {one:.3f} / {two:.3f} = {2 * one / two:.2f}"
    print(f"\ntwo at once / one process, wall per solve: {two / one:.2f}; ceiling of the "
          f"2-worker speed-up on such points: {ceiling}")  # fmt: skip


if __name__ == "__main__":
    main()
