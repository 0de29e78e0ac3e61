"""Every validation rule of a problem file, run through the real command line.

Each case is a small variation of problems/paper_startup.yaml (loaded with yaml, mutated,
dumped to a temporary file) or a ``--set`` override. The run must end with the documented
exit code, an ``error: ...`` line naming the dotted key (and the value, where there is one),
and never a traceback.
"""

from __future__ import annotations

import copy
import os
import subprocess
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

from cranectl.errors import EXIT_BAD_INPUT, EXIT_OK

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper_startup.yaml"
BRAKING = ROOT / "problems" / "paper_braking.yaml"
DELETE = object()


def paper_raw() -> dict:
    return yaml.safe_load(PAPER.read_text())


def braking_raw() -> dict:
    """paper_braking.yaml resolved onto its base (a self-contained steady-state file)."""
    from cranectl.problem.loader import _read_raw

    return _read_raw(BRAKING, ())


def mutate(raw: dict, changes: dict) -> dict:
    """A copy of ``raw`` with dotted keys set (or removed with DELETE)."""
    out = copy.deepcopy(raw)
    for key, value in changes.items():
        *parents, last = key.split(".")
        node = out
        for part in parents:
            node = node.setdefault(part, {})
        if value is DELETE:
            del node[last]
        else:
            node[last] = value
    return out


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cranectl.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=cwd or ROOT,
    )


def assert_bad_input(res: subprocess.CompletedProcess, *needles: str) -> None:
    assert res.returncode == EXIT_BAD_INPUT, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1, res.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


