"""The control model (cranectl.model.reduced) against the full model and its own physics.

Tolerances are stated per case, about 1.5-2x what the reduction costs on this crane
(measured by ``cranectl check`` and the same runs: ramp start-up 0.040 / 0.060 mrad and
0.095 kN·m; braking ramp 0.031 / 0.146 mrad and 0.123 kN·m; ZV-shaped start-up
0.048 / 0.060 mrad and 0.13 kN·m). Sway ranges are 20-40 mrad, elastic torque 30-50 kN·m.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from cranectl.model import drives, equilibrium
from cranectl.model.modes import SwayMode
from cranectl.model.quasistatic import slewing_slip
from cranectl.model.reduced import build_reduced_model, steady_motion
from cranectl.problem import bind, load_problem
from cranectl.simulation import SupplyProgram
from cranectl.simulation.baselines import baseline_strategies
from cranectl.studies.control_check import compare_models, ramp_agreement
from cranectl.transcription.shooting import RK4_REAL_LIMIT

PAPER = "problems/paper_startup.yaml"
BRAKING = "problems/paper_braking.yaml"


@pytest.fixture(scope="module")
def startup():
    return bind(load_problem(PAPER))


@pytest.fixture(scope="module")
def control(startup):
    return build_reduced_model(startup.problem.model)


def test_slewing_balance_is_solved_on_the_stable_branch(startup):
    """Newton from the closed-form start solves 2Kδ/(1+δ²) + Bδ = −A to 1e-8 for |δ| ≤ 0.9."""
    ps = dict(zip(startup.model.parameter_names, startup.p, strict=True))
    d1 = {k: ps[f"{k}1"] for k in drives.DRIVE_PARAMETERS}
    for delta_true in np.linspace(-0.9, 0.9, 13):
        for f1 in (0.0, 20.0, 50.0):
            alpha_dot = (ps["omega_01"] * f1 / ps["f_n1"] - delta_true * ps["domega_cr1"]) / ps[
                "i1"
            ]
            phi_dot = alpha_dot + 0.003
            M1 = float(drives.axis_torque(f1, alpha_dot, d1))
            spring = -M1 - ps["b1"] * (phi_dot - alpha_dot)  # the balance, solved for C1(φ−α)
            delta = float(slewing_slip(ps, f1, spring, phi_dot))
            assert abs(delta - delta_true) < 1e-8


def test_state_maps_are_inverse_on_the_slow_manifold(startup, control):
    x = np.array(control.from_full(startup.x0, startup.p)).ravel()
    xf = np.array(control.to_full(x, startup.f0, startup.p)).ravel()
    back = np.array(control.from_full(xf, startup.p)).ravel()
    np.testing.assert_allclose(back, x, rtol=1e-13, atol=1e-13)
    c = startup.problem.crane
    stretch = c.n * xf[5] - c.r * xf[1]
    assert stretch == pytest.approx(c.m * c.g / (c.n * c.C2), rel=1e-9)  # static stretch
    assert xf[7] * c.r == pytest.approx(c.n * xf[11], rel=1e-12)  # rigid rope: n u̇ = r β̇


def test_protocol_signals_by_name(startup, control):
    """Slip ratios, elastic torques and the (identity) OCP coordinates of the protocol."""
    x = np.array(control.from_full(startup.x0, startup.p)).ravel()
    y = control.output(np.array(control.outputs(x, startup.f0, startup.p)).ravel())
    slip = np.array(control.slip_ratios(x, startup.f0, startup.p)).ravel()
    np.testing.assert_array_equal(slip, [y.slip1, y.slip2])
    M_el = np.array(control.elastic_torques(x, startup.p)).ravel()
    np.testing.assert_allclose(M_el, [y.M_el1, y.M_el2], rtol=1e-14)
    coords = control.coordinates(startup.p)
    np.testing.assert_array_equal(coords.to_model(x), x)
    assert coords.scale(x)[control.index("x")] == pytest.approx(x[control.index("x")])


def test_rows_are_the_full_models_mass_matrix_form(startup, control):
    """E ẋ = F of the control model is the full model's rows (φ, ψ, x), wind included."""
    rng = np.random.default_rng(3)
    x = np.array(control.from_full(startup.x0, startup.p)).ravel()
    x += rng.normal(scale=[0.01, 0.01, 0.02, 0.5, 0.5, 0.02, 0.02, 0.05])
    f_s, d = np.array([30.0, 20.0]), np.array([300.0, -500.0, 1e3])
    xf = np.array(control.to_full(x, f_s, startup.p)).ravel()
    M, rhs = (np.array(v) for v in startup.model.mass_rhs_disturbed(xf, f_s, startup.p, d))
    E, F = (np.array(v) for v in control.mass_rhs_disturbed(x, f_s, startup.p, d))
    rows = [2, 3, 4]
    np.testing.assert_allclose(E[5:, 5:], M[np.ix_(rows, rows)], rtol=1e-12)
    np.testing.assert_allclose(F[5:, 0], rhs[rows, 0], rtol=1e-10, atol=1e-6)
    xdot = np.array(control.f_disturbed(x, f_s, startup.p, d)).ravel()
    np.testing.assert_allclose(xdot[5:], np.linalg.solve(E[5:, 5:], F[5:, 0]), rtol=1e-10)


