"""The trajectory library: grid parser, multilinear interpolation, breakpoint export round
trip, resume after an interrupt, a killed worker, and a real scheduler and worker started
as separate processes on 127.0.0.1.

The OCP runs on a coarse grid (20 intervals, start-up only) over two load masses, so that a
library takes seconds; the braking manoeuvre is exercised by the slow test.
"""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import PAPER, ROOT

from cranectl.analysis.metrics import compute_metrics
from cranectl.errors import OCPError, ProblemError
from cranectl.optimal import Optimizer
from cranectl.problem import bind
from cranectl.studies.engine import EngineOptions, ProblemSource
from cranectl.studies.library.build import MODELS, Frontier, parse_grid, run_library
from cranectl.studies.library.check import check_library
from cranectl.studies.library.figures import envelope_figure
from cranectl.studies.library.point import solve_point
from cranectl.studies.library.read import Library, read_breakpoint_table, simulate_commands
from cranectl.studies.library.store import load

COARSE = ["optimal.collocation.intervals=20"]
GRID = ["crane.m=2000,2500"]


#: The control model's SQP on CasADi's virtual machine (a test compiles nothing).
FAST = [*COARSE, "optimal.solver_options.compile=false"]


def build(out, options=None, progress=None, grid=GRID, braking="none"):
    """The store's machinery on the full model's collocation (the fast path: below)."""
    options = options or EngineOptions(jobs=2)
    return run_library(
        PAPER, COARSE, parse_grid(grid), out, braking, options, progress, model="full"
    )


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An undisturbed library run."""
    out = tmp_path_factory.mktemp("reference")
    build(out)
    return out


def assert_same_library(a, b) -> None:
    """Identical but for the workers' wall times."""
    xr.testing.assert_identical(a.drop_vars("solve_time_s"), b.drop_vars("solve_time_s"))


def cli(*args, timeout=300):
    cmd = [sys.executable, "-m", "cranectl.cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)


# ---------------------------------------------------------------------------------------
# Grid parser


def test_grid_parser_takes_ranges_single_values_and_lists():
    m, u0, z = parse_grid(["crane.m=500:4000:8", "initial.u0=20", "crane.z=30, 35,40"])
    assert (m.key, m.name) == ("crane.m", "m")
    assert np.allclose(m.values, np.linspace(500, 4000, 8)) and m.values[-1] == 4000
    assert u0.values == (20.0,) and z.values == (30.0, 35.0, 40.0)


@pytest.mark.parametrize(
    "item",
    ["crane.m", "crane.m=", "=1:2:3", "crane.m=a:b:c", "crane.m=5:1:3", "crane.m=1:2:1",
     "crane.m=1,1", "crane.m=3,2", "crane.m=nan", "crane.m=1:2", "crane..m=1"],
)  # fmt: skip
def test_bad_grid_is_a_problem_error_naming_the_option(item):
    with pytest.raises(ProblemError, match="^--grid: ") as info:
        parse_grid([item])
    assert info.value.exit_code == 2


def test_grid_rejects_repeated_keys_and_clashing_names():
    with pytest.raises(ProblemError, match="given twice"):
        parse_grid(["crane.m=1,2", "crane.m=3"])
    with pytest.raises(ProblemError, match="named 'm'"):
        parse_grid(["crane.m=1,2", "other.m=3"])


def test_cli_bad_grid_exits_2_with_one_line_naming_grid(tmp_path):
    done = cli("library", PAPER, "--grid", "crane.m=4000:500:3", "--out", tmp_path / "x")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1].startswith("error: --grid: 'crane.m=4000:500:3'")
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------------------------------
# Interpolation, on a hand-made library whose commands are known functions of the crane


def fake_library(status=None) -> Library:
    """Knots f(m, u0) = (m / 100 + u0 t, m u0 / 1000) on a 3 x 2 grid (bilinear in the
    axes, so multilinear interpolation reproduces it everywhere)."""
    m, u0, t = np.array([1000.0, 2000.0, 4000.0]), np.array([10.0, 30.0]), np.linspace(0, 5, 6)
    M, U, T = np.meshgrid(m, u0, t, indexing="ij")
    f1, f2 = M / 100 + U * T, M * U / 1000 + 0 * T
    dims = ("m", "u0", "manoeuvre", "breakpoint")
    status = np.full((3, 2, 1), "solved", dtype=object) if status is None else status
    ds = xr.Dataset(
        {
            "t": (dims, T[:, :, None, :]),
            "f1": (dims, f1[:, :, None, :]),
            "f2": (dims, f2[:, :, None, :]),
            "status": (dims[:3], status),
            "reason": (dims[:3], np.full((3, 2, 1), "because", dtype=object)),
            "residual_sway_rad": (dims[:3], (M[:, :, :1] * U[:, :, :1]) / 1e7),
        },
        coords={"m": m, "u0": u0, "manoeuvre": ["startup"]},
        attrs={"axes": json.dumps([["crane.m", list(m)], ["initial.u0", list(u0)]])},
    )
    return Library(ds)


