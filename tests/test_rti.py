"""The real-time iteration (Gauss-Newton QP per sample, preparation / feedback, shift)."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from test_collocation import CRANE_GUESS, crane_ocp

from cranectl.transcription import Collocation, ControlRate, MultipleShooting, Transcription
from cranectl.transcription.rti import RealTimeIteration
from cranectl.transcription.rti_qp import LeastSquares, half_squares

METHOD = MultipleShooting(N=50, substeps=4)


def crane_residual() -> LeastSquares:
    """The container crane's cost ½(x3² + x6² + 0.01(u1² + u2²)) as ½‖r‖²."""
    x, u, p = ca.SX.sym("x", 6), ca.SX.sym("u", 2), ca.SX.sym("p", 0)
    r = ca.vertcat(x[2], x[5], 0.1 * u[0], 0.1 * u[1])
    return LeastSquares(stage=ca.Function("r", [x, u, p], [r]))


@pytest.fixture(scope="module")
def ipopt() -> object:
    res = Transcription(crane_ocp(), METHOD, {"tol": 1e-10}, verbose=False).solve(guess=CRANE_GUESS)
    assert res.success, res.message
    return res


def test_half_squares_is_the_crane_cost():
    r = crane_residual().stage
    ocp = dataclasses.replace(crane_ocp(), stage_cost=half_squares(r, "L"))
    ref = crane_ocp().stage_cost
    for x in np.random.default_rng(1).standard_normal((5, 8)):
        assert float(ocp.stage_cost(x[:6], x[6:], [])) == pytest.approx(
            float(ref(x[:6], x[6:], []))
        )


@pytest.mark.parametrize("qp_solver", ["hpipm", "piqp"])
def test_rti_iterates_converge_to_the_ipopt_solution(ipopt, qp_solver):
    """Repeated on the fixed problem, the RTI is a full-step Gauss-Newton SQP: from the
    linear guess its cost error shrinks at each step to the NLP optimum (IPOPT's)."""
    if qp_solver == "piqp":
        pytest.importorskip("piqp")
    rti = RealTimeIteration(crane_ocp(), METHOD, crane_residual(), qp_solver=qp_solver)
    rti.initialise(CRANE_GUESS)
    costs, steps = [], []
    for _ in range(9):
        step = rti.step()
        assert step.success, step.status
        costs.append(step.cost)
        steps.append(step.step_norm)
    errors = np.abs(np.array(costs[1:]) - ipopt.cost)
    # Measured (HPIPM): steps 2.9, 8e-2, 4e-3, 1e-4, 6e-6, 2e-7, 1e-8: linear convergence.
    assert all(b < 0.1 * a for a, b in zip(steps[1:6], steps[2:7], strict=True))
    assert steps[-1] < 1e-8
    assert errors[-1] < 1e-6 * ipopt.cost
    x_grid, u = rti.trajectory()
    np.testing.assert_allclose(u, ipopt.u, atol=2e-3 * np.ptp(ipopt.u))
    np.testing.assert_allclose(x_grid, ipopt.x_grid, atol=1e-4 * np.max(np.ptp(ipopt.x_grid)))


def test_shift_moves_primal_and_dual_values_one_stage_and_keeps_the_gaps_closed():
    rti = RealTimeIteration(crane_ocp(), METHOD, crane_residual())
    rti.initialise(CRANE_GUESS)
    for _ in range(6):
        assert rti.step().success
    x_old, u_old = rti.trajectory()
    lam_a, lam_x = rti.lam_a.copy(), rti.lam_x.copy()
    rti.shift()
    x_new, u_new = rti.trajectory()
    np.testing.assert_allclose(x_new[:, :-1], x_old[:, 1:], rtol=0, atol=1e-14)
    np.testing.assert_allclose(u_new[:, :-1], u_old[:, 1:], rtol=0, atol=1e-14)
    np.testing.assert_allclose(u_new[:, -1], u_old[:, -1])
    # The appended state is the last interval simulated: every gap stays closed.
    rti.prepare()
    gaps = rti._prepared["lba"][rti._gap_rows]
    assert np.max(np.abs(gaps)) < 1e-8
    nx, ng = 6, 0
    per = nx + ng
    np.testing.assert_array_equal(rti.lam_a[: per * 48], lam_a[per : per * 49])
    np.testing.assert_array_equal(rti.lam_a[per * 49 :], lam_a[per * 49 :])
    ns = 8
    np.testing.assert_array_equal(rti.lam_x[: ns * 49], lam_x[ns : ns * 50])
    assert np.any(lam_a != 0)


def test_a_failed_qp_is_reported_and_leaves_the_iterate_unchanged():
    rti = RealTimeIteration(crane_ocp(), METHOD, crane_residual())
    rti.initialise(CRANE_GUESS)
    for _ in range(3):
        assert rti.step().success
    w = rti.w.copy()
    # The trolley moving at twice its speed limit: no control brings x4 within its bounds
    # in one interval, the QP is infeasible.
    x0 = np.array([0.0, 22.0, 0.0, 5.0, -1.0, 0.0])
    step = rti.step(x0=x0)
    assert not step.success
    assert step.step_norm == 0.0
    np.testing.assert_array_equal(rti.w, w)
    np.testing.assert_allclose(step.u0, rti.first_control())
    # An iteration limit the QP cannot meet fails the same way.
    limited = RealTimeIteration(crane_ocp(), METHOD, crane_residual(), qp_options={"iter_max": 1})
    limited.initialise(CRANE_GUESS)
    assert not limited.step().success


def test_feedback_needs_a_preparation_and_the_statement_is_checked():
    rti = RealTimeIteration(crane_ocp(), MultipleShooting(N=5), crane_residual())
    with pytest.raises(RuntimeError, match="prepare"):
        rti.feedback()
    ocp = crane_ocp()
    with pytest.raises(ValueError, match="multiple_shooting"):
        RealTimeIteration(ocp, Collocation(N=5), crane_residual())
    rate = dataclasses.replace(ocp, control_rate=ControlRate(weight=[1.0, 1.0]))
    with pytest.raises(ValueError, match="control_rate"):
        RealTimeIteration(rate, MultipleShooting(N=5), crane_residual())
    x, u, p = ca.SX.sym("x", 6), ca.SX.sym("u", 2), ca.SX.sym("p", 0)
    wrong = LeastSquares(stage=ca.Function("r", [x, u, p], [ca.vertcat(x[2], x[5])]))
    with pytest.raises(ValueError, match="half the sum of squares"):
        RealTimeIteration(ocp, MultipleShooting(N=5), wrong)
    with pytest.raises(ValueError, match="residual"):
        RealTimeIteration(ocp, MultipleShooting(N=5), LeastSquares())


def test_compiled_linearisation_equals_the_virtual_machine(tmp_path, monkeypatch):
    monkeypatch.setenv("CRANECTL_CACHE", str(tmp_path))
    method = MultipleShooting(N=4, substeps=2)
    plain = RealTimeIteration(crane_ocp(), method, crane_residual())
    fast = RealTimeIteration(crane_ocp(), method, crane_residual(), compile=True)
    again = RealTimeIteration(crane_ocp(), method, crane_residual(), compile=True)
    assert fast.compiled_from_cache is False and again.compiled_from_cache is True
    w = plain.layout.initial_point(CRANE_GUESS)
    for a, b in zip(plain._qp_data(w, []), fast._qp_data(w, []), strict=True):
        np.testing.assert_allclose(np.array(ca.densify(a)), np.array(ca.densify(b)), atol=1e-12)
