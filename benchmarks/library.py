"""Trajectory library on Dask: wall time with 1 and 2 workers, in both orders, and on a real
scheduler with two worker processes, against one ``cranectl optimize`` in the same run.

``python -m benchmarks.library [--grid KEY=SPEC ...] [--jobs 1 2 2 1] [--scheduler]
[--cold] [--set KEY=VALUE ...] [--keep DIR] [--border] [--timeline]``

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
Then, against the first build: the points whose status differs and the largest difference
of re-simulated residual sway between points solved in both (targets: none, <= 1e-4 rad);
``library-check --samples K`` on the first build (``--check-samples``, default 6; exit
code 0 and the worst off-grid residual); and with ``--border`` the 3 x 3 border grid
(``crane.m=1000:4000:3 initial.u0=10:35:3``) built with 1 and with 2 workers, compared the
same way. Before anything is timed, the fast path's compiled Functions are loaded (or
compiled, once per machine and statement: that time is printed apart, untimed), and a
one-point store is created and dropped (xarray's and Zarr's imports and first use, which
one ``cranectl library`` run pays once whatever ``--jobs``: otherwise only the first build
of the run would pay them).
With ``--timeline`` each build also says where its wall time
went: the serial part before the first point (the cluster's start, the workers' setup, the
store) and after the last (closing the cluster, reading the store), per worker its setup's
span, points, busy time, idle time between its first and last point and the CPU of its
points, and the client process's CPU (scheduler, writes, its main thread apart): on 2
cores the client's CPU is taken from the workers. Progress on stderr, the Markdown tables
on stdout.

The issue's whole check in one run::

    python -m benchmarks.library --jobs 1 2 2 1 --border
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


def warm_cache(args) -> str:
    """Build the fast path's optimiser of each manoeuvre once (loads the compiled Functions,
    compiling them on a miss): what a user's first library run would pay, untimed here."""
    from cranectl.optimal import Optimizer
    from cranectl.problem import bind
    from cranectl.studies.library.build import MODELS, manoeuvre_sources
    from cranectl.studies.library.point import long_problem

    out = []
    for name, source in manoeuvre_sources(PAPER, [*args.set, *MODELS[args.model]]).items():
        start = time.perf_counter()
        opt = Optimizer(bind(long_problem(source.load())), verbose=False, threads=1)
        hit = getattr(opt.transcription, "compiled_from_cache", None)
        out.append(f"{name} {time.perf_counter() - start:.1f} s (cache hit: {hit})")
    return "; ".join(out) + f"; the client's store machinery {first_store(args):.1f} s"


def first_store(args) -> float:
    """Create and drop a one-point store: xarray's and Zarr's imports and first use, which a
    ``cranectl library`` run pays once whatever ``--jobs``, so that in one benchmark process
    the first build timed does not pay them alone (seconds; untimed in the builds)."""
    from cranectl.studies.library.build import MODELS, manoeuvre_sources
    from cranectl.studies.library.store import open_or_create

    start = time.perf_counter()
    sources = manoeuvre_sources(PAPER, [*args.set, *MODELS[args.model]])
    axes = parse_grid([f"{key}={spec.split(':')[0]}" for key, spec in
                       (item.split("=", 1) for item in args.grid)])  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        open_or_create(Path(tmp) / "store", sources, axes).load()
    return time.perf_counter() - start


def timed_point(*args) -> dict:
    """``solve_point`` with where and when it ran (``--timeline``): ``outcome["timeline"]``
    is (worker pid, start, end [epoch s], CPU time of the worker process [s]); the first
    point of a worker also carries its setup's span (``outcome["setup"]``)."""
    from benchmarks import library as here  # one module per worker process, also under -m
    from cranectl.studies.library.point import solve_point

    t0, c0 = time.time(), time.process_time()
    out = solve_point(*args)
    out["timeline"] = (os.getpid(), t0, time.time(), time.process_time() - c0)
    out["setup"], here._SETUP = getattr(here, "_SETUP", None), None
    return out


def timed_setup(*args) -> None:
    """``warm_worker`` with its span kept for the worker's first :func:`timed_point`."""
    from benchmarks import library as here
    from cranectl.studies.library.point import warm_worker

    t0 = time.time()
    warm_worker(*args)  # sources, rank, size
    here._SETUP = (os.getpid(), t0, time.time())