def test_interpolation_is_exact_at_grid_points():
    lib = fake_library()
    ds = lib.dataset
    for i, m in enumerate(lib.axes["m"]):
        for j, u0 in enumerate(lib.axes["u0"]):
            c = lib.commands(m=m, u0=u0)
            assert c.on_grid
            assert np.array_equal(c.f[0], ds["f1"].values[i, j, 0])
            assert np.array_equal(c.f[1], ds["f2"].values[i, j, 0])
            assert np.array_equal(c.t, ds["t"].values[i, j, 0])


def test_interpolation_is_linear_between_grid_points():
    lib = fake_library()
    t = np.linspace(0, 5, 6)
    for m, u0 in [(1500.0, 10.0), (3000.0, 17.5), (1234.5, 29.0), (4000.0, 12.0)]:
        c = lib.commands(m=m, u0=u0)
        assert not c.on_grid
        assert np.allclose(c.f[0], m / 100 + u0 * t, rtol=1e-13)
        assert np.allclose(c.f[1], m * u0 / 1000, rtol=1e-13)
        assert np.isclose(lib.value("residual_sway_rad", m=m, u0=u0), m * u0 / 1e7, rtol=1e-13)
    a, b = lib.commands(m=1000, u0=10), lib.commands(m=2000, u0=10)
    mid = lib.commands(m=1500, u0=10)
    assert np.allclose(mid.f, (a.f + b.f) / 2, rtol=0, atol=1e-12)


def test_interpolation_refuses_unsolved_corners_outside_range_and_unknown_axes():
    status = np.full((3, 2, 1), "solved", dtype=object)
    status[2, 1, 0] = "infeasible"
    lib = fake_library(status)
    lib.commands(m=2000, u0=30)  # the infeasible corner has weight 0 here
    with pytest.raises(OCPError, match="infeasible: because"):
        lib.commands(m=3000, u0=20)
    with pytest.raises(ProblemError, match="^m: is 5000, outside"):
        lib.commands(m=5000, u0=20)
    with pytest.raises(ProblemError, match="^z: is not an axis"):
        lib.commands(m=2000, u0=20, z=40)
    with pytest.raises(ProblemError, match="^u0: missing"):
        lib.commands(m=2000)


def test_frontier_grows_from_the_centre_and_reaches_parts_cut_off_by_finished_points():
    shape = (3, 3, 2)  # 3 x 3 cranes, 2 manoeuvres
    everything = list(np.ndindex(shape))
    frontier = Frontier(shape, everything)
    assert frontier.seeds() == [(1, 1, 0), (1, 1, 1)]
    assert sorted(frontier.after((1, 1, 0))) == [(0, 1, 0), (1, 0, 0), (1, 2, 0), (2, 1, 0)]
    # A resumed store: only two opposite corners of manoeuvre 0 are left, nothing joins them.
    frontier = Frontier(shape, [(0, 0, 0), (2, 2, 0)])
    assert frontier.seeds() == [(0, 0, 0)]  # nearest the centre, ties by index
    assert frontier.after((0, 0, 0)) == [(2, 2, 0)]  # nothing running: the next part
    assert frontier.after((2, 2, 0)) == []


# ---------------------------------------------------------------------------------------
# A real library


def test_library_stores_every_point_solved_with_its_knots(reference):
    ds = load(reference)
    assert list(ds["status"].values.ravel()) == ["solved", "solved"]
    assert ds["f1"].sizes["breakpoint"] == 21
    assert np.all(np.diff(ds["t"].values, axis=-1) > 0)
    assert ds["t"].values[0, 0, -1] == 20.0
    assert ds["f1"].attrs["units"] == "Hz" and ds["m"].attrs["key"] == "crane.m"