# (id, base, changes, words the error line must contain: the key first)
CASES = [
    # --- schema: unknown, missing, wrong type, non-finite -------------------------------
    ("unknown-key", paper_raw, {"crane.I11": 1.0}, ["crane.I11", "did you mean 'I1'"]),
    ("unknown-section", paper_raw, {"simulaton": {"t_end": 1}}, ["simulaton", "'simulation'"]),
    ("missing-key", paper_raw, {"crane.m": DELETE}, ["crane.m", "missing", "[kg]"]),
    ("missing-section", paper_raw, {"motors.hoist": DELETE}, ["motors.hoist", "missing"]),
    ("missing-name", paper_raw, {"name": DELETE}, ["name", "missing"]),
    ("text-for-number", paper_raw, {"crane.m": "heavy"}, ["crane.m", "'heavy'", "number"]),
    ("bool-for-number", paper_raw, {"crane.I2": True}, ["crane.I2", "True", "number"]),
    ("list-for-section", paper_raw, {"crane": [1, 2]}, ["crane", "mapping"]),
    ("number-for-bool", paper_raw, {"optimal.free_final_time": 3}, ["free_final_time", "3"]),
    ("number-for-text", paper_raw, {"name": 17}, ["name", "17", "text"]),
    ("bad-choice", paper_raw, {"initial.state": "stedy"}, ["initial.state", "'steady'"]),
    ("bad-scheme", paper_raw, {"optimal.collocation.scheme": "rk4"}, ["scheme", "'rk4'"]),
    ("infinite", paper_raw, {"crane.I1": float("inf")}, ["crane.I1", "inf", "finite"]),
    ("nan", paper_raw, {"crane.C1": float("nan")}, ["crane.C1", "nan", "finite"]),
    ("huge-int", paper_raw, {"crane.C2": 10**400}, ["crane.C2", "finite"]),
    # --- physically impossible single values ---------------------------------------------
    ("zero-mass", paper_raw, {"crane.m": 0}, ["crane.m", "is 0", "> 0"]),
    ("negative-mass", paper_raw, {"crane.m": -5.0}, ["crane.m", "is -5", "> 0"]),
    ("negative-inertia", paper_raw, {"crane.I3": -1.0}, ["crane.I3", "is -1", "> 0"]),
    ("zero-inertia", paper_raw, {"crane.I1": 0}, ["crane.I1", "is 0"]),
    ("zero-stiffness", paper_raw, {"crane.C2": 0}, ["crane.C2", "is 0", "> 0"]),
    ("negative-stiffness", paper_raw, {"crane.C1": -3}, ["crane.C1", "is -3"]),
    ("negative-damping", paper_raw, {"crane.b2": -1}, ["crane.b2", "is -1", ">= 0"]),
    ("zero-rope", paper_raw, {"initial.u0": 0}, ["initial.u0", "is 0", "> 0"]),
    ("negative-rope", paper_raw, {"initial.u0": -3}, ["initial.u0", "is -3"]),
    ("zero-drum", paper_raw, {"crane.r": 0}, ["crane.r", "is 0"]),
    ("zero-outreach", paper_raw, {"crane.z": 0}, ["crane.z", "is 0", "> 0"]),
    ("negative-outreach", paper_raw, {"crane.z": -40}, ["crane.z", "is -40"]),
    ("zero-gravity", paper_raw, {"crane.g": 0}, ["crane.g", "is 0"]),
    ("fractional-tackle", paper_raw, {"crane.n": 2.5}, ["crane.n", "2.5", "positive integer"]),
    ("zero-tackle", paper_raw, {"crane.n": 0}, ["crane.n", "positive integer"]),
    ("efficiency>1", paper_raw, {"motors.slew.eta": 1.2}, ["motors.slew.eta", "1.2", "(0, 1]"]),
    ("negative-M0", paper_raw, {"crane.M0": -1}, ["crane.M0", "is -1"]),
    ("zero-dt", paper_raw, {"simulation.dt": 0}, ["simulation.dt", "is 0"]),
    ("slip-margin>1", paper_raw, {"optimal.limits.slip_margin": 1.5}, ["slip_margin", "1.5"]),
    ("intervals-zero", paper_raw, {"optimal.collocation.intervals": 0}, ["intervals", "is 0"]),
    (
        "intervals-fraction",
        paper_raw,
        {"optimal.collocation.intervals": 10.5},
        ["optimal.collocation.intervals", "10.5", "positive integer"],
    ),
    ("degree-fraction", paper_raw, {"optimal.collocation.degree": 2.5}, ["degree", "2.5"]),
    ("degree-too-high", paper_raw, {"optimal.collocation.degree": 12}, ["degree", "12", "9"]),
    ("zero-final-time", paper_raw, {"optimal.final_time": 0}, ["optimal.final_time", "is 0"]),
    ("negative-final-time", paper_raw, {"optimal.final_time": -2}, ["final_time", "is -2"]),
    ("ipopt-list", paper_raw, {"optimal.ipopt": {"tol": [1]}}, ["optimal.ipopt.tol", "[1]"]),
    # --- motors: omega_n >= omega_0, lambda <= 1 ----------------------------------------
    (
        "omega_n=omega_0",
        paper_raw,
        {"motors.hoist.omega_n": 157},
        ["motors.hoist.omega_n", "157", "omega_0 = 157"],
    ),
    (
        "omega_n>omega_0",
        paper_raw,
        {"motors.slew.omega_n": 110},
        ["motors.slew.omega_n", "110", "104.67"],
    ),
    ("lambda=1", paper_raw, {"motors.hoist.M_cr": 195}, ["motors.hoist.M_cr", "195", "lambda"]),
    ("lambda<1", paper_raw, {"motors.hoist.M_cr": 100}, ["motors.hoist.M_cr", "100"]),
    ("overload<=1", paper_raw, {"motors.slew.overload": 0.9}, ["motors.slew.overload", "0.9"]),
    (
        "overload-missing",
        paper_raw,
        {"motors.hoist.overload": DELETE, "motors.hoist.critical_slip_from": "overload"},
        ["motors.hoist.overload", "missing"],
    ),
    # --- initial state outside the model's domain ---------------------------------------
    (
        "rope-shorter-than-stretch",
        paper_raw,
        {"crane.C2": 50},
        ["initial.u0", "is 20", "static stretch", "98.1"],
    ),
    (
        "steady-slew-motor-too-weak",
        braking_raw,
        {"crane.M0": 2.0e5},
        ["crane.M0", "200000", "99.07 kN·m", "never turns"],
    ),
    (
        "steady-hoist-motor-too-weak",
        braking_raw,
        {"crane.m": 2.0e5},
        ["crane.m", "200000", "breakdown torque", "runs away"],
    ),
    (
        "steady-motion-not-found",
        braking_raw,
        {"motors.slew.i": 20, "crane.M0": 1000},
        ["initial.state", "'steady'", "no steady"],
    ),
    # --- cross-field: simulation and optimal ----------------------------------------------
    ("dt>t_end", paper_raw, {"simulation.dt": 40}, ["simulation.dt", "40", "t_end = 30"]),
    ("rtol>=1", paper_raw, {"simulation.rtol": 2}, ["simulation.rtol", "2"]),
    (
        "min_final_time>=final_time",
        paper_raw,
        {"optimal.free_final_time": True, "optimal.min_final_time": 25},
        ["optimal.min_final_time", "25", "final_time = 20"],
    ),
    (
        "hold<2-periods",
        paper_raw,
        {"optimal.hold": 5},
        ["optimal.hold", "is 5", "pendulum periods", "17.9"],
    ),
    (
        "braking-without-target",
        braking_raw,
        {"optimal.target": {}},
        ["optimal.target.slew_angle", "missing", "braking"],
    ),
    (
        "braking-not-steady",
        braking_raw,
        {"initial.state": "static"},
        ["initial.state", "'static'", "braking"],
    ),
    (
        "braking-constant-resistance",
        braking_raw,
        {"model.resistance": "constant"},
        ["model.resistance", "'constant'", "smooth_sign"],
    ),
    (
        "cycle-from-steady",
        braking_raw,
        {"optimal.kind": "cycle"},
        ["initial.state", "'steady'", "cycle"],
    ),
    (
        "startup-above-frequency-limit",
        paper_raw,
        {"optimal.limits.frequency_max": 40},
        ["optimal.limits.frequency_max", "40", "f_n = 50"],
    ),
]


