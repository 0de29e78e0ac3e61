"""The closed loop on the real-time iteration (``mpc.solver: rti``): control model, EKF on
it, the full-model plant."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import ROOT

from cranectl.control.loop import run_closed_loop
from cranectl.control.reference import hold_reference
from cranectl.problem import bind, load_problem

#: A short, uncompiled steady-slewing loop (4 s horizon: 20 intervals of 0.2 s).
SHORT = ["mpc.solver=rti", "mpc.compile=false", "mpc.horizon=4", "mpc.intervals=20", "mpc.t_end=2"]


def _problem(*overrides: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_problem(ROOT / "problems" / "mpc_gust.yaml", [*SHORT, *overrides])


def _loop(problem, **kw):
    setup = bind(problem)
    ref = hold_reference(setup.model, setup.X_init)
    return run_closed_loop(setup, ref, realtime=False, **kw)


def test_a_forced_failure_applies_the_shifted_plan_and_runs_are_deterministic():
    problem = _problem()
    a = _loop(problem, fail_steps=frozenset({4}))
    assert [r.fallback for r in a.steps] == [k == 4 for k in range(len(a.steps))]
    assert a.preparation_s is not None and a.preparation_s.size == len(a.steps)
    b = _loop(problem, fail_steps=frozenset({4}))
    np.testing.assert_array_equal(a.rates, b.rates)  # the same seed: the same run
    np.testing.assert_array_equal(a.measurements, b.measurements)
    # The fallback is the shifted plan: what the controller would have applied without the
    # failure differs (it re-plans), what it applies is the previous plan's next rate.
    c = _loop(problem)
    assert not np.array_equal(a.rates[:, 4], c.rates[:, 4])
    np.testing.assert_array_equal(a.rates[:, :4], c.rates[:, :4])


@pytest.mark.slow
def test_offset_free_under_a_constant_side_wind():
    """A steady 300 N tangential wind the controller is not told of: through the EKF's
    wind estimate the column holds the commanded speed (no offset) and the load hangs calm
    at the wind's lean, ν_t = −F_t/(m g). (A 4 s horizon, shorter than the pendulum's 9 s
    period, ended 20 % slow: its plan's tail traded the speed against the sway.)"""
    # The default speed and sway weights: the gust scenario's light speed weight (0.01)
    # approaches the speed slowly (1.2 % at 20 s, 0.3-0.8 % over 28-30 s, measured).
    problem = _problem("mpc.t_end=30", "mpc.horizon=10", "mpc.intervals=50",
                       "plant.wind.gust_tangential=null",
                       "plant.wind.tangential=300", "mpc.weights.speed=1",
                       "mpc.weights.sway=0.1")  # fmt: skip
    loop = _loop(problem)
    tr, t = loop.trajectory, loop.trajectory.t
    late = t > 20
    omega = bind(problem).X_init[8]
    assert np.max(np.abs(tr["phi_dot"][late] - omega)) < 0.01 * omega
    crane = problem.crane
    lean = -300.0 / (crane.m * crane.g)
    assert np.max(np.abs(tr["nu_t"][late] - lean)) < 1e-3


@pytest.mark.slow
def test_closed_loop_on_the_nominal_plant_reproduces_the_open_loop_optimum():
    """No mismatch, no wind, no noise: tracking the optimal start-up (its speeds, converter
    references and sway), the RTI closed loop ends as calm as the open-loop optimal commands,
    to the control model's own agreement with the full plant (0.06 mrad radial, 0.12 mrad
    tangential on this start-up, tests/test_control_model.py). Measured: 0.16 mrad against
    1.7e-7 rad since the end rows aim at the true steady motion (before: 0.127 against
    0.074 mrad)."""
    from cranectl.studies.mpc import run_mpc_study

    sensors = ("slew_motor_speed", "column_angle", "drum_angle", "rope_angle_radial",
               "rope_angle_tangential", "torque_slew", "torque_hoist")  # fmt: skip
    quiet = [f"plant.sensors.{name}.noise=0" for name in sensors]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        problem = load_problem(
            ROOT / "problems" / "mpc_startup.yaml",
            ["mpc.solver=rti", "mpc.intervals=50", "mpc.compile=false", "plant.crane.m=null",
             "plant.crane.M0=null", *quiet],
        )  # fmt: skip
    study = run_mpc_study(problem, realtime=False)
    closed = study["metrics"]["closed_loop"]["residual_sway_rad"]
    open_loop = study["metrics"]["open_loop_optimal"]["residual_sway_rad"]
    assert not any(r.fallback for r in study["loop"].steps)
    assert abs(closed - open_loop) < 2e-4


def test_an_end_time_that_cuts_the_gust_short_is_refused_by_key():
    """``--set mpc.t_end=6`` on the gust scenario (the gust ends at 10 s): a bad input naming
    ``mpc.t_end`` before anything is solved, not an internal error in the metrics."""
    from cranectl.errors import ProblemError
    from cranectl.studies.mpc import run_mpc_study

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        problem = load_problem(ROOT / "problems" / "mpc_rti_gust.yaml", ["mpc.t_end=6"])
    with pytest.raises(ProblemError, match=r"mpc\.t_end.*tangential gust .*ends at 10 s"):
        run_mpc_study(problem)