def test_each_point_records_its_path_and_its_screened_shortest_time(reference):
    ds = load(reference)
    paths = sorted(ds["path"].values.ravel())
    assert paths == ["collocation, cold", "collocation, warm from m = 2000"]
    shortest = ds["shortest_time_s"].values
    assert np.all((shortest > 5.0) & (shortest < 20.0))  # feasible at T = 20 s, not trivially
    assert np.all(ds["iterations"].values > 0)


def test_points_on_the_control_model_are_re_simulated_on_the_full_model(tmp_path):
    """The fast path (the default model): the control model's SQP, the full model's
    re-simulation in the store (polished where it missed the residual-sway bound, and the
    path says so); no screen for a solved point."""
    ds = run_library(
        PAPER, FAST, parse_grid(["crane.m=2000"]), tmp_path, "none", EngineOptions(jobs=1),
    )  # fmt: skip
    point = ds.isel(m=0, manoeuvre=0)
    path = str(point["path"].values)
    assert str(point["status"].values) == "solved" and path.startswith("control SQP, cold")
    assert np.isnan(float(point["shortest_time_s"]))
    bound = Library(ds).problem("startup", m=2000).optimal.residual_sway
    assert float(point["residual_sway_rad"]) <= bound or path.endswith(
        "polished by full collocation"
    )


def test_a_point_too_short_for_its_crane_is_screened_infeasible_without_a_long_solve(tmp_path):
    """T = 10 s is below the start-up's shortest time (~14 s, README "Minimum time"): the
    free-time screen says so; no long solve runs (no IPOPT iterations recorded)."""
    grid = parse_grid(["crane.m=2000"])
    short = [*COARSE, "optimal.final_time=10"]
    ds = run_library(PAPER, short, grid, tmp_path, "none", EngineOptions(jobs=1), model="full")
    point = ds.isel(m=0, manoeuvre=0)
    assert str(point["status"].values) == "infeasible" and str(point["path"].values) == "screen"
    assert int(point["iterations"]) == -1
    assert 10.5 < float(point["shortest_time_s"]) < 30.0
    assert "shortest feasible time" in str(point["reason"].values)


@pytest.mark.slow
def test_the_fast_paths_status_does_not_depend_on_the_neighbour_it_started_from():
    """One point warm from each of two neighbours and cold: solved every time, the same
    re-simulated residual sway within 1e-4 rad (the issue's bound; measured ~1e-8)."""
    source = ProblemSource.from_file(PAPER, [*FAST, *MODELS["control"]])
    left = solve_point(source, ("crane.m=1500",))
    right = solve_point(source, ("crane.m=3000",))
    outcomes = [solve_point(source, ("crane.m=2200",))]
    for name, near in (("m = 1500", left), ("m = 3000", right)):
        hint = {**near["warm_start"], "from": name}
        outcomes.append(solve_point(source, ("crane.m=2200",), hint))
    assert [o["status"] for o in outcomes] == ["solved"] * 3
    assert [o["path"].split(",")[1].strip() for o in outcomes] == [
        "cold", "warm from m = 1500", "warm from m = 3000"
    ]  # fmt: skip
    sway = [o["metrics"]["residual_sway_rad"] for o in outcomes]
    assert max(sway) - min(sway) < 1e-4


def test_a_fast_point_no_sqp_solves_is_decided_by_the_cold_screen(tmp_path):
    """T = 10 s on the fast path: the SQP fails (cold: no neighbour), the screen shows the
    shortest time beyond T: infeasible, the path lists what was tried."""
    short = [*FAST, "optimal.final_time=10"]
    ds = run_library(PAPER, short, parse_grid(["crane.m=2000"]), tmp_path, "none",
                     EngineOptions(jobs=1))  # fmt: skip
    point = ds.isel(m=0, manoeuvre=0)
    path = str(point["path"].values)
    assert str(point["status"].values) == "infeasible"
    assert path.startswith("control SQP, cold failed") and path.endswith("screen")
    assert 10.5 < float(point["shortest_time_s"]) < 30.0


