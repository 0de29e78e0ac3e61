"""The derived equations of motion against the paper's printed system (35) and the energies."""

import numpy as np
import pytest
from conftest import model_and_p, paper_problem, state


def _residuals(problem, x, tau):
    """Model accelerations, and the pieces needed to evaluate the printed rows."""
    model, p = model_and_p(problem)
    xdot = np.array(model.f_torque(x, tau, p)).ravel()
    return model, p, xdot[6:]


def _printed_nu(q, c):
    """Eq. (8) and its partial derivatives (22)-(25), as printed."""
    alpha, beta, phi, psi, x, u = q
    root = np.sqrt((x - c.z) ** 2 + c.z * x * (phi - psi) ** 2)
    nu = root / u
    d_phi = c.z * x * (phi - psi) / (u * root)
    d_x = ((x - c.z) + c.z * (phi - psi) ** 2 / 2) / (u * root)
    return nu, d_phi, -d_phi, d_x


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rows_1_and_2_are_the_printed_ones(seed):
    """Rows 1-2 of (35): I1 α̈ = M1 + C1(φ − α) + b1(φ̇ − α̇) and
    I2 β̈ = M2 + C2 r (n u − β r) + b2 r (n u̇ − β̇ r).

    As printed, row 1 reads C1(φ̇ − α) (a typo for C1(φ − α)) and row 2 drops the factor r of
    its damping term (eq. 26 has it: ∂R/∂β̇ = −b2 r (n u̇ − β̇ r)). Otherwise they hold exactly.
    """
    rng = np.random.default_rng(seed)
    problem = paper_problem()
    c = problem.crane
    x = state(
        alpha=0.01 * rng.standard_normal(),
        beta=320 + rng.standard_normal(),
        phi=0.01 * rng.standard_normal(),
        psi=0.01 * rng.standard_normal(),
        x=40.3,
        u=20.1,
        alpha_dot=0.05,
        beta_dot=1.3,
        phi_dot=0.06,
        psi_dot=0.05,
        x_dot=0.01,
        u_dot=0.08,
    )
    tau = np.array([5e4, -1.2e3])
    _, _, qdd = _residuals(problem, x, tau)
    al, be, ph, _, _, u = x[:6]
    ad, bd, phd, _, _, ud = x[6:]
    row1 = tau[0] + c.C1 * (ph - al) + c.b1 * (phd - ad)
    row2 = tau[1] + c.C2 * c.r * (c.n * u - be * c.r) + c.b2 * c.r * (c.n * ud - bd * c.r)
    assert c.I1 * qdd[0] == pytest.approx(row1, rel=1e-10, abs=1e-6)
    assert c.I2 * qdd[1] == pytest.approx(row2, rel=1e-10, abs=1e-6)


def _printed_rows_3_to_5(problem, x, qdd, tau):
    """Rows 3-5 of (35) as printed (C1(φ̇ − α) read as C1(φ − α)), residual LHS − RHS."""
    c = problem.crane
    q, qd = x[:6], x[6:]
    alpha, _, phi, _, xl, u = q
    ad, _, phd, psd, xd, _ = qd
    nu, dphi, dpsi, dx = _printed_nu(q, c)
    # ν̇ as in (30) is the chain rule on (8); the partials of ν̇ w.r.t. velocities are (31)-(34).
    nu_dot = dphi * phd + dpsi * psd + dx * xd + (-nu / u) * qd[5]
    mgu = c.m * c.g * u * np.sin(nu)
    r3 = c.I3 * qdd[2] - (
        -c.M0 - c.C1 * (phi - alpha) - mgu * dphi - c.b1 * (phd - ad) - c.b * nu_dot * dphi
    )
    r4 = c.m * xl**2 * qdd[3] + 2 * c.m * xl * xd * psd - (-mgu * dpsi - c.b * nu_dot * dpsi)
    r5 = c.m * qdd[4] - c.m * xl * psd**2 - (-mgu * dx - c.b * nu_dot * dx)
    return np.array([r3, r4, r5])


