"""Solver backends (IPOPT, Fatrop, SQP/HPIPM) on the same statement, and the stage order."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from test_collocation import CRANE_GUESS, CRANE_J_STAR, crane_ocp

from cranectl.problem import bind
from cranectl.transcription import Collocation, Layout, MultipleShooting, Transcription
from cranectl.transcription.interval import interval_function
from cranectl.transcription.nlp import build_nlp
from cranectl.transcription.shooting import shooting_interval_function

METHODS = {
    "collocation": Collocation(N=50, degree=3, scheme="radau"),
    "multiple_shooting": MultipleShooting(N=50, substeps=4),
}
#: (transcription, backend) pairs that solve the container crane; SQP with HPIPM on the
#: collocation NLP does not converge (exact Hessian, 48 collocation "controls" a stage).
CASES = [
    ("collocation", "fatrop"),
    ("multiple_shooting", "fatrop"),
    ("multiple_shooting", "sqp"),
]


@pytest.fixture(scope="module")
def reference() -> dict:
    """IPOPT's optimum of the container crane per transcription."""
    out = {}
    for name, method in METHODS.items():
        res = Transcription(crane_ocp(), method, {"tol": 1e-10}, verbose=False).solve(
            guess=CRANE_GUESS
        )
        assert res.success, res.message
        out[name] = res
    return out


@pytest.mark.parametrize(("method", "solver"), CASES)
def test_backends_reach_ipopts_optimum_on_the_container_crane(reference, method, solver):
    res = Transcription(crane_ocp(), METHODS[method], verbose=False, solver=solver).solve(
        guess=CRANE_GUESS
    )
    assert res.success, res.message
    ref = reference[method]
    assert res.cost == pytest.approx(ref.cost, rel=1e-6)
    assert res.cost == pytest.approx(CRANE_J_STAR, rel=1e-3)  # and the published one
    np.testing.assert_allclose(res.u, ref.u, atol=1e-3 * np.ptp(ref.u))
    np.testing.assert_allclose(res.x_grid, ref.x_grid, atol=1e-5 * np.max(np.ptp(ref.x_grid)))


