"""Property tests (hypothesis): physics of random valid cranes, and a loader that never crashes.

* For random, physically valid cranes (masses, inertias, stiffnesses, rope lengths and
  outreach over several decades, built by overriding problems/paper_startup.yaml) and random
  states in the model's domain (rope length u > 0, load radius x > 0, sway below 0.5 rad):
  the mass matrix is symmetric positive definite, the state derivatives are finite, and the
  energy balance dE/dt = P_in - 2R holds, so without input power (zero drive torque and no
  resistance, or the dissipative smooth_sign resistance) the energy never rises. A short free
  motion integrated by IDAS confirms it along trajectories.
* Random bytes, random text, random YAML documents and random mutations of a valid file fed
  to ``load_problem``/``parse_problem`` raise nothing but ``ProblemError``.
"""

from __future__ import annotations

import copy
import functools
import math
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cranectl.errors import ProblemError
from cranectl.model import ModelOptions, build_model
from cranectl.problem import load_problem, parameter_vector, parse_problem

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper_startup.yaml"
PAPER_TEXT = PAPER.read_text()
PAPER_RAW = yaml.safe_load(PAPER_TEXT)

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def log_uniform(lo: float, hi: float):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


@st.composite
def cranes(draw, sway_damping=None, resistance=None, m0_zero=False, span=1.0):
    """A physically valid problem: paper_startup.yaml with random crane parameters.

    ``span`` scales the decades each parameter is drawn from (1: wide ranges).
    """

    def around(value: float, decades: float):
        d = decades * span
        return draw(log_uniform(value * 10**-d, value * 10**d))

    c = PAPER_RAW["crane"]
    values = {
        "I1": around(c["I1"], 3),
        "I2": around(c["I2"], 3),
        "I3": around(c["I3"], 3),
        "C1": around(c["C1"], 3),
        "C2": around(c["C2"], 3),
        "b1": around(c["b1"], 3),
        "b2": around(c["b2"], 3),
        "b": around(c["b"], 3),
        "m": around(c["m"], 2),
        "z": around(c["z"], 1.5),
        "r": around(c["r"], 1),
        "n": float(draw(st.integers(1, 12))),
        "M0": 0.0 if m0_zero else around(c["M0"], 2),
    }
    # Any rope a boom crane can hang (validation refuses longer than 300 m whatever the crane).
    u0 = min(around(20.0, 1.5), 250.0)
    # A crane that can move: each motor's largest axis torque i eta M_cr exceeds what it moves
    # (the slewing resistance; the load's static drum torque), as validation requires.
    slew, hoist = PAPER_RAW["motors"]["slew"], PAPER_RAW["motors"]["hoist"]
    assume(values["M0"] < 0.9 * slew["i"] * slew["eta"] * slew["M_cr"])
    drum = values["m"] * 9.81 * values["r"] / values["n"]
    assume(drum < 0.9 * hoist["i"] * hoist["eta"] * hoist["M_cr"])
    # Physically valid means the rope is longer than its static stretch.
    assume(values["m"] * 9.81 / (values["n"] * values["C2"]) < 0.5 * values["n"] * u0)
    overrides = [f"crane.{k}={v!r}" for k, v in values.items()] + [f"initial.u0={u0!r}"]
    # The dynamics hold for any rope under any boom: no crane.tip_height, so the rope's
    # length against the boom (at the start and lowered by the end of the run) only warns.
    overrides.append(
        f"model.sway_damping={sway_damping or draw(st.sampled_from(['smooth', 'paper']))}"
    )
    overrides.append(
        f"model.resistance={resistance or draw(st.sampled_from(['constant', 'smooth_sign']))}"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_problem(PAPER, overrides)


@st.composite
def domain_states(draw, problem, velocity_scale=1.0):
    """A state with u > 0, x > 0 and both sway components within +-0.5 rad."""
    c, u0 = problem.crane, problem.initial.u0
    unit = st.floats(-1.0, 1.0)
    u = u0 * 10 ** draw(st.floats(-0.5, 0.5))
    nu_r = 0.5 * draw(unit)
    x = c.z + nu_r * u
    assume(x > 1e-3 * c.z)
    nu_t = 0.5 * draw(unit)
    phi = 3.0 * draw(unit)
    psi = phi - nu_t * u / math.sqrt(c.z * x)
    alpha = phi + 0.05 * draw(unit)
    beta = (c.n * u - c.m * c.g / (c.n * c.C2) * (1 + 0.5 * draw(unit))) / c.r
    q = [alpha, beta, phi, psi, x, u]
    # Velocities: drive and column ~0.1 rad/s, drum ~10 rad/s, load ~1 m/s, all random.
    scales = np.array([0.1, 10.0, 0.1, 0.1, 1.0, 1.0]) * velocity_scale
    qd = [s * draw(unit) for s in scales]
    return np.array(q + qd, dtype=float)


@functools.lru_cache(maxsize=8)
def energy_rate(options: ModelOptions) -> ca.Function:
    """(x, tau, p) -> (dE/dt along f_torque, P_in - 2R, sum |dE/dx_i f_i|)."""
    model = build_model(options)
    x = ca.SX.sym("x", 12)
    tau = ca.SX.sym("tau", 2)
    p = ca.SX.sym("p", len(model.parameter_names))
    xdot = model.f_torque(x, tau, p)
    grad = ca.gradient(model.energy(x, p), x)
    balance = model.input_power(x, tau, p) - 2 * model.rayleigh(x, p)
    return ca.Function(
        "energy_rate", [x, tau, p], [ca.dot(grad, xdot), balance, ca.sum1(ca.fabs(grad * xdot))]
    )


# ---------------------------------------------------------------------------------------
# Physics of random valid cranes


@FAST
@given(data=st.data())
def test_mass_matrix_is_symmetric_positive_definite(data):
    problem = data.draw(cranes())
    model, p = build_model(problem.model), parameter_vector(problem)
    for _ in range(3):
        x = data.draw(domain_states(problem))
        M = np.array(model.mass_matrix(x[:6], p))
        assert np.all(np.isfinite(M))
        np.testing.assert_allclose(M, M.T, rtol=1e-12, atol=1e-12 * np.abs(M).max())
        assert np.all(np.diag(M) > 0)
        d = 1 / np.sqrt(np.diag(M))
        eig = np.linalg.eigvalsh(d[:, None] * M * d[None, :])  # diagonally scaled
        assert eig.min() > 1e-9, (eig, x)


@FAST
@given(data=st.data())
def test_state_derivatives_are_finite(data):
    problem = data.draw(cranes())
    model, p = build_model(problem.model), parameter_vector(problem)
    limits = [problem.motors.slew.torque_limit_axis, problem.motors.hoist.torque_limit_axis]
    f_n = [problem.motors.slew.f_n, problem.motors.hoist.f_n]
    for _ in range(3):
        x = data.draw(domain_states(problem))
        tau = [lim * data.draw(st.floats(-1, 1)) for lim in limits]
        f_s = [f * data.draw(st.floats(0, 1.2)) for f in f_n]
        assert np.all(np.isfinite(np.array(model.f_torque(x, tau, p))))
        assert np.all(np.isfinite(np.array(model.f(x, f_s, p))))
        assert np.all(np.isfinite(np.array(model.outputs(x, tau, p))))


@FAST
@given(data=st.data())
def test_energy_balance_identity(data):
    """dE/dt = P_in - 2R exactly, for any torque and resistance."""
    problem = data.draw(cranes())
    p = parameter_vector(problem)
    rate = energy_rate(problem.model)
    limits = [problem.motors.slew.torque_limit_axis, problem.motors.hoist.torque_limit_axis]
    for _ in range(3):
        x = data.draw(domain_states(problem))
        tau = [lim * data.draw(st.floats(-1, 1)) for lim in limits]
        dE, balance, scale = (float(v) for v in rate(x, tau, p))
        assert abs(dE - balance) <= 1e-8 * (scale + abs(balance)) + 1e-300, (dE, balance, scale)


@FAST
@given(data=st.data())
def test_energy_never_rises_without_input_power(data):
    """Zero drive torque and either no resistance (M0 = 0) or the dissipative smooth_sign
    resistance: dE/dt = -2R (+ the resistance's power, <= 0) <= 0."""
    resistance = data.draw(st.sampled_from(["constant", "smooth_sign"]))
    problem = data.draw(cranes(resistance=resistance, m0_zero=resistance == "constant"))
    p = parameter_vector(problem)
    rate = energy_rate(problem.model)
    for _ in range(3):
        x = data.draw(domain_states(problem))
        dE, balance, scale = (float(v) for v in rate(x, [0.0, 0.0], p))
        assert balance <= 0.0
        assert dE <= 1e-8 * scale + 1e-300, (dE, balance, scale)


@functools.lru_cache(maxsize=2)
def free_motion_simulator(options: ModelOptions):
    from cranectl.simulation import Simulator

    grid = np.linspace(0.0, 1.0, 101)
    return Simulator(build_model(options), grid, "idas", 1e-9, 1e-9, drive="torque")


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_free_motion_energy_is_non_increasing(data):
    """Integrate 1 s of free motion (ideal torque drive at zero torque, M0 = 0)."""
    from cranectl.simulation import TorqueProgram

    problem = data.draw(
        cranes(sway_damping="smooth", resistance="constant", m0_zero=True, span=0.3)
    )
    model, p = build_model(problem.model), parameter_vector(problem)
    x0 = data.draw(domain_states(problem, velocity_scale=0.2))
    sim = free_motion_simulator(problem.model)
    tr = sim.run(x0, p, TorqueProgram(np.zeros((2, len(sim.t_grid) - 1))))
    X = np.vstack([tr.signals[name] for name in model.state_names])
    E = np.array([float(model.energy(X[:, k], p)) for k in range(X.shape[1])])
    scale = np.abs(E).max() + 1.0
    assert np.all(np.diff(E) <= 1e-6 * scale), np.diff(E).max() / scale
    assert E[-1] <= E[0]


# ---------------------------------------------------------------------------------------
# The loader never crashes


def _only_problem_errors(call):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            call()
        except ProblemError:
            pass


scalars = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
    | st.sampled_from(["1e5", "2.5e-3", "paper", "steady", "static", "1:30", "0x1F", "yes"])
)
documents = st.recursive(
    scalars,
    lambda children: (
        st.lists(children, max_size=4)
        | st.dictionaries(st.text(max_size=8) | st.integers(), children, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_only_raise_problem_error(blob):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p.yaml"
        path.write_bytes(blob)
        _only_problem_errors(lambda: load_problem(path))


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=300))
def test_random_text_only_raises_problem_error(text):
    _only_problem_errors(lambda: parse_problem(text))


@settings(max_examples=150, deadline=None)
@given(documents)
def test_random_yaml_documents_only_raise_problem_error(doc):
    text = yaml.safe_dump(doc)
    _only_problem_errors(lambda: parse_problem(text))


def _paths(node, prefix=()):
    for key, value in node.items():
        yield (*prefix, key)
        if isinstance(value, dict):
            yield from _paths(value, (*prefix, key))


PAPER_PATHS = list(_paths(PAPER_RAW))


@settings(max_examples=200, deadline=None)
@given(
    edits=st.lists(
        st.tuples(st.sampled_from(PAPER_PATHS), st.booleans(), documents), min_size=1, max_size=3
    ),
    state=st.sampled_from(["paper", "static", "steady"]),
)
def test_mutated_valid_file_only_raises_problem_error(edits, state):
    raw = copy.deepcopy(PAPER_RAW)
    raw["initial"]["state"] = state
    for path, delete, value in edits:
        node = raw
        for part in path[:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            continue
        if delete:
            node.pop(path[-1], None)
        else:
            node[path[-1]] = value
    text = yaml.safe_dump(raw)
    _only_problem_errors(lambda: parse_problem(text))


@settings(max_examples=150, deadline=None)
@given(
    key=st.sampled_from([".".join(p) for p in PAPER_PATHS]) | st.text(max_size=20),
    value=st.text(max_size=20) | scalars.map(lambda v: yaml.safe_dump(v).strip()),
)
def test_random_overrides_only_raise_problem_error(key, value):
    _only_problem_errors(lambda: parse_problem(PAPER_TEXT, [f"{key}={value}"]))


@pytest.mark.parametrize(
    "text",
    [
        "a: 2001-13-45",
        "a: !!float x",
        "a: !!int x",
        "? [1]\n: 2",
        "&a [*a]",
        "[" * 2000,
        "crane: &c {m: *c}",
    ],
)
def test_known_pyyaml_traps(text):
    _only_problem_errors(lambda: parse_problem(text))


# ---------------------------------------------------------------------------------------
# Every verb answers or refuses on a plausible crane: check and compare's baseline design


@st.composite
def plausible_cranes(draw):
    """Overrides of an engineer's own crane on the paper's drives: load, rope, outreach and
    (or not) a tip height; some are refused (a load beyond the hoist's breakdown torque, a
    rope reaching the ground), which is an answer too."""
    m = draw(log_uniform(300.0, 40000.0))
    u0 = draw(st.floats(2.0, 80.0))
    z = draw(st.floats(8.0, 60.0))
    out = [f"crane.m={m!r}", f"initial.u0={u0!r}", f"crane.z={z!r}"]
    if draw(st.booleans()):
        out.append(f"crane.tip_height={u0 + draw(st.floats(0.5, 60.0))!r}")
    return out


def _check(overrides: list[str]) -> tuple[int, str]:
    import contextlib
    import io

    from cranectl import cli

    args = ["check", str(PAPER), *[a for o in overrides for a in ("--set", o)]]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(args)
    return code, out.getvalue() + err.getvalue()


def _baseline_design(overrides: list[str]) -> None:
    """compare's baselines for the crane: the design mode from the linear ramp's run and
    every registered baseline built or left out with its reason."""
    from cranectl.errors import CraneError
    from cranectl.optimal import hold_duration
    from cranectl.problem import bind
    from cranectl.simulation.baselines import baseline_strategies, design_mode

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            problem = load_problem(PAPER, overrides)
        except ProblemError:
            return  # refused: an answer
    T = problem.optimal.final_time
    grid = np.arange(0.0, T + hold_duration(problem) + 1e-9, problem.simulation.dt)
    setup = bind(problem)
    try:
        mode = design_mode(setup, grid, T)
    except CraneError:
        return  # a documented failure of the ramp's run (exit 3)
    built = baseline_strategies(setup, grid, T, mode)
    assert all((s.program is None) == bool(s.reason) for s in built.values())
    assert built["ramp"].program is not None


def _assert_answers(overrides: list[str]) -> None:
    code, text = _check(overrides)
    assert code in (0, 2), (code, overrides, text[-500:])  # valid, or refused: never 70
    assert "nan" not in text and "Traceback" not in text, (overrides, text[-500:])
    if code == 2:
        assert len([ln for ln in text.splitlines() if ln.startswith("error: ")]) == 1
    _baseline_design(overrides)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides=plausible_cranes())
def test_check_and_the_baseline_design_answer_on_a_plausible_crane(overrides):
    _assert_answers(overrides)


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides=plausible_cranes())
def test_check_and_the_baseline_design_answer_on_many_plausible_cranes(overrides):
    _assert_answers(overrides)
