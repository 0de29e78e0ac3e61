"""Trajectory library on Dask: wall time with 1 and 2 workers, in both orders, and on a real
scheduler with two worker processes, against one ``cranectl optimize`` in the same run.

``python -m benchmarks.library [--grid KEY=SPEC ...] [--jobs 1 2 2 1] [--scheduler]
[--cold] [--set KEY=VALUE ...] [--keep DIR]``

In the order given (default ``1 2 2 1``: each worker count once before and once after the
other, so a drift of the machine's load shows as a difference between the two runs of the
same count), the library of the issue's target (default grid ``crane.m=1000:4000:6
initial.u0=10:35:6``, start-up and braking, 72 OCPs) is built from scratch into a fresh
folder by :func:`cranectl.studies.library.build.run_library` on a local cluster; with
``--scheduler`` once more on a real ``dask scheduler`` and one ``dask worker --nworkers 2
--nthreads 1``, separate processes on 127.0.0.1, stopped at the end. Before and after the
libraries, one ``cranectl optimize problems/paper_startup.yaml`` (a subprocess: imports,
build, solve, re-simulation, files) gives the reference wall time.

Reported: wall time (cluster start to the last point written), speed-up against the mean
1-worker time, the ratio to the mean ``optimize`` time (target < 15), statuses and paths
per manoeuvre, the median worker time per point, and ``uptime``'s load before each run.
Progress on stderr, the Markdown table on stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from collections import Counter
from pathlib import Path

import numpy as np

from cranectl.studies.engine import EngineOptions
from cranectl.studies.library.build import parse_grid, run_library
from cranectl.studies.library.store import summary

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper_startup.yaml"
DEFAULT_GRID = ["crane.m=1000:4000:6", "initial.u0=10:35:6"]


def load_average() -> str:
    """The 1-minute load average (``uptime``'s first figure)."""
    return f"{os.getloadavg()[0]:.2f}"


def time_optimize(overrides: list[str], out: Path) -> float:
    """Wall time of one ``cranectl optimize`` of the paper's start-up (a subprocess)."""
    sets = [a for item in overrides for a in ("--set", item)]
    cmd = [sys.executable, "-m", "cranectl.cli", "optimize", str(PAPER), "--out", str(out)]
    start = time.perf_counter()
    subprocess.run([*cmd, *sets, "--quiet"], check=True, cwd=ROOT)
    return time.perf_counter() - start


@contextlib.contextmanager
def real_cluster(workers: int = 2, timeout: float = 60.0):
    """A ``dask scheduler`` and a ``dask worker --nworkers N`` on 127.0.0.1 (this checkout's
    cranectl: run from the repository root); yields the scheduler's address."""
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
    quiet, py = subprocess.DEVNULL, sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "scheduler.json"
        scheduler = subprocess.Popen(
            [py, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
             "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(file)],
            cwd=ROOT, env=env, stdout=quiet, stderr=quiet,
        )  # fmt: skip
        worker = None
        try:
            deadline = time.monotonic() + timeout
            while not file.exists() and time.monotonic() < deadline:
                time.sleep(0.2)
            address = json.loads(file.read_text())["address"]
            worker = subprocess.Popen(
                [py, "-m", "distributed.cli.dask_worker", address, "--nworkers", str(workers),
                 "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
                cwd=ROOT, env=env, stdout=quiet, stderr=quiet,
            )  # fmt: skip
            from distributed import Client

            with Client(address, timeout=timeout) as client:
                client.wait_for_workers(workers, timeout=timeout)
            yield address
        finally:
            for process in (p for p in (worker, scheduler) if p is not None):
                process.terminate()
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    process.kill()


def build_once(args, label: str, options: EngineOptions, out: Path) -> dict:
    """One library build from scratch: wall time, statuses, paths, time per point."""
    load = load_average()
    start = time.perf_counter()
    ds = run_library(
        PAPER, args.set, parse_grid(args.grid), out, options=options, warm=not args.cold,
        progress=lambda e: print(f"  {label}: {e.get('manoeuvre', '')} {e.get('status')}"
                                 f" {e.get('path', '')}", file=sys.stderr),
    )  # fmt: skip
    wall = time.perf_counter() - start
    paths = Counter(str(p).split(", warm")[0] + (", warm" if "warm" in str(p) else "")
                    for p in ds["path"].values.ravel())  # fmt: skip
    per_point = ds["solve_time_s"].values.ravel()
    return {
        "label": label, "jobs": options.jobs or 2, "wall_s": wall, "load": load,
        "summary": summary(ds), "paths": dict(paths),
        "median_point_s": float(np.nanmedian(per_point)),
    }  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.library", description=__doc__)
    parser.add_argument("--grid", action="append", default=None, metavar="KEY=SPEC")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2, 2, 1])
    parser.add_argument("--scheduler", action="store_true", help="also on a real scheduler")
    parser.add_argument("--cold", action="store_true", help="no neighbour warm starts")
    parser.add_argument("--keep", type=Path, help="build the libraries here (default: temp)")
    args = parser.parse_args(argv)
    args.grid = args.grid or DEFAULT_GRID
    rows, optimize_s = [], []
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tmp = Path(args.keep or tmp)
        optimize_s.append(time_optimize(args.set, tmp / "optimize_before"))
        for k, jobs in enumerate(args.jobs):
            label = f"local, {jobs} worker(s)"
            rows.append(build_once(args, label, EngineOptions(jobs=jobs), tmp / f"local_{k}"))
        if args.scheduler:
            with real_cluster(2) as address:
                options = EngineOptions(scheduler=address)
                rows.append(build_once(args, "dask scheduler + 2 workers", options,
                                       tmp / "scheduler"))  # fmt: skip
        optimize_s.append(time_optimize(args.set, tmp / "optimize_after"))
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
    report(args, rows, optimize_s)


def report(args, rows: list[dict], optimize_s: list[float]) -> None:
    """The Markdown table (stdout)."""
    one = [r["wall_s"] for r in rows if r["jobs"] == 1 and r["label"].startswith("local")]
    base = float(np.mean(one)) if one else float("nan")
    opt = float(np.mean(optimize_s))
    print(f"grid: {' '.join(args.grid)}; overrides: {' '.join(args.set) or 'none'}; "
          f"{'cold starts' if args.cold else 'neighbour warm starts'}")  # fmt: skip
    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs"
    when = time.strftime("%Y-%m-%d %H:%M %Z")
    print(f"machine: {machine}, python {platform.python_version()}; date {when}")
    print(f"cranectl optimize (paper start-up), before / after: "
          f"{' / '.join(f'{t:.1f}' for t in optimize_s)} s\n")  # fmt: skip
    print(
        "| run | load before | wall time [s] | speed-up vs 1 worker | x optimize "
        "| median per point [s] | statuses | paths |"
    )
    print("|---|---:|---:|---:|---:|---:|---|---|")
    for r in rows:
        counts = "; ".join(
            f"{m}: " + ", ".join(f"{n} {s}" for s, n in c.items())
            for m, c in r["summary"]["manoeuvres"].items()
        )
        paths = ", ".join(f"{n} {p}" for p, n in sorted(r["paths"].items()))
        speed, ratio = base / r["wall_s"], r["wall_s"] / opt
        print(f"| {r['label']} | {r['load']} | {r['wall_s']:.1f} | {speed:.2f} | {ratio:.1f} "
              f"| {r['median_point_s']:.1f} | {counts} | {paths} |")  # fmt: skip


if __name__ == "__main__":
    main()
