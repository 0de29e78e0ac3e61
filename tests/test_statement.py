"""One crane statement (issue #25): four cases, one set of rows.

The open loop on the full model (collocation) and on the control model (multiple shooting),
the IPOPT MPC and the real-time MPC are the one statement in two roles: they carry the same
row keys wherever the model has the row, with the same bounds, and switching ``mpc.solver``
changes no row, bound or weight.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import paper_problem

from cranectl.errors import ProblemError
from cranectl.optimal import build_crane_ocp
from cranectl.optimal.receding import build_horizon_ocp
from cranectl.optimal.terminal import END_ROWS
from cranectl.problem import bind
from cranectl.problem.mpc_schema import Mpc

#: One interval per sample: the horizon both controllers can take.
MPC = Mpc(horizon=4.0, intervals=20, sample_time=0.2)
CONTROL = ("optimal.model=control", "optimal.transcription=multiple_shooting")


@pytest.fixture(scope="module")
def cases(paper):
    problem = paper_problem(*CONTROL)
    full, control = bind(problem), bind(problem, model="control")
    return {
        "optimize full": build_crane_ocp(full),
        "optimize control": build_crane_ocp(control),
        "ipopt mpc": build_horizon_ocp(full, MPC, MPC.horizon, "ipopt"),
        "rti mpc": build_horizon_ocp(control, MPC, MPC.horizon, "rti"),
        "ipopt mpc, control model": build_horizon_ocp(control, MPC, MPC.horizon, "ipopt"),
    }


def _path(case) -> dict:
    """Path row name -> (lb, ub); a softened row (receding horizon) by its first copy."""
    ocp = case.ocp
    names = (case.row_names if hasattr(case, "row_names") else case.statement.row_names)["path"]
    lb, ub = np.asarray(ocp.path_lb, float), np.asarray(ocp.path_ub, float)
    n = len(names)
    if lb.size == 2 * n:  # g − σ ≤ ub, then g + σ ≥ lb
        return {k: (lb[n + i], ub[i]) for i, k in enumerate(names)}
    return {k: (lb[i], ub[i]) for i, k in enumerate(names)}


def _states(case) -> dict:
    v = case.variables if hasattr(case, "variables") else case.statement.variables
    lb, ub = np.asarray(case.ocp.x_lb, float), np.asarray(case.ocp.x_ub, float)
    return {k: (lb[i], ub[i]) for i, k in enumerate(v.states.names)}


def test_the_four_cases_carry_the_same_rows_wherever_the_model_has_them(cases):
    rows = {name: _path(case) for name, case in cases.items()}
    full, control = rows["optimize full"], rows["optimize control"]
    # The control model's hoist delivers the static rope torque: its rate is structurally
    # zero and dropped in one place; every other row is the full model's, same bounds.
    assert set(full) - set(control) == {"hoist torque rate / limit"}
    open_loop = {k: b for k, b in full.items() if "plateau" not in k}
    assert rows["ipopt mpc"] == open_loop
    assert rows["rti mpc"] == {k: b for k, b in control.items() if "plateau" not in k}
    for case in rows.values():  # the same bounds for the same key everywhere
        for key, bounds in case.items():
            assert bounds == full[key], key
    # End rows: those of the model's own states (the control model has no rope stretch,
    # drive, drum or lowering speed: its rope is rigid and its drives quasi-static).
    model = cases["optimize control"].model
    terminal = set(cases["optimize full"].row_names["terminal"])
    lacking = terminal - set(cases["optimize control"].row_names["terminal"])
    need = {"rope_stretch": "beta", "alpha_dot": "alpha_dot", "beta_dot": "beta_dot",
            "u_dot": "u_dot"}  # fmt: skip
    assert lacking == {END_ROWS[k][0] for k in need}
    assert not any(state in model.states for state in need.values())


def test_switching_the_mpc_solver_changes_no_row_bound_or_weight(cases):
    """On one model the IPOPT MPC (collocation) and the RTI MPC (shooting) are the same
    statement: path rows, state and control bounds, and the cost at any point."""
    a, b = cases["ipopt mpc, control model"], cases["rti mpc"]
    assert _path(a) == _path(b)
    assert _states(a) == _states(b)
    np.testing.assert_array_equal(a.ocp.u_lb, b.ocp.u_lb)
    np.testing.assert_array_equal(a.ocp.u_ub, b.ocp.u_ub)
    rng = np.random.default_rng(5)
    scale = np.asarray(a.ocp.x_scale)
    for _ in range(3):
        Y = scale * (1 + 0.1 * rng.standard_normal(scale.size))
        w = rng.standard_normal(3) * np.asarray(a.ocp.u_scale)
        P = a.parameters(bind(paper_problem()).p, Y[:-1], rng.standard_normal(3),
                         rng.standard_normal((4, a.N + 1)))  # fmt: skip
        assert float(a.ocp.stage_cost(Y, w, P)) == pytest.approx(float(b.ocp.stage_cost(Y, w, P)))
        assert float(a.ocp.terminal_cost(Y, P, 1.0)) == pytest.approx(
            float(b.ocp.terminal_cost(Y, P, 1.0))
        )
    # Both read every weight: the sway term (weights.sway) moves both costs alike.
    heavier = Mpc(horizon=4.0, intervals=20, sample_time=0.2, weights=type(MPC.weights)(sway=5))
    setup = bind(paper_problem(*CONTROL), model="control")
    for solver in ("ipopt", "rti"):
        c = build_horizon_ocp(setup, heavier, 4.0, solver)
        assert float(c.ocp.stage_cost(Y, w, P)) > float(b.ocp.stage_cost(Y, w, P))


def test_the_real_time_mpc_needs_one_interval_per_sample(paper):
    """``h = T_h/N`` is the sample time on the real-time iteration (its plan shifts by one
    interval per sample): another ``mpc.intervals`` exits 2 naming it, a linear slack
    penalty (no least squares) names ``mpc.soft_penalty``."""
    setup = bind(paper_problem(*CONTROL), model="control")
    with pytest.raises(ProblemError, match="mpc.intervals"):
        build_horizon_ocp(setup, Mpc(horizon=4.0, intervals=10), 4.0, "rti")
    linear = Mpc(horizon=4.0, intervals=20, soft_penalty="linear")
    with pytest.raises(ProblemError, match="mpc.soft_penalty"):
        build_horizon_ocp(setup, linear, 4.0, "rti")
    assert build_horizon_ocp(setup, linear, 4.0, "ipopt").statement.least_squares is None
