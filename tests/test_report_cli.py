"""What the command line says: version, --debug after the verb, warnings, progress, hints,
``check``, ``reproduce``, ``simulate`` on a cycle, and a sweep without a solved point."""

from __future__ import annotations

import io
import json
import logging
import subprocess
import sys

import pytest
from conftest import PAPER, paper_problem

import cranectl
from cranectl import cli, compiled
from cranectl.cli import verbs
from cranectl.errors import EXIT_BAD_INPUT, EXIT_OCP_FAILED, EXIT_OK, EXIT_OUT_OF_TOLERANCE
from cranectl.optimal import feasibility
from cranectl.studies import sweep

CYCLE = PAPER.parent / "slew_cycle.yaml"
SHORT = ["--set", "simulation.t_end=0.5"]


def run_cli(*args) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "cranectl.cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def test_version_is_the_package_version():
    done = run_cli("--version")
    assert done.returncode == 0 and done.stdout.strip() == f"cranectl {cranectl.__version__}"


def test_debug_is_accepted_before_and_after_the_verb():
    parser = cli.build_parser()
    assert parser.parse_args(["check", "p.yaml", "--debug"]).debug is True
    assert parser.parse_args(["--debug", "check", "p.yaml"]).debug is True
    assert parser.parse_args(["check", "p.yaml"]).debug is False


def test_the_motor_data_warning_is_shown_once_and_silenced_by_quiet(tmp_path):
    odd = ("--set", "motors.hoist.overload=3")  # set, but ignored by torque_ratio
    done = run_cli("simulate", PAPER, "--out", tmp_path / "a", *SHORT, *odd)
    assert done.returncode == EXIT_OK, done.stderr
    assert done.stderr.count("warning: motors.hoist: overload = 3") == 1
    quiet = run_cli("simulate", PAPER, "--out", tmp_path / "b", *SHORT, *odd, "--quiet")
    assert quiet.returncode == EXIT_OK and quiet.stderr == "" and quiet.stdout == ""


def test_simulate_says_what_its_energies_cover(tmp_path):
    done = run_cli("simulate", PAPER, "--out", tmp_path, *SHORT)
    assert "energies over 0-0.5 s, simulation.t_end" in done.stdout


def test_simulate_refuses_a_cycle_and_points_to_optimize(tmp_path):
    done = run_cli("simulate", CYCLE, "--out", tmp_path / "out")
    assert done.returncode == EXIT_BAD_INPUT
    assert done.stderr.splitlines()[-1].startswith("error: optimal.kind: is 'cycle'")
    assert "cranectl optimize" in done.stderr and not (tmp_path / "out").exists()


def test_a_broken_rule_is_reported_against_the_overridden_key():
    done = run_cli("check", PAPER, "--set", "crane.m=1e9")
    assert done.returncode == EXIT_BAD_INPUT
    assert done.stderr.splitlines()[-1].startswith("error: crane.m: is 1e9 (--set)")


def test_check_never_prints_nan_and_refuses_a_column_its_motor_cannot_turn():
    fine = run_cli("check", PAPER)
    assert fine.returncode == EXIT_OK and "nan" not in fine.stdout
    weak = run_cli("check", PAPER, "--set", "crane.M0=1e6", "--set", "initial.state=static")
    assert weak.returncode == EXIT_BAD_INPUT and "nan" not in weak.stdout + weak.stderr
    (line,) = weak.stderr.strip().splitlines()
    assert line.startswith("error: crane.M0: is 1e+06 N m") and "never turns" in line


