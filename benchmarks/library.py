"""Trajectory library on Dask: wall time of ``run_library`` with 1 and 2 local workers.

``python -m benchmarks.library [--grid KEY=SPEC ...] [--jobs 1 2] [--set KEY=VALUE ...]``

Each repeat builds the library once per worker count, in turn (side by side, so load from
other processes slows both alike), into a fresh temporary folder; reports the wall time
(cluster start to the last point written), points per status and the speed-up against the
first worker count. Progress to stderr, the Markdown table to stdout.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path

from cranectl.studies.engine import EngineOptions
from cranectl.studies.library.build import parse_grid, run_library
from cranectl.studies.library.store import summary

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_GRID = ["crane.m=500:4000:6", "initial.u0=8:40:6"]


def build_once(grid: list[str], overrides: list[str], jobs: int, out: Path) -> dict:
    """One library build; wall time and status counts."""
    axes = parse_grid(grid)
    start = time.perf_counter()
    ds = run_library(
        ROOT / "problems" / "paper_startup.yaml",
        overrides,
        axes,
        out,
        options=EngineOptions(jobs=jobs),
        progress=lambda e: print(f"  {jobs} worker(s): {e.get('status')}", file=sys.stderr),
    )
    return {"jobs": jobs, "wall_s": time.perf_counter() - start, "summary": summary(ds)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.library")
    parser.add_argument("--grid", action="append", default=None, metavar="KEY=SPEC")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--keep", type=Path, help="build the libraries here (default: a temp dir)")
    args = parser.parse_args(argv)
    grid = args.grid or DEFAULT_GRID
    rows = []
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tmp = args.keep or tmp
        for r in range(args.repeats):
            for jobs in args.jobs:
                rows.append(build_once(grid, args.set, jobs, Path(tmp) / f"r{r}_j{jobs}"))
    base = {}
    print(f"grid: {' '.join(grid)}; overrides: {' '.join(args.set) or 'none'}")
    print(
        f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}"
    )
    print(f"date: {time.strftime('%Y-%m-%d %H:%M %Z')}\n")
    print("| repeat | workers | wall time [s] | speed-up | statuses |")
    print("|---:|---:|---:|---:|---|")
    for k, row in enumerate(rows):
        r = k // len(args.jobs)
        base.setdefault(r, row["wall_s"])
        counts = "; ".join(
            f"{m}: " + ", ".join(f"{n} {s}" for s, n in c.items())
            for m, c in row["summary"]["manoeuvres"].items()
        )
        speed = base[r] / row["wall_s"]
        print(f"| {r} | {row['jobs']} | {row['wall_s']:.1f} | {speed:.2f} | {counts} |")


if __name__ == "__main__":
    main()