def test_steady_motion_equals_the_full_models(startup, control):
    full = equilibrium.steady_motion(startup.model, startup.p, 20.0, [50.0, 50.0])
    x, lowering = steady_motion(control, startup.p, 20.0, [50.0, 50.0])
    xf = np.array(control.to_full(x, [50.0, 50.0], startup.p)).ravel()
    for name in ("alpha", "psi", "x", "alpha_dot", "phi_dot", "psi_dot"):
        k = startup.model.index(name)
        assert xf[k] == pytest.approx(full.x[k], rel=1e-9, abs=1e-12), name
    # The full rope stretches by m g cos-terms of the centrifugal sway (ν ≈ 0.02):
    # the lowering speed differs at the 1e-6 level.
    assert lowering == pytest.approx(full.lowering_speed, rel=1e-5)


@pytest.mark.parametrize(
    ("path", "key", "tol_nu_r", "tol_nu_t", "tol_M"),
    [
        (PAPER, "ramp", 0.08e-3, 0.1e-3, 0.2e3),
        (PAPER, "zv", 0.08e-3, 0.1e-3, 0.25e3),
        (BRAKING, "ramp", 0.06e-3, 0.25e-3, 0.25e3),
    ],
)
def test_agrees_with_the_full_model(path, key, tol_nu_r, tol_nu_t, tol_M):
    """Start-up, braking (linear ramps) and a ZV-shaped start-up, both models by IDAS."""
    setup = bind(load_problem(path))
    T = setup.problem.optimal.final_time
    grid = np.linspace(0.0, T + 10.0, int(round((T + 10.0) / 0.02)) + 1)
    w = float(np.sqrt(setup.problem.crane.g / 20.5))  # the pendulum at 20.5 m, undamped
    mode = SwayMode(20.5, float("nan"), w, 0.0, 1.0, w)
    program = baseline_strategies(setup, grid, T, mode)[key].program
    agreement = compare_models(setup, program, grid, key)
    assert agreement.deviation["nu_r"] < tol_nu_r
    assert agreement.deviation["nu_t"] < tol_nu_t
    assert agreement.deviation["M_el1"] < tol_M
    assert agreement.span["nu_t"] > 0.015  # the comparison is of a real swing
    assert agreement.largest_eigenvalue * 0.2 < RK4_REAL_LIMIT


def test_rk4_with_0_2_s_steps_follows_idas(startup, control):
    """Largest |λ| ≈ 1.3 1/s: one RK4 step per 0.2 s is stable and accurate."""
    agreement = ramp_agreement(startup.problem, dt=0.2)
    assert agreement.largest_eigenvalue < 3.0
    T = startup.problem.optimal.final_time
    grid = np.linspace(0.0, T, 101)
    from cranectl.simulation import Simulator
    from cranectl.simulation.programs import linear_ramp

    f = linear_ramp(startup.problem, startup.f0, grid, T)
    program = SupplyProgram.from_samples(grid, f)
    x0 = bind(startup.problem, model="control").x0
    reference = Simulator(control, grid, "idas", 1e-8, 1e-10).run(x0, startup.p, program)
    X, w = ca.SX.sym("X", control.nx + 2), ca.SX.sym("w", 2)
    rhs = ca.Function("rhs", [X, w], [ca.vertcat(control.f(X[:8], X[8:], startup.p), w)])
    h = grid[1] - grid[0]
    x = np.concatenate([x0, program.f0])
    nu_r = [0.0]
    sway = ca.Function("s", [X], [control.sway(X[:8], X[8:], startup.p)[0]])
    for k in range(grid.size - 1):
        r = program.rate[:, k]
        k1 = np.array(rhs(x, r)).ravel()
        k2 = np.array(rhs(x + h / 2 * k1, r)).ravel()
        k3 = np.array(rhs(x + h / 2 * k2, r)).ravel()
        k4 = np.array(rhs(x + h * k3, r)).ravel()
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        nu_r.append(float(sway(x)))
    assert np.max(np.abs(np.array(nu_r) - reference["nu_r"])) < 2e-6  # rad