def test_first_compile_announces_itself(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("CRANECTL_CACHE", str(tmp_path))
    monkeypatch.setattr(compiled, "_compile", lambda funs, library, cc: library.touch())
    monkeypatch.setattr(compiled.ca, "external", lambda name, path: name)
    with caplog.at_level(logging.INFO, logger="cranectl"):
        funs, hit = compiled.compiled("f", "key", lambda: ["a", "b"], ["a", "b"])
    assert not hit and funs == ["a", "b"]
    assert any("compiling 2 functions to C" in r.getMessage() for r in caplog.records)
    assert any(r.getMessage().startswith("compiled in ") for r in caplog.records)


def test_optimize_hides_ipopt_unless_asked(tmp_path):
    coarse = ["--set", "optimal.collocation.intervals=30"]
    done = run_cli("optimize", PAPER, "--out", tmp_path, *coarse)
    assert done.returncode == EXIT_OK, done.stderr
    assert "iter    objective" not in done.stdout and "Solve_Succeeded" in done.stdout
    assert (tmp_path / "commands.csv").read_text(encoding="utf-8").startswith("t [s],f1 [Hz]")


def test_an_infeasible_manoeuvre_names_the_shortest_feasible_time(monkeypatch):
    from types import SimpleNamespace

    problem = paper_problem("optimal.final_time=10")
    shortest = SimpleNamespace(final_time=15.04)
    monkeypatch.setattr(feasibility, "shortest_feasible", lambda p: shortest)
    binds = ["the converters' frequency rate (20 Hz/s) for 40% of it"]
    monkeypatch.setattr(feasibility, "binding_limits", lambda r, p: binds)
    said = []

    def infeasible():
        raise feasibility.OCPError("the optimal control problem was not solved: ...")

    with pytest.raises(feasibility.OCPError) as caught:
        feasibility.with_hint(problem, infeasible, said.append)
    text = str(caught.value)
    assert "shortest start-up under these limits takes 15.04 s" in text
    assert f"what binds there: {binds[0]}" in text
    assert "--set optimal.final_time=15.1" in text and said
    assert "--set optimal.free_final_time=true" in text


@pytest.mark.slow
def test_an_infeasible_start_up_gets_the_free_final_time_answer(tmp_path):
    coarse = ["--set", "optimal.collocation.intervals=30", "--set", "optimal.final_time=10"]
    done = run_cli("optimize", PAPER, "--out", tmp_path / "out", *coarse)
    assert done.returncode == EXIT_OCP_FAILED
    assert "dynamics of" in done.stderr or "bound on" in done.stderr
    assert "The shortest start-up under these limits takes" in done.stderr


def test_reproduce_has_a_pass_column_and_refuses_another_crane():
    paper = run_cli("reproduce", PAPER)
    assert paper.returncode == EXIT_OK, paper.stderr
    head, _, *rows = paper.stdout.splitlines()
    assert "| within |" in head and rows and all("| pass |" in r for r in rows)
    other = run_cli("reproduce", PAPER, "--set", "crane.m=3000")
    assert other.returncode == EXIT_BAD_INPUT and other.stdout == ""
    assert "not the paper's crane" in other.stderr and "crane.m is 3000" in other.stderr


def test_reproduce_exits_nonzero_when_a_row_is_out_of_tolerance():
    done = run_cli("reproduce", PAPER, "--set", "model.sway_damping=paper")
    assert done.returncode == EXIT_OUT_OF_TOLERANCE
    assert "**FAIL**" in done.stdout and done.stderr.splitlines()[-1].startswith("error: out of")


def _infeasible_point(T: float) -> dict:
    baseline = {"status": "simulated", **{m: 1.0 for m in sweep.POINT_METRICS}}
    message = "the optimal control problem was not solved: IPOPT says Infeasible"
    return {
        "final_time_s": T,
        "optimal": {"status": "infeasible", "message": message},
        "ramp": dict(baseline),
        "dol": dict(baseline),
    }


def test_a_sweep_without_a_solved_point_says_infeasible_and_exits_4(tmp_path, monkeypatch, capsys):
    points = [_infeasible_point(6.0), _infeasible_point(8.0)]
    monkeypatch.setattr(sweep, "run_sweep", lambda *a, **k: points)
    code = cli.main(["sweep", str(PAPER), "--final-time", "6:8:2", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == EXIT_OCP_FAILED
    assert "error: the optimal start-up is infeasible at every final time of 6:8:2" in err
    assert (tmp_path / "sweep.md").read_text().count("| infeasible |") == 2
    stream = io.StringIO()
    verbs.sweep_progress(False, stream)({**points[0], "total": 2})
    assert "optimal: infeasible" in stream.getvalue()


def test_a_sweep_in_which_nothing_ran_exits_4_with_its_table(tmp_path, monkeypatch, capsys):
    """Every point failed, baselines too: no figure to draw, still sweep.md and exit 4 (not an
    internal error), the message counting what failed."""
    failed = {"status": "failed", "message": "IDAS failed"}
    points = [{"final_time_s": T, "optimal": dict(failed), "ramp": dict(failed)} for T in (6, 8)]
    monkeypatch.setattr(sweep, "run_sweep", lambda *a, **k: points)
    code = cli.main(["sweep", str(PAPER), "--final-time", "6:8:2", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == EXIT_OCP_FAILED, err
    assert "2 of 2 failed, 0 infeasible" in err.splitlines()[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.json", "sweep.md"]


def test_a_sweep_into_another_problems_sweep_is_refused(tmp_path, capsys):
    """Its points would be overwritten one by one while its sweep.json stayed the old one."""
    points = tmp_path / "points"
    points.mkdir()
    theirs = points / sweep.point_name(20.0)
    theirs.write_text(json.dumps({"final_time_s": 20.0, "problem": "another crane's key"}))
    before = theirs.read_bytes()
    code = cli.main(["sweep", str(PAPER), "--final-time", "20:22:2", "--out", str(tmp_path)])
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_BAD_INPUT
    assert line.startswith("error: --out: ") and "holds a sweep of another problem" in line
    assert theirs.read_bytes() == before and [p.name for p in points.iterdir()] == [theirs.name]


def test_a_long_solve_that_prints_nothing_still_shows_that_it_works():
    """The heartbeat's lines while a block runs; none with --quiet."""
    import time

    from cranectl.cli.console import heartbeat

    shown, hidden = io.StringIO(), io.StringIO()
    with heartbeat(False, "solving", every=0.05, stream=shown):
        time.sleep(0.5)
    with heartbeat(True, "solving", every=0.05, stream=hidden):
        time.sleep(0.2)
    assert shown.getvalue().startswith("  ... solving: 0s so far\n") and not hidden.getvalue()


@pytest.mark.parametrize(
    ("status", "stored"),
    [("Infeasible_Problem_Detected", "infeasible"), ("Maximum_Iterations_Exceeded", "failed")],
)
def test_a_sweep_point_is_infeasible_only_where_the_solver_showed_it(monkeypatch, status, stored):
    from cranectl.errors import OCPError

    def solver(problem, verbose=False):
        raise OCPError(f"IPOPT says {status}", status=status)

    monkeypatch.setattr(sweep, "optimize", solver)
    monkeypatch.setattr(sweep, "simulate_baselines", lambda problem, T: {})
    point = sweep.solve_point(PAPER, [], 20.0)
    assert point["optimal"] == {"status": stored, "message": f"IPOPT says {status}"}
