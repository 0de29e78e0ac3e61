"""Drive-ready exports: the breakpoint table of the optimal references, units in every CSV
header, and the sampled CSVs' step chosen with ``--dt``."""

from __future__ import annotations

import io
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import PAPER, paper_problem

from cranectl.optimal import Optimizer, commands_csv, controls_csv
from cranectl.problem import bind
from cranectl.simulation.trajectory import CSV_COLUMNS, UNITS, Trajectory


def _read(text: str) -> tuple[list[str], np.ndarray]:
    header, *rows = text.splitlines()
    return header.split(","), np.loadtxt(io.StringIO("\n".join(rows)), delimiter=",", ndmin=2)


@pytest.fixture(scope="module")
def problem():
    return paper_problem("optimal.collocation.intervals=30")


@pytest.fixture(scope="module")
def result(problem):
    return Optimizer(bind(problem), verbose=False).solve()


def test_commands_csv_is_the_breakpoint_table_in_hz_rpm_and_percent(problem, result):
    names, data = _read(commands_csv(result, problem))
    assert names == ["t [s]", "f1 [Hz]", "f2 [Hz]", "n1_sync [rpm]", "n2_sync [rpm]",
                     "f1 [% of rated]", "f2 [% of rated]"]  # fmt: skip
    t = data[:, 0]
    T, N = result.final_time, result.solution.N
    assert len(t) == N + 2  # the N + 1 knots of the OCP grid, then the end of the hold
    assert t[: N + 1] == pytest.approx(np.linspace(0, T, N + 1))
    assert t[-1] == pytest.approx(result.trajectory.t[-1])
    tr = result.trajectory
    # Linear between the knots: the re-simulated references are the table, interpolated.
    for col, name in ((1, "f1"), (2, "f2")):
        # µs and µHz in the table: within 2e-5 Hz of the references themselves
        assert np.interp(tr.t, t, data[:, col]) == pytest.approx(tr[name], abs=2e-5)
    slew, hoist = problem.motors.slew, problem.motors.hoist
    assert data[:, 3] == pytest.approx(data[:, 1] / slew.f_n * slew.omega_0 * 30 / math.pi)
    assert data[:, 4] == pytest.approx(data[:, 2] / hoist.f_n * hoist.omega_0 * 30 / math.pi)
    assert data[-1, 5:] == pytest.approx([100.0, 100.0], abs=1e-3)  # a start-up ends rated


def test_controls_csv_has_units_and_takes_a_step(result):
    names, full = _read(controls_csv(result))
    assert names == ["t [s]", "M1 [N·m]", "M2 [N·m]", "f1 [Hz]", "f2 [Hz]"]
    assert len(full) == len(result.trajectory.t)
    _, coarse = _read(controls_csv(result, dt=0.1))
    t = result.trajectory.t
    assert coarse[1, 0] == pytest.approx(0.1)
    assert len(coarse) == int(np.floor(t[-1] / 0.1 + 1e-9)) + 1
    every = result.trajectory.resampled(0.1)
    assert coarse[:, 0] == pytest.approx(every.t)
    assert coarse[:, 1] == pytest.approx(every["M1"])
    assert coarse[:, 1] == pytest.approx(np.interp(every.t, t, result.trajectory["M1"]))


def test_every_trajectory_column_names_its_unit():
    assert set(CSV_COLUMNS) <= set(UNITS)
    t = np.linspace(0, 1, 11)
    tr = Trajectory(t, {c: np.zeros_like(t) for c in CSV_COLUMNS if c != "t"})
    header = tr.csv_text().splitlines()[0].split(",")
    assert header[0] == "t [s]" and "M_el1 [N·m]" in header and "energy [J]" in header
    assert all(h.endswith("]") for h in header)


def test_resampling_interpolates_between_samples_and_refuses_a_bad_step():
    t = np.linspace(0, 1, 11)
    tr = Trajectory(t, {"x": 2 * t})
    half = tr.resampled(0.05)  # not a multiple of the 0.1 s step: interpolated
    assert half.t == pytest.approx(np.linspace(0, 1, 21))
    assert half["x"] == pytest.approx(2 * half.t)
    double = tr.resampled(0.2)  # a whole multiple: every other sample itself
    assert double.t == pytest.approx(t[::2]) and double["x"] == pytest.approx(2 * t[::2])
    with pytest.raises(ValueError):
        tr.resampled(0.0)


def test_simulate_dt_chooses_the_csv_step(tmp_path):
    cmd = [sys.executable, "-m", "cranectl.cli", "simulate", str(PAPER), "--out", str(tmp_path),
           "--set", "simulation.t_end=2", "--dt", "0.1", "--quiet"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    names, data = _read((tmp_path / "trajectory.csv").read_text(encoding="utf-8"))
    assert names[0] == "t [s]" and len(data) == 21
    assert data[:, 0] == pytest.approx(np.linspace(0, 2, 21))
