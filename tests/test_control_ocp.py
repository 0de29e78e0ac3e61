"""The crane OCP on the control model (optimal.model: control), multiple shooting with RK4.

Fast: its rows vanish where they should, its RK4 steps follow the largest |λ|. Slow: its
optimum, re-simulated on the full model, reproduces the full-model collocation optimum's
re-simulated metrics (residual sway within the bound for both; peak elastic torque within
3 %, peak sway within 5 %: the issue's statement; measured 0.8 % and 2 %), the control
model agrees with the full model on that optimal start-up,
and the polish replaces it by the full-model optimum where the bound is not met.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from cranectl.errors import ProblemError
from cranectl.model.reduced import steady_motion
from cranectl.optimal import Optimizer, build_crane_ocp
from cranectl.optimal.optimizer import largest_eigenvalue
from cranectl.optimal.terminal import END_POSITIONS
from cranectl.problem import bind, load_problem
from cranectl.simulation import SupplyProgram
from cranectl.studies.control_check import compare_models
from cranectl.transcription.shooting import RK4_REAL_LIMIT

#: The control model's fast path: its default solver, the Gauss-Newton SQP, here on CasADi's
#: virtual machine (a test compiles nothing).
CONTROL = [
    "optimal.model=control",
    "optimal.transcription=multiple_shooting",
    "optimal.solver_options.compile=false",
]


def _control(*sets):
    """The problem bound to the control model."""
    return bind(_problem(*sets), model="control")


def _problem(*sets):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_problem("problems/paper_startup.yaml", list(sets))


def test_terminal_rows_vanish_on_the_control_models_steady_motion():
    """The end targets (the full model's steady motion with the rope paying out) are the
    control model's too."""
    setup = _control(*CONTROL)
    cocp = build_crane_ocp(setup)
    numbers = cocp.numbers(setup)
    P, model = numbers.parameters, cocp.model
    p, u_e = cocp.fields.get(P, "p"), float(cocp.fields.get(P, "end_u"))
    f_end = cocp.fields.get(P, "end_f")
    for u in (u_e, u_e + 1.0):  # the slope carries the targets to another rope length
        _, lowering = steady_motion(model, p, u, f_end)
        # On the manifold the load radius grows with the rope: ẋ = (dx/du) u̇.
        x_rate = END_POSITIONS.view(cocp.fields.get(P, "end_slope")).load_radius * lowering
        x, _ = steady_motion(model, p, u, f_end, x_rate=x_rate)
        X = np.concatenate([x, f_end, [7e4]])
        rows = np.array(cocp.ocp.terminal(X, np.zeros(2), P, np.zeros(X.size))).ravel()
        assert np.max(np.abs(rows)) < 2e-3, rows  # mrad, cm, 0.01 rad/s, Hz
    g0 = np.array(cocp.ocp.initial(np.asarray(numbers.guess.x)[:, 0], P)).ravel()
    assert np.max(np.abs(g0)) < 1e-9


def test_rk4_steps_follow_the_largest_eigenvalue():
    """The fewest RK4 steps with max|λ| δ <= half RK4's limit; too few set by hand: refused."""
    for N, substeps in ((100, 1), (10, None)):
        ipopt = "optimal.solver=ipopt"
        opt = Optimizer(
            bind(_problem(*CONTROL, ipopt, f"optimal.collocation.intervals={N}")), verbose=False
        )
        lam = largest_eigenvalue(opt.crane_ocp, opt.numbers)
        assert 0.5 < lam < 3.0  # 1/s: the slow modes only
        m = opt.transcription.method.substeps
        h = opt.crane_ocp.settings.final_time / N
        assert lam * h / m <= 0.5 * RK4_REAL_LIMIT < (lam * h / (m - 1) if m > 1 else np.inf)
        assert substeps is None or m == substeps
        # IPOPT with L-BFGS on the control model: the exact Hessian is never built.
        assert "hess_lag" not in opt.transcription.derivatives
    with pytest.raises(ProblemError, match="shooting_substeps"):
        Optimizer(
            bind(
                _problem(*CONTROL, "optimal.collocation.intervals=4", "optimal.shooting_substeps=1")
            ),
            verbose=False,
        )


def test_control_model_refuses_a_free_final_time():
    with pytest.raises(ProblemError, match="optimal.model"):
        build_crane_ocp(_control(*CONTROL, "optimal.free_final_time=true"))


@pytest.fixture(scope="module")
def reference():
    return Optimizer(bind(_problem()), verbose=False).solve()


@pytest.mark.slow
def test_shooting_on_the_control_model_reproduces_the_collocation_optimum(reference):
    result = Optimizer(bind(_problem(*CONTROL)), verbose=False).solve()
    summary = result.solver_summary()
    assert summary["model"] == "control" and summary["transcription"] == "multiple_shooting"
    assert summary["polish"].startswith("none")
    m, ref = result.metrics, reference.metrics
    assert m["residual_sway_rad"] <= 1e-4 and ref["residual_sway_rad"] <= 1e-4
    peak = "peak_elastic_torque_slew_Nm"
    assert m[peak] == pytest.approx(ref[peak], rel=0.03)
    assert m["peak_sway_rad"] == pytest.approx(ref["peak_sway_rad"], rel=0.05)
    # The shooting states follow the full model's re-simulation of their own commands.
    assert summary["max_relative_deviation"] < 0.02
    # The control model itself on the optimal start-up, against the full model (IDAS both;
    # measured 0.060 / 0.107 mrad, 0.58 kN·m; the prototype's 0.068 / 0.110, 0.60).
    tr = result.trajectory
    refs = np.vstack([tr["f1_ref"], tr["f2_ref"]])
    program = SupplyProgram(refs[:, 0].copy(), np.diff(refs, axis=1) / np.diff(tr.t))
    agreement = compare_models(bind(_problem(*CONTROL)), program, tr.t, "optimal start-up")
    assert agreement.deviation["nu_r"] < 0.1e-3 and agreement.deviation["nu_t"] < 0.16e-3
    assert agreement.deviation["M_el1"] < 1.0e3
    assert agreement.largest_eigenvalue < 2.5  # RK4 at 0.2 s: |λ| h < 0.5 << 2.785


@pytest.mark.slow
def test_polish_gives_the_full_models_optimum_where_the_bound_is_not_met(reference):
    result = Optimizer(
        bind(_problem(*CONTROL, "optimal.residual_sway=1e-6")), verbose=False
    ).solve()
    summary = result.solver_summary()
    assert summary["polish"].startswith("full-model collocation")
    assert summary["control_optimum_residual_sway_rad"] > 1e-6
    peak = "peak_elastic_torque_slew_Nm"
    assert result.metrics[peak] == pytest.approx(reference.metrics[peak], rel=2e-3)
    assert result.solution.cost == pytest.approx(reference.solution.cost, rel=1e-4)


@pytest.mark.slow
def test_the_gauss_newton_sqp_reaches_ipopts_optimum_of_the_same_nlp():
    """optimal.solver: sqp (Gauss-Newton, HPIPM, merit line search) on the control model's
    shooting NLP against IPOPT on the same NLP: the same cost, states, controls and
    re-simulated metrics; the residuals its Hessian comes from are the statement's cost."""
    sqp = Optimizer(bind(_problem(*CONTROL)), verbose=False).solve()
    assert sqp.solver == "sqp"  # the default on the control model's shooting
    ipopt = Optimizer(
        bind(_problem(*CONTROL, "optimal.solver=ipopt", "optimal.ipopt.tol=1.0e-10")), verbose=False
    ).solve()
    a, b = sqp.solution, ipopt.solution
    assert a.success and b.success
    assert a.iterations < 15  # measured 7 (IPOPT 17-21)
    assert a.cost == pytest.approx(b.cost, rel=1e-6)
    scale = np.maximum(np.ptp(b.x_grid, axis=1), np.max(np.abs(b.x_grid), axis=1))[:, None]
    assert np.max(np.abs(a.x_grid - b.x_grid) / scale) < 1e-3
    np.testing.assert_allclose(a.u, b.u, atol=1e-3 * np.ptp(b.u))
    for key in ("residual_sway_rad", "peak_elastic_torque_slew_Nm", "energy_slew_J"):
        assert sqp.metrics[key] == pytest.approx(ipopt.metrics[key], rel=1e-3, abs=1e-7)
    history = sqp.solver_summary()["sqp_iterations"]
    assert len(history["merit"]) == a.iterations


@pytest.mark.slow
def test_the_sqp_relaxes_an_inconsistent_first_qp_and_solves_the_braking():
    """The paper's braking from its ramp guess: the first QP's linearised end rows are
    inconsistent with the bounds (measured: HPIPM and PIQP both report it infeasible); the
    relaxed QP (θ < 1) starts the SQP, which ends at IPOPT's optimum of the same NLP."""

    def braking(*sets):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_problem("problems/paper_braking.yaml", [*CONTROL, *sets])

    sqp = Optimizer(bind(braking()), verbose=False).solve()
    ipopt = Optimizer(bind(braking("optimal.solver=ipopt")), verbose=False).solve()
    theta = sqp.solver_summary()["sqp_iterations"]["theta"]
    assert theta[0] < 1.0 and theta[-1] == 1.0
    assert sqp.solution.cost == pytest.approx(ipopt.solution.cost, rel=1e-6)
    assert sqp.metrics["residual_sway_rad"] == pytest.approx(
        ipopt.metrics["residual_sway_rad"], rel=1e-2, abs=1e-7
    )