def test_energy_balance_with_drives(startup, control):
    """Hoist at rest, slewing ramp: d(T + P)/dt = M₁α̇ − M₀φ̇ − 2R, exactly."""
    p = startup.p
    ps = dict(zip(startup.model.parameter_names, p, strict=True))
    d2 = {k: ps[f"{k}2"] for k in drives.DRIVE_PARAMETERS}
    f_hold = float(drives.supply_frequency(-ps["m"] * ps["g"] * ps["r"] / ps["n"], 0.0, d2))
    X, w = ca.SX.sym("X", control.nx + 2), ca.SX.sym("w", 2)
    x, f_s = X[:8], X[8:]
    balance = control.input_power(x, f_s, p) - 2 * control.rayleigh(x, f_s, p)
    dae = {"x": X, "u": w, "ode": ca.vertcat(control.f(x, f_s, p), w), "quad": balance}
    grid = [2.0 * k for k in range(1, 8)]
    sim = ca.integrator("e", "idas", dae, 0.0, grid, {"abstol": 1e-11, "reltol": 1e-11})
    x0 = np.array(control.from_full(startup.x0, p)).ravel()
    X0 = np.concatenate([x0, [startup.f0[0], f_hold]])
    out = sim(x0=X0, u=[3.2, 0.0])
    assert abs(float(control.f(x0, X0[8:], p)[4])) < 1e-12  # the hoist holds the load
    E = np.array([float(control.energy(xk[:8], p)) for xk in np.array(out["xf"]).T])
    E0 = float(control.energy(x0, p))
    work = np.array(out["qf"]).ravel()
    scale = np.max(np.abs(work))
    assert scale > 1e4  # J: the drive does real work
    np.testing.assert_allclose(E - E0, work, atol=1e-7 * scale)


def test_the_quasi_static_slips_have_a_bounded_slope_up_to_breakdown_and_beyond():
    """The exact stable-branch inverse's slope grows without bound at breakdown; the model's
    slips are exact up to ``DELTA_S`` and continue as their tangent past it, so their slope
    stays below 1/g'(δ_s) everywhere (up to 3x past breakdown) and is continuous there."""
    from conftest import paper_problem

    from cranectl.model import quasistatic as qs

    s = bind(paper_problem())
    ps = dict(zip(s.model.parameter_names, s.p, strict=True))
    K = ps["i1"] * ps["eta1"] * ps["M_cr1"]
    B = ps["b1"] * ps["domega_cr1"] / ps["i1"]
    spring = ca.SX.sym("spring")
    f1 = 50.0
    sync = ps["omega_01"] * f1 / ps["f_n1"] / ps["i1"]
    delta = qs.slewing_slip(ps, f1, spring, sync)  # column at synchronous speed: A = spring
    fun = ca.Function("d", [spring], [delta, ca.jacobian(delta, spring)])
    a_s = 2 * K * qs.DELTA_S / (1 + qs.DELTA_S**2) + B * qs.DELTA_S
    bound = 1 / (K * 2 * (1 - qs.DELTA_S**2) / (1 + qs.DELTA_S**2) ** 2 + B)
    for a in np.linspace(-3 * (K + B), 3 * (K + B), 601):
        d, slope = (float(v) for v in fun(-a))
        assert np.isfinite(d) and abs(slope) <= bound * (1 + 1e-9)
        if abs(a) <= a_s:  # exact: the balance holds
            assert abs(2 * K * d / (1 + d**2) + B * d - a) < 1e-6 * K
    left, right = (float(fun(-a)[1]) for a in (a_s * (1 - 1e-7), a_s * (1 + 1e-7)))
    assert left == pytest.approx(right, rel=1e-4)
    mu = ca.SX.sym("mu")
    hoist = qs.hoist_slip({"i2": 1.0, "eta2": 1.0, "M_cr2": 1.0}, mu)
    h = ca.Function("h", [mu], [ca.jacobian(hoist, mu)])
    slope_s = (1 + qs.DELTA_S**2) ** 2 / (2 * (1 - qs.DELTA_S**2))
    assert all(0 < float(h(m)) <= slope_s * (1 + 1e-9) for m in np.linspace(-2, 2, 201))