@pytest.mark.parametrize("method", list(METHODS))
def test_stage_order_sorts_variables_and_rows_by_stage(method):
    ocp, m = crane_ocp(), METHODS[method]
    blocks, stages = Layout(ocp, m), Layout(ocp, m, order="stages")
    assert blocks.fingerprint != stages.fingerprint
    nx, nu, N = stages.nx, stages.nu, stages.N
    size = nx * (1 + stages.n_colloc) + nu  # x_k, collocation states, u_k
    # Stage k is one contiguous run of w: x_k first, then its other variables.
    zi = stages.interval_indices()
    for k in range(N):
        own = np.sort(zi[:size, k]) if method == "collocation" else zi[: nx + nu, k]
        np.testing.assert_array_equal(np.sort(own), k * size + np.arange(size))
        np.testing.assert_array_equal(stages.grid_indices()[:, k], k * size + np.arange(nx))
    np.testing.assert_array_equal(stages.grid_indices()[:, N], N * size + np.arange(nx))
    # The same guess unpacks to the same trajectories in both orders.
    for a, b in zip(
        blocks.unpack(blocks.initial_point(CRANE_GUESS)),
        stages.unpack(stages.initial_point(CRANE_GUESS)),
        strict=True,
    ):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    # Rows: each stage's gap row x_{k+1} = F(...) comes first, then the rows that use only
    # that stage's variables (and x_N's rows last).
    shooting = method == "multiple_shooting"
    fun = shooting_interval_function if shooting else interval_function
    nlp = build_nlp(ocp, m, stages, fun(ocp, m, stages))
    r, c = (np.asarray(v) for v in ca.jacobian_sparsity(nlp.g, nlp.w).get_triplet())
    stage_of = np.minimum(c // size, N)
    gap = nlp.g_rows.group == ("dynamics" if shooting else "continuity")
    stage = np.array(
        [stage_of[r == i].min() if gap[i] else stage_of[r == i].max() for i in range(nlp.n_g)]
    )
    assert np.all(np.diff(stage) >= 0)
    for k in range(N):
        rows_k = np.flatnonzero(stage == k)
        assert gap[rows_k[:nx]].all() and not gap[rows_k[nx:]].any()


def test_stage_ordered_nlp_is_the_same_problem():
    """IPOPT on the stage order reaches the block order's optimum (same NLP, permuted)."""
    ocp, m = crane_ocp(), METHODS["multiple_shooting"]
    res = Transcription(ocp, m, {"tol": 1e-10}, verbose=False).solve(guess=CRANE_GUESS)
    fatrop = Transcription(ocp, m, verbose=False, solver="fatrop")
    again = fatrop.solve(guess=CRANE_GUESS)
    warm = fatrop.solve(warm_start=again)
    assert warm.success, warm.message
    assert warm.cost == pytest.approx(res.cost, rel=1e-6)
    assert warm.iterations <= again.iterations


def test_real_time_iterations_converge_to_the_full_solution():
    """One SQP step per call, from a neighbouring problem's solution: the cost error
    shrinks step by step to the full solve's (x1(t_f) = 10, started from x1(t_f) = 9)."""
    ocp = crane_ocp(parametric_target=True)
    tr = Transcription(ocp, METHODS["multiple_shooting"], verbose=False, solver="sqp")
    full = tr.solve(p=[10.0], guess=CRANE_GUESS)
    assert full.success, full.message
    iterate = tr.solve(p=[9.0], guess=CRANE_GUESS)
    errors = [abs(iterate.cost - full.cost)]
    for _ in range(4):
        iterate = tr.rti_step([10.0], iterate)
        assert iterate.iterations <= 1  # 0 once the point is optimal already
        errors.append(abs(iterate.cost - full.cost))
    # Measured: 3.4e-3, 2.9e-6, 2.2e-11, then no further step.
    assert errors[1] < 1e-2 * errors[0]
    assert errors[2] < 1e-3 * errors[1]
    assert errors[-1] <= 1e-8 * full.cost
    np.testing.assert_allclose(iterate.x_grid[0, -1], 10.0, atol=1e-6)


def test_rti_needs_the_sqp_backend():
    tr = Transcription(crane_ocp(), METHODS["multiple_shooting"], verbose=False)
    res = tr.solve(guess=CRANE_GUESS)
    with pytest.raises(ValueError, match="sqp"):
        tr.rti_step(None, res)


@pytest.mark.slow
def test_fatrop_reproduces_ipopts_crane_start_up():
    """The paper's start-up (collocation N = 50): Fatrop on the stage order against IPOPT.

    Fatrop gets CasADi's own derivatives of the mapped NLP (it takes no structured ones),
    so it is slow here (N = 100: 6 s build, 43 s solve against IPOPT's 0.5 + 5 s)."""
    from test_optimal import _problem

    from cranectl.optimal import Optimizer

    results = {}
    for solver in ("ipopt", "fatrop"):
        res = Optimizer(bind(_problem("paper_startup", f"optimal.solver={solver}")), verbose=False)
        results[solver] = res.solve()
    ref, res = results["ipopt"], results["fatrop"]
    summary = res.solver_summary()
    assert summary["solver"] == "fatrop" and summary["success"]
    for key in ("status", "iterations", "cost", "build_time_s", "solve_time_s"):
        assert key in summary
    assert res.solution.cost == pytest.approx(ref.solution.cost, rel=1e-6)
    assert res.metrics["residual_sway_rad"] <= 1e-3
    peak = "peak_elastic_torque_slew_Nm"
    assert res.metrics[peak] == pytest.approx(ref.metrics[peak], rel=0.02)


def test_shooting_refuses_unstable_rk4_steps_on_the_crane():
    """The crane's stiffest mode (|lambda| ~ 1214 1/s) needs RK4 steps below 2.3 ms."""
    from test_optimal import _problem

    from cranectl.errors import ProblemError
    from cranectl.optimal import Optimizer

    problem = _problem("paper_startup", "optimal.transcription=multiple_shooting")
    with pytest.raises(ProblemError, match="shooting_substeps"):
        Optimizer(bind(problem), verbose=False)