@contextlib.contextmanager
def instrumented(on: bool):
    """The library's tasks and worker setup replaced by their timed versions (``on``)."""
    from cranectl.studies.library import build

    saved = build.solve_point, build.warm_worker
    if on:
        build.solve_point, build.warm_worker = timed_point, timed_setup
    try:
        yield
    finally:
        build.solve_point, build.warm_worker = saved


def timeline(events: list[dict], start: float, end: float, cpu: tuple[float, float]) -> dict:
    """Where a build's wall time went: the serial part before the first point and after the
    last, per worker its setup, points, busy and idle time and CPU, and the client's CPU."""
    spans = [e["timeline"] for e in events if "timeline" in e]
    if not spans:
        return {}
    workers = {}
    for pid, t0, t1, c in sorted(spans, key=lambda s: s[1]):
        w = workers.setdefault(pid, {"points": 0, "busy": 0.0, "cpu": 0.0, "first": t0})
        w.update(points=w["points"] + 1, busy=w["busy"] + t1 - t0, cpu=w["cpu"] + c, last=t1)
    for e in events:
        if e.get("setup"):
            pid, t0, t1 = e["setup"]
            workers.setdefault(pid, {})["setup"] = (t0 - start, t1 - start)
    first = min(s[1] for s in spans)
    last = max(s[2] for s in spans)
    return {
        "before_first_s": first - start, "after_last_s": end - last, "client_cpu_s": cpu[0],
        "client_main_thread_cpu_s": cpu[1], "workers": workers, "start": start,
    }  # fmt: skip


def build_once(args, label: str, options: EngineOptions, out: Path, grid=None) -> dict:
    """One library build from scratch: wall time, statuses, paths, time per point."""
    load = load_average()
    events: list[dict] = []

    def progress(entry: dict) -> None:
        events.append(entry)
        print(f"  {label}: {entry.get('manoeuvre', '')} {entry.get('status')}"
              f" {entry.get('path', '')}", file=sys.stderr)  # fmt: skip

    epoch, cpu, main_cpu = time.time(), time.process_time(), time.thread_time()
    start = time.perf_counter()
    with instrumented(args.timeline):
        ds = run_library(
            PAPER, args.set, parse_grid(grid or args.grid), out, options=options,
            warm=not args.cold, model=args.model, progress=progress,
        )  # fmt: skip
    wall = time.perf_counter() - start
    cpu = (time.process_time() - cpu, time.thread_time() - main_cpu)
    paths = Counter(str(p).split(", warm")[0] + (", warm" if "warm" in str(p) else "")
                    for p in ds["path"].values.ravel())  # fmt: skip
    per_point = ds["solve_time_s"].values.ravel()
    return {
        "label": label, "jobs": options.jobs or 2, "wall_s": wall, "load": load,
        "summary": summary(ds), "paths": dict(paths),
        "median_point_s": float(np.nanmedian(per_point)), "ds": ds, "out": out,
        "timeline": timeline(events, epoch, epoch + wall, cpu) if args.timeline else {},
    }  # fmt: skip


def differences(first, other) -> dict:
    """Points whose status differs between two builds, and the largest |Δ residual sway|
    over the points solved in both."""
    a, b = first["ds"], other["ds"]
    sa, sb = a["status"].values, b["status"].values
    differ = [f"{idx}: {sa[idx]} / {sb[idx]}" for idx in np.ndindex(sa.shape) if sa[idx] != sb[idx]]
    both = (sa == "solved") & (sb == "solved")
    ra, rb = a["residual_sway_rad"].values, b["residual_sway_rad"].values
    delta = float(np.max(np.abs(ra[both] - rb[both]), initial=0.0))
    return {"differ": differ, "max_residual_delta": delta, "points": int(sa.size)}


