"""The crane OCP: solves, meets its terminal conditions, and its re-simulation agrees."""

import numpy as np
import pytest
from conftest import ROOT

from cranectl.analysis.metrics import sway_deviation
from cranectl.errors import OCPError
from cranectl.model import STATES
from cranectl.optimal import Optimizer, optimize
from cranectl.problem import bind

COARSE = ("optimal.collocation.intervals=50",)


def _problem(name: str, *overrides: str):
    import warnings

    from cranectl.problem import load_problem

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_problem(ROOT / "problems" / f"{name}.yaml", [*COARSE, *overrides])


def _commandable(problem, tr):
    """References on the stable Kloss branch and torques inside the motor envelope."""
    for k, motor in enumerate((problem.motors.slew, problem.motors.hoist)):
        speed = tr[("alpha_dot", "beta_dot")[k]]
        slip = motor.omega_0 * tr[f"f{k + 1}"] / motor.f_n - motor.i * speed
        assert np.max(np.abs(slip)) < motor.s_cr * motor.omega_0
        assert np.max(np.abs(tr[f"M{k + 1}"])) <= motor.torque_limit_axis


@pytest.fixture(scope="module")
def startup():
    problem = _problem("paper_startup")
    return problem, optimize(problem, verbose=False)


def test_startup_reaches_steady_motion_and_the_load_stays_calm(startup):
    problem, res = startup
    tr, T = res.trajectory, res.final_time
    hold = tr.t >= T
    assert np.max(np.abs(tr["phi_dot"][hold] - tr.steady["phi_dot"])) < 0.01 * tr.steady["phi_dot"]
    assert np.max(np.abs(tr["u_dot"][hold] - tr.steady["u_dot"])) < 0.01 * tr.steady["u_dot"]
    # The end rows aim at the steady motion the reports measure against (the rope paying
    # out, the Coriolis tilt): the residual is the re-simulation's, 1.8e-7 rad measured here
    # (5.2e-5 when the end rows held the load's radius).
    assert res.metrics["residual_sway_rad"] <= 1e-5
    assert np.max(sway_deviation(tr)[hold]) <= 1e-3
    assert res.metrics["calm_time_s"] <= T + 1.0
    assert tr.t[-1] - T >= 2 * 2 * np.pi * np.sqrt(problem.initial.u0 / problem.crane.g)
    _commandable(problem, tr)


def test_startup_resimulation_agrees_with_the_collocation_trajectory(startup):
    _, res = startup
    assert set(res.deviation) == set(STATES)
    assert max(res.deviation.values()) < 0.01, res.deviation


def test_startup_beats_the_direct_on_line_baseline(startup, baseline):
    from cranectl.analysis.metrics import compute_metrics

    _, res = startup
    dol = compute_metrics(baseline)
    for key in ("peak_sway_rad", "peak_elastic_torque_slew_Nm", "dynamic_factor_slew"):
        assert res.metrics[key] < dol[key], key
    assert res.metrics["peak_elastic_torque_slew_Nm"] <= 85e3
    assert res.metrics["peak_sway_rad"] <= 0.03


def test_braking_ends_at_rest_at_the_target_angle():
    problem = _problem("paper_braking")
    res = optimize(problem, verbose=False)
    tr, hold = res.trajectory, res.trajectory.t >= res.final_time
    assert tr["phi"][-1] == pytest.approx(problem.optimal.target.slew_angle, abs=1e-3)
    assert np.max(np.abs(tr["phi_dot"][hold])) < 1e-4
    assert np.max(np.abs(tr["u_dot"][hold])) < 1e-4
    assert res.metrics["residual_sway_rad"] <= 1e-3
    assert max(res.deviation.values()) < 0.01
    _commandable(problem, tr)


def test_cycle_slews_and_lowers_rest_to_rest():
    problem = _problem("slew_cycle", "optimal.collocation.intervals=60")
    res = optimize(problem, verbose=False)
    tr = res.trajectory
    assert tr["phi"][-1] == pytest.approx(problem.optimal.target.slew_angle, abs=1e-3)
    assert tr["u"][-1] - tr["u"][0] == pytest.approx(problem.optimal.target.lowering, abs=1e-3)
    assert res.metrics["residual_sway_rad"] <= 1e-3
    assert max(res.deviation.values()) < 0.01


def test_a_torque_bound_below_the_resistance_is_reported_not_crashed():
    """Slip margin 0.05: at most ~10 kN m at the column, far below M0 = 36 kN m."""
    problem = _problem(
        "paper_startup", "optimal.limits.slip_margin=0.05", "optimal.ipopt={max_iter: 200}"
    )
    with pytest.raises(OCPError, match=r"not solved.*violated by"):
        optimize(problem, verbose=False)


def test_warm_re_solve_for_another_load_needs_no_rebuild_and_fewer_iterations():
    problem = _problem("paper_startup")
    optimizer = Optimizer(bind(problem), verbose=False)
    solver = optimizer.transcription.solver
    first = optimizer.solve()
    heavier = _problem("paper_startup", "crane.m=2500")
    warm = optimizer.solve(heavier, warm_start=first.solution)
    cold = Optimizer(bind(heavier), verbose=False).solve()
    assert optimizer.transcription.solver is solver
    assert warm.solution.iterations < cold.solution.iterations
    assert warm.solution.cost == pytest.approx(cold.solution.cost, rel=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize(
    "override",
    ["crane.m=1000", "crane.m=3000", "initial.u0=12", "initial.u0=30", "crane.z=30", "crane.z=50"],
)
def test_the_targets_hold_for_other_cranes(override):
    """Nothing is tuned to the paper's numbers: other loads, ropes and outreaches (the end
    on the true steady motion for each: residual sway <= 1e-5 rad)."""
    problem = _problem("paper_startup", override)
    res = optimize(problem, verbose=False)
    assert res.metrics["residual_sway_rad"] <= 1e-5
    assert max(res.deviation.values()) < 0.01
    _commandable(problem, res.trajectory)


def test_a_warm_start_from_another_layout_is_refused(tmp_path):
    """solution.npz carries the layout fingerprint: another grid is refused, not scrambled."""
    from cranectl.errors import ProblemError
    from cranectl.optimal import WarmStart

    coarse = Optimizer(
        bind(_problem("paper_startup", "optimal.collocation.intervals=20")), verbose=False
    )
    fine = Optimizer(
        bind(_problem("paper_startup", "optimal.collocation.intervals=21")), verbose=False
    )
    fake = WarmStart(
        np.zeros(coarse.transcription.n_w), np.zeros(1), np.zeros(1),
        coarse.transcription.layout.fingerprint,
    )  # fmt: skip
    path = tmp_path / "solution.npz"
    path.write_bytes(fake.npz_bytes())
    loaded = WarmStart.load(path)
    assert loaded.layout == coarse.transcription.layout.fingerprint
    loaded.check(coarse.transcription)  # the same layout passes
    assert coarse.transcription.layout.fingerprint != fine.transcription.layout.fingerprint
    with pytest.raises(ProblemError, match="another variable layout"):
        fine.solve(warm_start=loaded)
    legacy = tmp_path / "legacy.npz"
    np.savez(legacy, w=fake.w, lam_x=fake.lam_x, lam_g=fake.lam_g)
    with pytest.raises(ProblemError, match="no layout fingerprint"):
        WarmStart.load(legacy)