def run_many(jobs: dict[str, list]) -> dict[str, subprocess.CompletedProcess]:
    """Run independent command lines concurrently (each is a fresh interpreter)."""
    workers = max(2, min(8, 2 * (os.cpu_count() or 1)))
    with ThreadPoolExecutor(workers) as pool:
        futures = {k: pool.submit(run_cli, *args) for k, args in jobs.items()}
        return {k: f.result() for k, f in futures.items()}


@pytest.fixture(scope="module")
def case_results(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cases")
    jobs = {}
    for k, (name, base, changes, _) in enumerate(CASES):
        path = folder / f"case{k}.yaml"
        path.write_text(yaml.safe_dump(mutate(base(), changes), sort_keys=False))
        jobs[name] = ["check", path]
    return run_many(jobs)


@pytest.mark.parametrize(("name", "needles"), [pytest.param(i, n, id=i) for i, _, _, n in CASES])
def test_check_rejects_malformed_file(case_results, name, needles):
    assert_bad_input(case_results[name], *needles)


@pytest.mark.parametrize(
    ("changes", "needles"),
    [
        ({"crane.m": -1}, ["crane.m", "is -1"]),
        ({"crane.I11": 1.0}, ["crane.I11", "did you mean 'I1'"]),
        ({"motors.hoist.omega_n": 160}, ["motors.hoist.omega_n", "160"]),
    ],
    ids=["negative-mass", "unknown-key", "omega_n"],
)
def test_simulate_rejects_malformed_file_and_writes_nothing(tmp_path, changes, needles):
    path = tmp_path / "problem.yaml"
    path.write_text(yaml.safe_dump(mutate(paper_raw(), changes), sort_keys=False))
    out = tmp_path / "out"
    assert_bad_input(run_cli("simulate", path, "--out", out), *needles)
    assert not out.exists()


SET_CASES = [
    ("crane.m=-1", ["crane.m", "is -1", "> 0"]),
    ("crane.m=heavy", ["crane.m", "'heavy'", "number"]),
    ("crane.m=.inf", ["crane.m", "finite"]),
    ("crane.mm=3000", ["crane.mm", "did you mean 'm'"]),
    ("crane.n=2.5", ["crane.n", "positive integer"]),
    ("initial.u0=0", ["initial.u0", "is 0"]),
    ("initial.state=moving", ["initial.state", "'moving'"]),
    ("crane.m.x=1", ["crane.m", "not a section"]),
    ("crane.m", ["crane.m", "KEY=VALUE"]),
    ("=3", ["KEY=VALUE"]),
    ("crane..m=3", ["KEY=VALUE"]),
    ("crane.m=[1, 2", ["crane.m", "not valid YAML"]),
    ("crane.m=2001-13-45", ["crane.m", "not valid YAML"]),
    ("optimal.collocation.intervals=12.5", ["optimal.collocation.intervals", "12.5"]),
    ("motors.slew.omega_n=200", ["motors.slew.omega_n", "200"]),
    ("crane.C2=50", ["initial.u0", "static stretch"]),
]


@pytest.fixture(scope="module")
def set_results():
    return run_many({o: ["check", PAPER, "--set", o] for o, _ in SET_CASES})


@pytest.mark.parametrize(("override", "needles"), SET_CASES)
def test_set_goes_through_the_same_validation(set_results, override, needles):
    assert_bad_input(set_results[override], *needles)


def test_set_on_steady_file_checks_the_steady_motion():
    assert_bad_input(
        run_cli("check", BRAKING, "--set", "motors.slew.i=20", "--set", "crane.M0=1000"),
        "initial.state",
        "no steady",
    )


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("crane: [\n", ["not valid YAML"]),
        ("", ["must be a mapping", "empty"]),
        ("- 1\n- 2\n", ["must be a mapping", "list"]),
        ("name: x\ncrane: {m: 2001-13-45}\n", ["not valid YAML"]),
        ("\x00\x01binary", ["not valid YAML"]),
    ],
    ids=["broken", "empty", "list", "bad-date", "binary"],
)
def test_unreadable_files(tmp_path, text, needles):
    path = tmp_path / "problem.yaml"
    path.write_text(text)
    assert_bad_input(run_cli("check", path), *needles)


