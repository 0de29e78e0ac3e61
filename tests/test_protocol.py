"""The model protocol: named views of the layout, and the wind-disturbed dynamics it owns."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from cranectl.model import CraneModelProtocol, build_model
from cranectl.model.options import ModelOptions
from cranectl.problem import bind


@pytest.fixture(scope="module")
def model():
    return build_model(ModelOptions())


def test_the_full_model_implements_the_protocol(model):
    """Sizes come from the names, and every Function's dimensions agree with them."""
    assert isinstance(model, CraneModelProtocol) and model.kind == "full"
    assert (model.nx, model.nu, model.nd) == (12, 2, 3)
    assert model.input_names == ("f1", "f2")
    assert model.disturbance_names == ("F_r", "F_t", "M_d")
    for fun in (model.f, model.f_disturbed, model.mass_rhs, model.drive_torques):
        assert [fun.numel_in(i) for i in range(3)] == [model.nx, model.nu, model.n_p]
    assert model.f_disturbed.numel_in(3) == model.nd
    assert model.outputs.numel_out(0) == len(model.output_names)
    assert model.sway.numel_in(1) == model.n_p


def test_numeric_views_read_rows_by_name(model):
    """A state vector gives entries, a (nx, T) trajectory gives rows; groups give q and q̇."""
    x = np.arange(12.0)
    X = np.vstack([x, 10 * x, 100 * x]).T  # (12, 3)
    k = model.index("phi_dot")
    assert k == model.state_names.index("phi_dot")
    assert model.state(x).phi_dot == x[k]
    np.testing.assert_array_equal(model.state(X).phi_dot, X[k])
    np.testing.assert_array_equal(model.state(x).q, x[:6])
    np.testing.assert_array_equal(model.state(X).qd, X[6:])
    assert model.indices(["u", "alpha_dot"]) == [5, 6]
    np.testing.assert_array_equal(model.state(X)[["u", "alpha_dot"]], X[[5, 6]])
    assert model.state(x).dict()["beta_dot"] == x[model.index("beta_dot")]


def test_symbolic_views_are_the_same_expressions(model):
    """On SX and MX the views are the very entries (no copies, no new symbols)."""
    for sym in (ca.SX.sym, ca.MX.sym):
        x, p = sym("x", model.nx), sym("p", model.n_p)
        k = model.index("psi")
        assert ca.is_equal(model.state(x).psi, x[k], 2)
        assert ca.is_equal(model.params(p).C1, p[model.parameter_names.index("C1")], 2)
    X = ca.SX.sym("X", model.nx, 4)
    assert ca.is_equal(model.state(X).u, X[model.index("u"), :])
    assert model.state(X).q.shape == (6, 4)


def test_parameter_view_matches_the_problem(paper):
    setup = bind(paper)
    pv = setup.model.params(setup.p)
    assert pv.C1 == paper.crane.C1 and pv.m == paper.crane.m and pv.M_cr1 > 0


def test_packing_and_errors(model):
    x = model.pack_state(phi_dot=0.1, u=20.0)
    assert model.state(x).phi_dot == 0.1 and model.state(x).u == 20.0
    assert np.count_nonzero(x) == 2
    np.testing.assert_array_equal(model.pack_state(q=np.ones(6))[:6], np.ones(6))
    with pytest.raises(KeyError, match="'phi_ddot' is not a state entry"):
        model.index("phi_ddot")
    with pytest.raises(AttributeError, match="no state entry or group 'speed'"):
        _ = model.state(x).speed
    with pytest.raises(AttributeError, match="read-only"):
        model.state(x).u = 3.0


def test_disturbed_dynamics_without_wind_are_the_model(paper):
    """``f_disturbed(x, f, p, 0) = f(x, f, p)`` on a swinging, moving state, and the implicit
    form ``M q̈ = rhs + Q_w`` holds for the accelerations ``f_disturbed`` returns."""
    setup = bind(paper)
    model, p = setup.model, setup.p
    x = setup.x0 + model.pack_state(psi=0.02, x=0.3, phi_dot=0.05, psi_dot=0.04, u_dot=0.2)
    f = setup.rated_frequencies
    a0 = np.array(model.f(x, f, p)).ravel()
    np.testing.assert_allclose(model.f_disturbed(x, f, p, np.zeros(3)), a0[:, None], rtol=1e-10)
    d = np.array([300.0, -650.0, 2e3])
    xdot = np.array(model.f_disturbed(x, f, p, d)).ravel()
    M, rhs = (np.array(v) for v in model.mass_rhs_disturbed(x, f, p, d))
    np.testing.assert_allclose(M @ model.state(xdot).qd, rhs.ravel(), rtol=1e-9, atol=1e-6)
    M0, rhs0 = (np.array(v) for v in model.mass_rhs(x, f, p))
    np.testing.assert_allclose(M, M0, rtol=1e-12)
    assert not np.allclose(rhs, rhs0)  # the wind is in it


