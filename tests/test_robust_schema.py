"""The optimal.robust section: intervals as lists, scenario cranes on the diagonal."""

import pytest
from conftest import PAPER

from cranectl.errors import ProblemError
from cranectl.optimal.robust import scenario_problems
from cranectl.problem import load_problem

ROBUST = PAPER.parent / "paper_startup_robust.yaml"


def test_scenarios_are_the_nominal_and_the_diagonal():
    problem = load_problem(ROBUST)
    assert problem.optimal.robust.rope_length == (-0.2, 0.2)
    cranes = scenario_problems(problem)
    assert cranes[0] is problem
    s_n = problem.motors.slew.s_n
    got = sorted(
        (round(c.initial.u0, 9), round(c.crane.m, 6), round(c.motors.slew.s_n / s_n, 9))
        for c in cranes
    )
    assert got == [(16.0, 1400.0, 1.0), (20.0, 2000.0, 0.8), (20.0, 2000.0, 1.0),
                   (20.0, 2000.0, 1.2), (24.0, 2600.0, 1.0)]  # fmt: skip
    two = scenario_problems(load_problem(ROBUST, ["optimal.robust.scenarios=2"]))
    assert len(two) == 5  # the two ends of each axis and the nominal
    plain = scenario_problems(load_problem(ROBUST, ["optimal.robust.slip=[0, 0]"]))
    assert len(plain) == 3  # no slip axis


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("optimal.robust.rope_length=[0.2, -0.2]", "increasing"),
        ("optimal.robust.rope_length=[0.2]", "list of 2 numbers"),
        ("optimal.robust.mass=abc", "list of 2 numbers"),
        ("optimal.robust.rope_length=[-0.2, x]", r"rope_length\[1\]"),
    ],
)
def test_bad_robust_sections_name_the_key(override, match):
    with pytest.raises(ProblemError, match=match):
        load_problem(ROBUST, [override])


def test_robust_needs_a_fixed_time_startup():
    problem = load_problem(ROBUST, ["optimal.free_final_time=true", "optimal.min_final_time=5"])
    with pytest.raises(ProblemError, match="optimal.robust"):
        scenario_problems(problem)


@pytest.mark.slow
def test_the_robust_startup_calms_every_scenario_crane():
    """One set of commands, re-simulated on each scenario crane: every one ends calm."""
    import numpy as np

    from cranectl.analysis.metrics import compute_metrics
    from cranectl.optimal.robust import RobustOptimizer
    from cranectl.problem import bind
    from cranectl.problem.setup import under_references
    from cranectl.simulation import SupplyProgram, run_program, simulator_for

    problem = load_problem(ROBUST, ["optimal.collocation.intervals=50"])
    result = RobustOptimizer(bind(problem)).solve()
    assert result.metrics["residual_sway_rad"] <= 1e-3
    tr, T = result.trajectory, result.final_time
    program = SupplyProgram.from_samples(tr.t, np.vstack([tr["f1"], tr["f2"]]))
    f0 = bind(problem).f0
    for crane in scenario_problems(problem)[1:]:
        setup = under_references(bind(crane), f0)
        sim = simulator_for(setup, tr.t, slip_compensation=False)
        other = run_program(setup, program, tr.t, simulator=sim)
        assert compute_metrics(other, hold_start=T, manoeuvre_end=T)["residual_sway_rad"] <= 1e-3


def test_a_scenario_crane_s_column_speed_error_is_a_sway_kick():
    """A robust scenario crane's end row (√(z x)(φ̇ − Ω_ss)/u)² / ω² ≤ (KICK_SHARE b)²: zero
    on that crane's own steady motion (its slip's Ω_ss, not the nominal's), growing with
    the square of a column-speed error; the nominal crane's OCP has no such row."""
    import numpy as np

    from cranectl.model import equilibrium
    from cranectl.optimal.statement import build_crane_ocp, numeric_parameters
    from cranectl.optimal.terminal import KICK_SHARE, end_targets
    from cranectl.problem import bind

    problem = load_problem(ROBUST)
    hot = scenario_problems(problem)[-1]  # critical slip +20 %
    assert hot.motors.slew.s_n > problem.motors.slew.s_n
    setup = bind(hot)
    cocp = build_crane_ocp(setup, bounded_sway=True, sway_only=True)
    names = cocp.row_names["terminal"]
    kick_row = next(i for i, n in enumerate(names) if "kick" in n)
    f_end = np.array([hot.motors.slew.f_n, hot.motors.hoist.f_n])
    u = float(end_targets(setup)["end_u"])
    end, _ = equilibrium.paying_out(setup.model, setup.p, u, f_end)
    model, coords = setup.model, cocp.variables.coords
    xdot = np.array(model.f(end.x, f_end, setup.p)).ravel()
    P = numeric_parameters(setup, cocp.fields)

    def kick(x):
        Y = coords.from_model(np.concatenate([x, f_end, [0.0]]))
        Yd = coords.from_model(np.concatenate([xdot, [0.0, 0.0, 0.0]]))
        return float(np.array(cocp.ocp.terminal(Y, np.zeros(2), P, Yd)).ravel()[kick_row])

    assert abs(kick(end.x)) < 1e-9
    s = model.state(end.x)
    dw = 5e-5  # rad/s
    x = end.x.copy()
    x[model.state_names.index("phi_dot")] += dw
    c = hot.crane
    expected = (np.sqrt(c.z * s.x) * dw / s.u) ** 2 / (c.g / s.u)
    assert kick(x) == pytest.approx(expected / (KICK_SHARE * hot.optimal.residual_sway) ** 2, 1e-9)
    nominal = build_crane_ocp(bind(problem), bounded_sway=True).row_names["terminal"]
    assert not any("kick" in n for n in nominal)