def test_not_utf8_and_missing_files(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: Kran für Stahl\n".encode("latin-1"))
    assert_bad_input(run_cli("check", path), "cannot read")
    assert_bad_input(run_cli("check", tmp_path / "nope.yaml"), "does not exist")
    assert_bad_input(run_cli("check", tmp_path), "cannot read")


# --- extends ------------------------------------------------------------------------------


def test_extends_missing_file(tmp_path):
    (tmp_path / "child.yaml").write_text("extends: nowhere.yaml\nname: child\n")
    assert_bad_input(run_cli("check", tmp_path / "child.yaml"), "extends", "nowhere.yaml")


def test_extends_cycle(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: b.yaml\nname: a\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\nname: b\n")
    assert_bad_input(run_cli("check", tmp_path / "a.yaml"), "extends", "cycle")


def test_extends_itself(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: ./a.yaml\nname: a\n")
    assert_bad_input(run_cli("check", tmp_path / "a.yaml"), "extends", "cycle")


def test_extends_not_a_name(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: [1, 2]\nname: a\n")
    assert_bad_input(run_cli("check", tmp_path / "a.yaml"), "extends", "file")


def test_extends_error_in_base_is_reported(tmp_path):
    base = mutate(paper_raw(), {"crane.m": -2})
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    (tmp_path / "child.yaml").write_text("extends: base.yaml\nname: child\n")
    assert_bad_input(run_cli("check", tmp_path / "child.yaml"), "crane.m", "is -2")


def test_extends_relative_to_the_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "base.yaml").write_text(PAPER.read_text())
    (tmp_path / "sub" / "child.yaml").write_text(
        "extends: base.yaml\nname: child\ncrane: {m: 2500}\n"
    )
    res = run_cli("check", "sub/child.yaml", cwd=tmp_path)
    assert res.returncode == EXIT_OK, res.stderr
    assert "valid (child)" in res.stdout


def test_parse_problem_refuses_extends():
    from cranectl.errors import ProblemError
    from cranectl.problem import parse_problem

    with pytest.raises(ProblemError, match="extends"):
        parse_problem("extends: paper_startup.yaml\nname: x\n")


# --- warnings and YAML 1.1 quirks -----------------------------------------------------------


@pytest.mark.parametrize("name", sorted(p.name for p in PAPER.parent.glob("*.yaml")))
def test_no_shipped_problem_file_warns(name):
    """paper_startup chooses critical_slip_from: overload on purpose (the paper's λ = 2.8
    against M_cr/M_n = 2.31): a deliberate choice is not warned about."""
    res = run_cli("check", PAPER.parent / name)
    assert res.returncode == EXIT_OK, res.stderr
    assert "warning" not in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize("u0", ["5000", "300", "0.01"])
def test_a_rope_that_no_boom_crane_could_hang_is_refused(u0):
    res = run_cli("check", PAPER, "--set", f"initial.u0={u0}")
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith("error: initial.u0: ") and f"is {u0} m" in line


def test_a_rope_as_long_as_the_outreach_is_a_tall_crane_warned_to_give_its_tip_height():
    """30 m of rope on a 30 m outreach: no tip height given, so not refused; the warning names
    the key that would let it be checked."""
    res = run_cli("check", PAPER, "--set", "initial.u0=30", "--set", "crane.z=30")
    assert res.returncode == EXIT_OK, res.stderr
    (line,) = [ln for ln in res.stderr.splitlines() if "crane.tip_height" in ln]
    assert line.startswith("warning: initial.u0: ") and "outreach crane.z = 30 m" in line


@pytest.mark.parametrize(
    ("u0", "tip", "where"), [("40", "35", "hang below the ground"), ("28", "30", "whole run")]
)
def test_the_rope_is_checked_against_a_given_tip_height_at_the_start_and_end(u0, tip, where):
    """At 28 m on a 30 m tip the load starts clear, but lowered for the start-up and its hold
    (about 45 s at 0.084 m/s, 3.8 m) it reaches the ground."""
    res = run_cli("check", PAPER, "--set", f"initial.u0={u0}", "--set", f"crane.tip_height={tip}")
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith("error: initial.u0: ") and where in line
    assert f"crane.tip_height = {tip} m" in line


@pytest.mark.parametrize(
    ("key", "value", "numbers"),
    [("crane.m", "100000", ("61.31 kN·m", "48.3 kN·m")), ("crane.M0", "120000", ("99.07 kN·m",))],
)
def test_a_crane_its_motors_cannot_move_is_refused_naming_the_limit(key, value, numbers):
    """The hoist cannot hold a load beyond its breakdown torque; the slewing motor cannot turn
    a column whose resistance exceeds its largest torque: exit 2, no nan, no solver output."""
    res = run_cli("check", PAPER, "--set", f"{key}={value}")
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith(f"error: {key}: is {value} ") and "nan" not in line
    assert all(n in line for n in numbers) and "i eta M_cr" in line


def test_a_changed_outreach_with_the_papers_calibration_is_told_what_to_recalibrate():
    """The load and the rope are operating variables: no warning; another outreach keeps the
    paper's boom in I3 and its fitted M0."""
    res = run_cli("check", PAPER, "--set", "crane.m=5000", "--set", "initial.u0=12")
    assert res.returncode == EXIT_OK and "warning" not in res.stderr, res.stderr
    res = run_cli("check", PAPER, "--set", "crane.m=5000", "--set", "crane.z=30")
    assert res.returncode == EXIT_OK, res.stderr
    (line,) = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert "crane.z = 30 m differs from the paper's 40 m outreach" in line
    assert "recalibrate crane.I3 and crane.M0 for this crane" in line
    mine = ["crane.z=30", "crane.I3=3e6", "crane.M0=30000"]
    res = run_cli("check", PAPER, *sum((["--set", s] for s in mine), []))
    assert res.returncode == EXIT_OK and "warning" not in res.stderr


def test_lambda_warning_for_torque_ratio(tmp_path):
    path = tmp_path / "problem.yaml"
    path.write_text(yaml.safe_dump(mutate(paper_raw(), {"motors.hoist.overload": 3.0})))
    res = run_cli("check", path)
    assert res.returncode == EXIT_OK, res.stderr
    hoist = [ln for ln in res.stderr.splitlines() if "motors.hoist" in ln]
    assert len(hoist) == 1 and hoist[0].startswith("warning: ")
    assert "overload = 3" in hoist[0] and "M_cr/M_n = 2.5" in hoist[0]
    assert "uses M_cr/M_n" in hoist[0]


def test_yaml11_exponents_without_dot_are_numbers(tmp_path):
    text = PAPER.read_text()
    for old, new in (
        ("b1: 1.0e+5", "b1: 1e5"),
        ("b2: 1.5e+5", "b2: 1.5e5"),
        ("b: 2.1e+5", "b: 2.1E+5"),
        ("m: 2000 ", "m: 2e3 "),
    ):
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "problem.yaml"
    path.write_text(text)
    res = run_cli("check", path, "--set", "crane.C2=1.50796e5", "--set", "simulation.t_end=3e1")
    assert res.returncode == EXIT_OK, res.stderr
    assert "Traceback" not in res.stderr

    from cranectl.problem import load_problem

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the paper's deliberate λ choice warns no more
        p = load_problem(path, ["crane.C2=1.50796e5"])
    assert (p.crane.b1, p.crane.b2, p.crane.b, p.crane.m, p.crane.C2) == (
        1e5,
        1.5e5,
        2.1e5,
        2e3,
        150796.0,
    )
    assert isinstance(p.crane.m, float)


def test_valid_files_check_ok():
    for name in ("paper_startup", "paper_braking", "slew_cycle"):
        res = run_cli("check", ROOT / "problems" / f"{name}.yaml")
        assert res.returncode == EXIT_OK, (name, res.stderr)
        assert "Traceback" not in res.stderr
        assert f"valid ({name})" in res.stdout


MPC = PAPER.parent / "mpc_startup.yaml"


def test_an_mpc_horizon_shorter_than_one_sample_is_refused():
    res = run_cli("check", MPC, "--set", "mpc.horizon=0.1")
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith("error: mpc.horizon: is 0.1 s") and "mpc.sample_time = 0.2 s" in line


@pytest.mark.parametrize(("key", "value"), [("degree", "3"), ("max_iter", "80")])
def test_a_setting_the_rti_does_not_read_is_warned_naming_key_and_solver(key, value):
    res = run_cli("check", MPC, "--set", "mpc.solver=rti", "--set", f"mpc.{key}={value}")
    assert res.returncode == EXIT_OK, res.stderr
    (line,) = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert f"mpc.{key} = {value} is not used by mpc.solver 'rti'" in line
    res = run_cli("check", MPC, "--set", "mpc.solver=ipopt", "--set", f"mpc.{key}={value}")
    assert res.returncode == EXIT_OK and "warning" not in res.stderr, res.stderr


@pytest.mark.parametrize("solver", ["sqp", "fatrop"])
def test_a_free_final_time_on_a_stage_wise_solver_is_refused(solver):
    """HPIPM and Fatrop cannot take the free final time's column (their init asserted: exit
    70 before); refused naming the key."""
    res = run_cli("check", PAPER, "--set", f"optimal.solver={solver}", "--set",
                  "optimal.free_final_time=true")  # fmt: skip
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith(f"error: optimal.solver: is '{solver}'") and "use ipopt" in line