def run_check(row, samples: int) -> str:
    """``cranectl library-check --samples K`` on a built library: its exit code and worst."""
    folder = row["out"]
    cmd = [sys.executable, "-m", "cranectl.cli", "library-check", str(folder), "--samples",
           str(samples), "--quiet"]  # fmt: skip
    code = subprocess.run(cmd, cwd=ROOT, check=False).returncode
    try:
        report = json.loads((Path(folder) / "check.json").read_text())
    except (OSError, ValueError):
        return f"exit {code}, no check.json"
    worst = []
    for name, part in report.get("summary", {}).items():
        sway = part["residual_sway_rad"]["off_grid"]["max"]
        worst.append(
            f"{name}: {part['within_target']}/{part['simulated']} within target, "
            f"{part['uncovered']} uncovered, worst {1e3 * (sway or float('nan')):.3f} mrad"
        )
    return f"exit {code} ({'passes' if code == 0 else 'FAILS'}); " + ", ".join(worst)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.library", description=__doc__)
    parser.add_argument("--grid", action="append", default=None, metavar="KEY=SPEC")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2, 2, 1])
    parser.add_argument("--scheduler", action="store_true", help="also on a real scheduler")
    parser.add_argument("--cold", action="store_true", help="no neighbour warm starts")
    parser.add_argument("--keep", type=Path, help="build the libraries here (default: temp)")
    parser.add_argument("--model", default="control", choices=("control", "full"))
    parser.add_argument("--check-samples", type=int, default=6, help="library-check samples")
    parser.add_argument("--border", action="store_true", help="also the 3 x 3 border grid")
    parser.add_argument(
        "--timeline", action="store_true", help="where each build's time went (per worker)"
    )
    args = parser.parse_args(argv)
    args.grid = args.grid or DEFAULT_GRID
    rows, optimize_s, border = [], [], []
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tmp = Path(args.keep or tmp)
        args.cache = warm_cache(args)
        print(f"fast path's compiled Functions (untimed): {args.cache}", file=sys.stderr)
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
        args.check = run_check(rows[0], args.check_samples) if args.check_samples else "-"
        if args.border:
            for jobs in (1, 2):
                border.append(build_once(args, f"border 3 x 3, {jobs} worker(s)",
                                         EngineOptions(jobs=jobs), tmp / f"border_{jobs}",
                                         grid=BORDER_GRID))  # fmt: skip
        report(args, rows, optimize_s)
        compare(args, rows, border)
        if args.timeline:
            report_timeline([*rows, *border])
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)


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


def compare(args, rows: list[dict], border: list[dict]) -> None:
    """The order- and worker-independence of statuses and residuals, and the check."""
    print(f"\ncompiled Functions: {args.cache}")
    print(f"library-check --samples {args.check_samples} on the first build: {args.check}\n")
    print("| builds compared | points | status differs at | max |Δ residual sway| [rad] |")
    print("|---|---:|---|---:|")
    for group in (rows, border):
        for other in group[1:]:
            d = differences(group[0], other)
            where = "; ".join(d["differ"]) or "none"
            print(f"| {group[0]['label']} vs {other['label']} | {d['points']} | {where} "
                  f"| {d['max_residual_delta']:.2e} |")  # fmt: skip
    if border:
        for r in border:
            counts = "; ".join(
                f"{m}: " + ", ".join(f"{n} {s}" for s, n in c.items())
                for m, c in r["summary"]["manoeuvres"].items()
            )
            print(f"\n{r['label']}: {r['wall_s']:.1f} s; {counts}")


def report_timeline(rows: list[dict]) -> None:
    """``--timeline``: per build, the serial parts, each worker, the client's CPU (stdout)."""
    print("\n| build | wall [s] | before the first point [s] | after the last [s] "
          "| client CPU (main thread) [s] | per worker: setup [s from start], points, busy, "
          "idle between first and last, CPU of its points [s] |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---|")
    for r in rows:
        t = r["timeline"]
        if not t:
            continue
        parts = []
        for w in t["workers"].values():
            setup = w.get("setup")
            span = f"{setup[0]:.1f}-{setup[1]:.1f}" if setup else "-"
            idle = w["last"] - w["first"] - w["busy"]
            parts.append(f"setup {span}, {w['points']} points, busy {w['busy']:.1f}, idle "
                         f"{idle:.1f}, CPU {w['cpu']:.1f}")  # fmt: skip
        print(f"| {r['label']} | {r['wall_s']:.1f} | {t['before_first_s']:.1f} "
              f"| {t['after_last_s']:.1f} | {t['client_cpu_s']:.1f} "
              f"({t['client_main_thread_cpu_s']:.1f}) | {'; '.join(parts)} |")  # fmt: skip


BORDER_GRID = ["crane.m=1000:4000:3", "initial.u0=10:35:3"]


if __name__ == "__main__":
    main()