def test_breakpoint_export_round_trips_through_the_simulator(reference, tmp_path):
    done = cli("library-export", reference, "--at", "m=2500", "--out", tmp_path, "--quiet")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "breakpoints_startup.csv").read_text()
    assert "t [s],f1 [Hz],f2 [Hz]" in text.splitlines()  # commands.csv's header
    t, f = read_breakpoint_table(text)
    lib = Library.open(reference)
    problem = lib.problem("startup", m=2500)
    tr = simulate_commands(problem, t, f)
    direct = Optimizer(bind(problem), verbose=False, threads=1).solve().trajectory
    assert np.allclose(tr.t, direct.t, rtol=0, atol=1e-9)
    for name in ("phi", "psi", "x", "u", "nu_r", "nu_t", "M_el1", "M1", "f1", "f2"):
        span = np.ptp(direct[name]) or 1.0
        assert np.max(np.abs(tr[name] - direct[name])) <= 1e-6 * span, name
    metrics = compute_metrics(tr, hold_start=t[-1], manoeuvre_end=t[-1])
    stored = lib.dataset.sel(m=2500, manoeuvre="startup")
    for name in ("residual_sway_rad", "peak_elastic_torque_slew_Nm", "peak_drive_torque_slew_Nm"):
        assert np.isclose(metrics[name], float(stored[name]), rtol=1e-4), name


def test_export_takes_the_grid_key_as_well_as_the_axis_name(reference, tmp_path):
    by_name = Library.open(reference).commands("startup", m=2300)
    by_key = Library.open(reference).commands("startup", **{"crane.m": 2300})
    assert np.array_equal(by_name.f, by_key.f) and not by_key.on_grid
    done = cli("library-export", reference, "--at", "crane.m=2300", "--out", tmp_path, "--quiet")
    assert done.returncode == 0, done.stderr
    assert (
        read_breakpoint_table((tmp_path / "breakpoints_startup.csv").read_text())[1].shape[0] == 2
    )
    both = ("--at", "crane.m=2300", "--at", "m=2300")
    for at, needle in ((both, "given twice"), (("--at", "crane.z=40"), "not an axis")):
        done = cli("library-export", reference, *at, "--out", tmp_path / "x", "--quiet")
        assert done.returncode == 2 and needle in done.stderr.strip().splitlines()[-1]


def test_resume_after_interrupt_gives_the_store_of_an_undisturbed_run(reference, tmp_path):
    seen = []

    def interrupt(entry):
        seen.append(entry)
        raise KeyboardInterrupt  # Ctrl-C after the first finished point

    with pytest.raises(KeyboardInterrupt):
        build(tmp_path, progress=interrupt)
    partial = load(tmp_path)
    assert sorted(partial["status"].values.ravel()) == ["pending", "solved"]
    resumed = []
    build(tmp_path, progress=resumed.append)
    assert sorted(bool(e.get("reused")) for e in resumed) == [False, True]
    # The undisturbed run warm-started its second point from the first; the resumed one
    # had no optimum in memory and started it cold: the same optimum, another path.
    done, undisturbed = load(tmp_path), load(reference)
    assert sorted(done["path"].values.ravel()) == ["collocation, cold"] * 2
    run_facts = ("path", "iterations", "solve_time_s")
    xr.testing.assert_allclose(done.drop_vars(run_facts), undisturbed.drop_vars(run_facts),
                               rtol=1e-5)  # fmt: skip


def test_cli_library_check_reports_off_grid_samples(reference, tmp_path):
    done = cli("library-check", reference, "--samples", "3", "--jobs", "1", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "check.json").read_text())
    s = report["summary"]["startup"]
    assert s["simulated"] == 3 and s["uncovered"] == 0
    assert 2000 < report["points"][0]["point"]["m"] < 2500
    assert s["residual_sway_rad"]["off_grid"]["max"] > 0
    assert (
        "| startup | residual sway in the hold [mrad] | off_grid |"
        in (tmp_path / "check.md").read_text()
    )


def test_killed_worker_loses_no_point(reference, tmp_path):
    from distributed import Client, LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address="127.0.0.1:0",
        scheduler_kwargs={"allowed_failures": 1}, silence_logs=50,
    ) as cluster, Client(cluster) as client:  # fmt: skip
        killed = []

        def kill_one_busy_worker():
            deadline = time.monotonic() + 60
            while not killed and time.monotonic() < deadline:
                busy = [w for w, keys in client.processing().items() if keys]
                if busy:
                    time.sleep(0.3)  # mid-task: the solve has started
                    pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                time.sleep(0.05)

        killer = threading.Thread(target=kill_one_busy_worker, daemon=True)
        killer.start()
        build(tmp_path, EngineOptions(scheduler=cluster.scheduler_address))
        killer.join(timeout=5)
    assert killed
    assert_same_library(load(tmp_path), load(reference))


