"""The Gauss-Newton SQP to convergence (merit line search), against IPOPT on the same NLP."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from test_collocation import CRANE_GUESS, CRANE_X0, crane_ocp
from test_rti import METHOD, crane_residual

from cranectl.transcription import (
    OCP,
    Collocation,
    LeastSquares,
    MultipleShooting,
    RealTimeIteration,
    Transcription,
    half_squares,
)
from cranectl.transcription.gauss_newton import GaussNewtonSqp, SqpOptions


@pytest.fixture(scope="module")
def ipopt():
    res = Transcription(crane_ocp(), METHOD, {"tol": 1e-12}, verbose=False).solve(guess=CRANE_GUESS)
    assert res.success, res.message
    return res


#: HPIPM's residual tolerances tightened from the SQP's 1e-8: the interior-point QP's
#: solution sits ``~tol / multiplier`` inside an active bound, and so does the SQP's fixed
#: point. Measured on this crane: cost 3.6e-7 above IPOPT's (at its tol 1e-12; IPOPT at its
#: own default 1e-8 is 8.9e-7 above) with 1e-8, 7e-9 with 1e-10.
TIGHT = SqpOptions(
    qp_options=dict.fromkeys(("res_g_max", "res_b_max", "res_d_max", "res_m_max"), 1e-10)
)


def _agrees(res, ref) -> None:
    assert res.success, res.message
    assert res.cost == pytest.approx(ref.cost, rel=5e-8)
    np.testing.assert_allclose(res.u, ref.u, atol=3e-4 * np.ptp(ref.u))
    np.testing.assert_allclose(res.x_grid, ref.x_grid, atol=1e-5 * np.max(np.ptp(ref.x_grid)))


def test_sqp_converges_to_ipopts_optimum_and_records_its_iterations(ipopt):
    default = GaussNewtonSqp(crane_ocp(), METHOD, crane_residual()).solve(guess=CRANE_GUESS)
    assert default.success
    assert default.cost == pytest.approx(ipopt.cost, rel=1e-6)
    res = GaussNewtonSqp(crane_ocp(), METHOD, crane_residual(), TIGHT).solve(guess=CRANE_GUESS)
    _agrees(res, ipopt)
    st = res.stats
    n = res.iterations
    assert 2 < n < 20
    for key in ("merit", "step", "alpha", "infeasibility", "stationarity", "qp_iterations"):
        assert len(st[key]) == n
    # Linear convergence of Gauss-Newton: the step shrinks by a factor each iteration
    # near the solution, and the last one is within the tolerance.
    steps = np.array(st["step"])
    assert np.all(steps[2:] < 0.2 * steps[1:-1])
    assert steps[-1] <= TIGHT.tol_step
    # With a constant penalty, every accepted step decreases the merit (Armijo).
    same_mu = np.diff(st["penalty"]) == 0
    assert np.all(np.diff(st["merit"])[same_mu] < 0)


def test_the_line_search_converges_where_full_gauss_newton_steps_do_not():
    """A double integrator driven to x = 3 under the residual atan(3 (x - 3)): its
    Gauss-Newton step -r/r' overshoots far from the target (the slope 3/(1 + 9 e²) is
    small), so the real-time iteration's full steps wander (step norm still ~100 after 40);
    the merit's line search takes fractions of them and reaches IPOPT's optimum."""
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 0)
    r = ca.Function("r", [x, u, p], [ca.vertcat(ca.atan(3 * (x[0] - 3)), 0.01 * u)])
    ocp = OCP(
        dynamics=ca.Function("f", [x, u, p], [ca.vertcat(x[1], u)]),
        T=1.0,
        stage_cost=half_squares(r, "L"),
        x0=[0.0, 0.0],
        u_lb=[-1000.0],
        u_ub=[1000.0],
    )
    method = MultipleShooting(N=10, substeps=1)
    ref = Transcription(ocp, method, {"tol": 1e-12}, verbose=False).solve()
    assert ref.success
    rti = RealTimeIteration(ocp, method, LeastSquares(stage=r))
    rti.initialise()
    steps = [rti.step() for _ in range(40)]
    assert steps[-1].step_norm > 1.0  # measured ~100: no convergence with full steps
    res = GaussNewtonSqp(ocp, method, LeastSquares(stage=r), TIGHT).solve()
    assert min(res.stats["alpha"]) < 1.0
    assert res.success, res.message
    assert res.cost == pytest.approx(ref.cost, rel=1e-8)
    np.testing.assert_allclose(res.x_grid, ref.x_grid, atol=1e-6)


def test_initial_rows_and_a_linear_terminal_cost_are_held():
    """x0 as ``initial`` rows (stage 0 of the QP) and a terminal cost c·x5(T) that is linear
    (the Gauss-Newton form's ``terminal_linear``): the same optimum as IPOPT's."""
    base = crane_ocp()
    x, p, T = ca.SX.sym("x", 6), ca.SX.sym("p", 0), ca.SX.sym("T")
    free_end = ca.Function("hf", [x, ca.SX.sym("u", 2), p], [x[:4] - ca.DM([10, 14, 0, 0])])
    linear = ca.Function("l", [x, p], [0.05 * x[4]])
    ocp = dataclasses.replace(
        base,
        x0=None,
        initial=ca.Function("h0", [x, p], [x - ca.DM(CRANE_X0)]),
        terminal=free_end,
        terminal_cost=ca.Function("Phi", [x, p, T], [linear(x, p)]),
    )
    ref = Transcription(ocp, METHOD, {"tol": 1e-12}, verbose=False).solve(guess=CRANE_GUESS)
    assert ref.success, ref.message
    lsq = LeastSquares(stage=crane_residual().stage, terminal_linear=linear)
    res = GaussNewtonSqp(ocp, METHOD, lsq, TIGHT).solve(guess=CRANE_GUESS)
    _agrees(res, ref)
    np.testing.assert_allclose(res.x_grid[:, 0], CRANE_X0, atol=1e-9)


def test_the_statement_is_checked_by_name():
    ocp = crane_ocp()
    with pytest.raises(ValueError, match="multiple_shooting"):
        GaussNewtonSqp(ocp, Collocation(N=5), crane_residual())
    x, p = ca.SX.sym("x", 6), ca.SX.sym("p", 0)
    square = ca.Function("l", [x, p], [x[4] ** 2])
    with_phi = dataclasses.replace(
        ocp, terminal_cost=ca.Function("Phi", [x, p, ca.SX.sym("T")], [x[4] ** 2])
    )
    with pytest.raises(ValueError, match="affine"):
        GaussNewtonSqp(
            with_phi, METHOD, dataclasses.replace(crane_residual(), terminal_linear=square)
        )
    with pytest.raises(ValueError, match="half the sum of squares"):
        GaussNewtonSqp(ocp, METHOD, LeastSquares(stage=square_stage()))
    with pytest.raises(KeyError, match="tol_typo"):
        SqpOptions.from_mapping({"tol_typo": 1.0})


def square_stage() -> ca.Function:
    """A residual whose half square is not the crane's stage cost."""
    x, u, p = ca.SX.sym("x", 6), ca.SX.sym("u", 2), ca.SX.sym("p", 0)
    return ca.Function("r", [x, u, p], [ca.vertcat(x[2], u[0])])


def test_a_failed_qp_is_reported():
    """Bounds no control can meet (the trolley's speed limit below its start speed)."""
    ocp = dataclasses.replace(crane_ocp(), x_lb=[-np.inf] * 3 + [1.0, -1.0, -np.inf])
    res = GaussNewtonSqp(ocp, METHOD, crane_residual(), SqpOptions(max_iter=5)).solve(
        guess=CRANE_GUESS
    )
    assert not res.success
    assert res.status.startswith(("QP failed", "line search", "Maximum"))