def test_rows_3_to_5_agree_to_second_order_in_the_sway():
    """Rows 3-5 of (35) drop the terms of m ẏ² that couple φ̇, ψ̇, ẋ through ẏ = ∂y/∂q · q̇.

    In effect the printed rows take the rope tension as m g. With the load hanging statically
    (ÿ = 0) the dropped terms are of second order in the sway, so the printed rows, evaluated
    with the derived accelerations and the paper's damping form, leave a relative residual
    that falls like ν (absolute like ν²) when the sway is scaled down tenfold. Measured:
    2.6e-5, 6.7e-6, 1.3e-4 at ν ~ 1e-2 and 2.6e-8, 6.7e-8, 1.3e-6 at ν ~ 1e-3. (While the rope
    is slack, as at the paper's t = 0, the tension is not m g and the printed rows are wrong
    to first order.)
    """
    problem = paper_problem("model.sway_damping=paper", "model.sway_regularisation=1e-12")
    c = problem.crane
    scales = []
    for amp in (1e-2, 1e-3):
        # Sway of size `amp` in both components, with matching rates.
        # The rope carries the load statically (n u − β r = m g/(n C2)) and pays out at a
        # constant rate: the printed rows take the rope tension as m g, i.e. ÿ = 0.
        u, ud = 20.0, 0.084
        beta = (c.n * u - c.m * c.g / (c.n * c.C2)) / c.r
        x = state(
            alpha=0.006,
            beta=beta,
            phi=0.0,
            psi=-amp * u / c.z,
            x=c.z + u * amp,
            u=u,
            alpha_dot=0.07,
            beta_dot=c.n * ud / c.r,
            phi_dot=0.07,
            psi_dot=0.07 - 0.3 * amp,
            x_dot=0.5 * amp,
            u_dot=ud,
        )
        _, _, qdd = _residuals(problem, x, np.array([4e4, -1.2e3]))
        res = _printed_rows_3_to_5(problem, x, qdd, None)
        # Scale of each row: the largest single term (inertia, gravity, elastic torque).
        ref = np.array([c.C1 * 0.006, c.m * c.g * 20 * amp * c.z, c.m * c.g * amp])
        scales.append(np.abs(res) / ref)
    ratio = scales[0] / scales[1]  # ν ten times larger
    assert np.all(scales[1] < 3e-6), scales
    # Second-order residual: relative residual grows ~10x when ν grows 10x (relative to first-
    # order terms), i.e. the absolute residual grows ~100x.
    assert np.all(ratio > 50), ratio


def test_row_6_at_zero_sway_is_the_vertical_rope_equation():
    """At ν = 0 the hoist row of (35) is m ü = −C2 n (n u − β r) + m g − b2 n (n u̇ − β̇ r)."""
    problem = paper_problem()
    c = problem.crane
    x = state(beta=319.0, x=c.z, u=20.0, beta_dot=1.3, u_dot=0.07)
    _, _, qdd = _residuals(problem, x, np.zeros(2))
    b, u, bd, ud = x[1], x[5], x[7], x[11]
    rhs = -c.C2 * c.n * (c.n * u - b * c.r) + c.m * c.g - c.b2 * c.n * (c.n * ud - bd * c.r)
    assert c.m * qdd[5] == pytest.approx(rhs, rel=1e-10)


def test_mass_matrix_is_the_hessian_of_the_printed_kinetic_energy():
    """M = ∂²T/∂q̇² with T of eq. (2), and T = ½ q̇ᵀ M q̇ (T is quadratic in q̇)."""
    problem = paper_problem()
    model, p = model_and_p(problem)
    c = problem.crane
    x = state(
        alpha=0.01,
        beta=320,
        phi=0.01,
        psi=0.0,
        x=40.4,
        u=20,
        alpha_dot=0.07,
        beta_dot=1.35,
        phi_dot=0.07,
        psi_dot=0.068,
        x_dot=0.01,
        u_dot=0.08,
    )
    q, qd = x[:6], x[6:]
    M = np.array(model.mass_matrix(q, p))
    # ẏ by finite differences of y = u cos ν along q̇ (independent of the AD in the model).
    y = lambda qq: qq[5] * np.cos(_printed_nu(qq, c)[0])  # noqa: E731
    h = 1e-6
    yd = (y(q + h * qd) - y(q - h * qd)) / (2 * h)
    T_printed = 0.5 * (
        c.I1 * qd[0] ** 2
        + c.I2 * qd[1] ** 2
        + c.I3 * qd[2] ** 2
        + c.m * (qd[4] ** 2 + yd**2 + qd[3] ** 2 * q[4] ** 2)
    )
    assert 0.5 * qd @ M @ qd == pytest.approx(T_printed, rel=1e-8)
    T_model = float(model.energy(x, p)) - float(model.energy(np.concatenate([q, np.zeros(6)]), p))
    assert T_model == pytest.approx(T_printed, rel=1e-8)


def test_equations_are_finite_at_zero_sway():
    """ν = 0 is the initial state: both damping forms give finite accelerations and Jacobians."""
    for form in ("smooth", "paper"):
        problem = paper_problem(f"model.sway_damping={form}")
        model, p = model_and_p(problem)
        x = state(alpha=problem.crane.M0 / problem.crane.C1, beta=320, x=40, u=20)
        jac = model.f_torque.factory("J_xdot", ["x", "tau", "p"], ["jac:xdot:x"])
        assert np.all(np.isfinite(np.array(model.f_torque(x, [0, 0], p))))
        assert np.all(np.isfinite(np.array(jac(x, [0, 0], p))))