def _start(cmd, **kw):
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, **kw)


def _stop(*processes):
    for p in processes:
        if p.poll() is None:
            p.terminate()
    for p in processes:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def test_real_scheduler_and_worker_as_separate_processes(reference, tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
    py = sys.executable
    scheduler = _start(
        [py, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
         "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(scheduler_file)],
        env=env,
    )  # fmt: skip
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            assert scheduler.poll() is None, scheduler.stderr.read().decode()
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = _start(
            [py, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
             "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
            env=env,
        )  # fmt: skip
        out = tmp_path / "lib"
        done = cli(
            "library", PAPER, *sum((["--set", s] for s in COARSE), []), "--grid", GRID[0],
            "--braking", "none", "--model", "full", "--scheduler", address, "--out", out,
            timeout=300,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert f"dask: 1 worker(s) at {address}" in done.stdout
        assert_same_library(load(out), load(reference))
        assert json.loads((out / "library.json").read_text())["manoeuvres"]["startup"] == {
            "solved": 2
        }
    finally:
        _stop(*(p for p in (worker, scheduler) if p is not None))


@pytest.mark.slow
def test_start_up_and_braking_over_a_2x2_grid(tmp_path):
    grid = ["crane.m=2000,2500", "initial.u0=18,20"]
    ds = run_library(
        PAPER, ["optimal.collocation.intervals=30"], parse_grid(grid), tmp_path,
        options=EngineOptions(jobs=2),
    )  # fmt: skip
    assert list(ds["manoeuvre"].values) == ["startup", "braking"]
    assert set(ds["status"].values.ravel()) <= {"solved", "infeasible"}
    lib = Library(ds)
    braking = lib.commands("braking", m=2250, u0=19)
    assert braking.f[0, 0] == pytest.approx(50.0) and braking.t[-1] == 15.0
    assert Path(tmp_path / "library.zarr").is_dir()
    report = check_library(lib, 4, 0, EngineOptions(jobs=2))
    fig = envelope_figure(lib, report)  # one row per manoeuvre: feasible region, samples
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert len(titles) == 4 and titles[0].startswith("startup, T = 20 s")
    assert all(s["within_target"] == s["simulated"] for s in report["summary"].values())


def _crippled_screen(monkeypatch):
    """A screen that stops after 3 IPOPT iterations: a solver failure, not infeasibility;
    no optimiser is reused from another test (the worker cache is bypassed)."""
    from cranectl.studies.library import point

    real = point.screen_problem

    def screen(problem):
        short = real(problem)
        ipopt = {**short.optimal.ipopt, "max_iter": 3}
        return short.replace(optimal=dataclasses.replace(short.optimal, ipopt=ipopt))

    monkeypatch.setattr(point, "screen_problem", screen)
    monkeypatch.setattr(point, "worker_cached", lambda kind, key, build, size=4: build())
    return point


def test_a_screen_that_fails_without_showing_infeasibility_does_not_stop_the_point(monkeypatch):
    """The screen's iteration limit proves nothing: the long solve runs and solves the point
    (the 2.2 t, 18 m crane the screen once called infeasible)."""
    from cranectl.problem import load_problem
    from cranectl.studies.engine import ProblemSource

    point = _crippled_screen(monkeypatch)
    source = ProblemSource.from_problem(load_problem(PAPER, COARSE))
    out = point.solve_point(source, ("crane.m=2200", "initial.u0=18"))
    assert out["status"] == "solved", out["reason"]
    assert out["path"].startswith("screen failed (Maximum_Iterations_Exceeded), collocation")
    assert np.isnan(out["shortest_time_s"])


def test_a_point_no_solve_converges_on_is_failed_with_the_solvers_message(monkeypatch):
    from cranectl.problem import load_problem
    from cranectl.studies.engine import ProblemSource

    point = _crippled_screen(monkeypatch)
    source = ProblemSource.from_problem(load_problem(PAPER, [*COARSE, "optimal.ipopt.max_iter=3"]))
    out = point.solve_point(source, ("crane.m=2200",))
    assert out["status"] == "failed" and "Maximum_Iterations_Exceeded" in out["reason"]
    assert out["path"].endswith(": failed")