def test_compare_binds_once_and_another_crane_rebuilds_nothing(monkeypatch):
    """Structure once, numbers per crane: ``compare`` binds its problem once, and
    ``Optimizer.solve(other crane)`` states no OCP again (only ``P`` and the guess change)."""
    from conftest import paper_problem

    import cranectl.optimal.optimizer as optimizer_module
    import cranectl.optimal.statement as statement_module
    import cranectl.problem.setup as setup_module
    from cranectl.studies.compare import compare

    counts = {"bind": 0, "build": 0}
    problem = paper_problem("optimal.collocation.intervals=30")
    watched = {"problem": problem}

    def counting(name, real):
        def wrapped(*args, **kwargs):
            # Binds of this problem only: the slip-sensitivity rows bind perturbed motors.
            if name != "bind" or args[0] == watched["problem"]:
                counts[name] += 1
            return real(*args, **kwargs)

        return wrapped

    monkeypatch.setattr(setup_module, "initial_state", counting("bind", setup_module.initial_state))
    monkeypatch.setattr(
        statement_module, "build_crane_ocp", counting("build", statement_module.build_crane_ocp)
    )
    monkeypatch.setattr(
        optimizer_module, "build_crane_ocp", counting("build", optimizer_module.build_crane_ocp)
    )
    result = compare(problem)
    assert counts == {"bind": 1, "build": 1}
    opt = result.optimal
    # The plan answers by name, in model coordinates: the references start where the
    # problem's do, and the drum angle (not the OCP's rope stretch) is a few hundred rad.
    setup = bind(problem)
    np.testing.assert_allclose(opt.sample("f1")[0], setup.f0[0], atol=1e-6)
    assert opt.sample("beta")[0] == pytest.approx(setup.model.state(setup.x0).beta, rel=1e-9)

    from cranectl.optimal import Optimizer

    optimizer = Optimizer(setup, verbose=False)
    counts.update(bind=0, build=0)
    watched["problem"] = other = paper_problem("optimal.collocation.intervals=30", "crane.m=2600")
    heavier = optimizer.solve(other)
    assert counts == {"bind": 1, "build": 0}  # the other crane is bound, nothing is stated
    # It is the heavier crane that was solved: the rope torque at the drum scales with m.
    ratio = (
        heavier.metrics["peak_elastic_torque_hoist_Nm"]
        / opt.metrics["peak_elastic_torque_hoist_Nm"]
    )
    assert ratio == pytest.approx(2600 / problem.crane.m, rel=0.05)


def test_the_mpc_and_the_open_loop_share_one_statement(paper):
    """The MPC's OCP is built from the open loop's pieces: at the same state, rates and crane
    its dynamics (no wind) and path rows (slack 0) are the open loop's, row for row, with the
    same bounds; only the open loop's peak-torque plateau rows and extra state differ."""
    from cranectl.optimal import build_crane_ocp
    from cranectl.optimal.receding import build_horizon_ocp
    from cranectl.problem.mpc_schema import Mpc

    setup = bind(paper)
    cocp = build_crane_ocp(setup)
    numbers = cocp.numbers(setup)
    grid = build_horizon_ocp(setup, Mpc(intervals=5), 10.0, "ipopt")
    mpc = grid.ocp
    st = cocp.variables.states
    shared = [n for n in st.names if n != "peak_elastic_torque"]
    k = 7
    Y = np.asarray(numbers.guess.x)[:, k]
    Ydot = np.random.default_rng(3).standard_normal(Y.size) * cocp.ocp.x_scale / 10
    w = np.array([0.4, -0.2])
    P_mpc = grid.parameters(setup.p, numbers.X_init, np.zeros(3), np.zeros((4, 6)))
    Y_mpc = np.append(st.take(Y, shared), 1.0)
    Ydot_mpc = np.append(st.take(Ydot, shared), 1.0)
    w_mpc = np.append(w, 0.0)
    F = np.array(cocp.ocp.dynamics(Y, w, numbers.parameters)).ravel()
    F_mpc = np.array(mpc.dynamics(Y_mpc, w_mpc, P_mpc)).ravel()
    np.testing.assert_allclose(F_mpc[: len(shared)], st.take(F, shared), rtol=1e-12, atol=1e-12)
    E = np.array(cocp.ocp.mass(Y, w, numbers.parameters))
    E_mpc = np.array(mpc.mass(Y_mpc, w_mpc, P_mpc))
    idx = st.indices(shared)
    np.testing.assert_allclose(E_mpc[: len(shared), : len(shared)], E[np.ix_(idx, idx)])
    g = np.array(cocp.ocp.path(Y, w, numbers.parameters, Ydot)).ravel()
    g_mpc = np.array(mpc.path(Y_mpc, w_mpc, P_mpc, Ydot_mpc)).ravel()
    names = cocp.row_names["path"]
    keep = [i for i, n in enumerate(names) if "plateau" not in n]
    n = len(keep)
    assert len(g_mpc) == 2 * n  # each row softened from above and from below
    np.testing.assert_allclose(g_mpc[:n], g[keep], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g_mpc[n:], g[keep], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(np.asarray(mpc.path_ub)[:n], np.asarray(cocp.ocp.path_ub)[keep])
    np.testing.assert_array_equal(np.asarray(mpc.path_lb)[n:], np.asarray(cocp.ocp.path_lb)[keep])
    np.testing.assert_array_equal(
        np.asarray(mpc.x_lb)[: len(shared)], np.asarray(cocp.ocp.x_lb)[idx]
    )
