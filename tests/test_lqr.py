"""The LQR baseline: the Riccati solution against hand-checked cases, and the gain on the
crane (stabilising; the same estimator and loop as the MPCs)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import paper_problem

from cranectl.control.lqr import LqrController, dlqr
from cranectl.control.reference import hold_reference
from cranectl.model.reduced import build_reduced_model
from cranectl.problem import bind


def test_scalar_riccati_by_hand():
    """x⁺ = a x + b u, cost Σ q x² + r u²: P solves b² P² − (a² r + b² q − r) P − q r = 0
    (the positive root), K = a b P/(r + b² P)."""
    a, b, q, r = 1.2, 0.5, 2.0, 0.3
    c = a**2 * r + b**2 * q - r
    P = (c + math.sqrt(c**2 + 4 * b**2 * q * r)) / (2 * b**2)
    K, P_num = dlqr(np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]]))
    assert P_num[0, 0] == pytest.approx(P, rel=1e-10)
    assert K[0, 0] == pytest.approx(a * b * P / (r + b**2 * P), rel=1e-10)


def test_riccati_against_scipy_on_a_double_integrator_and_a_random_system():
    scipy_linalg = pytest.importorskip("scipy.linalg")
    T = 0.2
    cases = [(np.array([[1.0, T], [0.0, 1.0]]), np.array([[T**2 / 2], [T]]))]
    rng = np.random.default_rng(0)
    cases.append((rng.standard_normal((6, 6)) * 0.6, rng.standard_normal((6, 2))))
    for A, B in cases:
        n, m = B.shape
        Q, R = np.diag(np.arange(1.0, n + 1)), 0.1 * np.eye(m)
        K, P = dlqr(A, B, Q, R)
        P_ref = scipy_linalg.solve_discrete_are(A, B, Q, R)
        np.testing.assert_allclose(P, P_ref, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(K, np.linalg.solve(R + B.T @ P_ref @ B, B.T @ P_ref @ A),
                                   rtol=1e-8, atol=1e-10)  # fmt: skip


def test_the_crane_gain_stabilises_the_sampled_linearisation():
    """At the steady slewing of the gust scenario: the target computation finds the
    problem's own steady motion (the full model's, to the control model's accuracy), and the
    gain makes the sampled linearisation's closed loop ``A_d − B_d K`` asymptotically stable
    where the open loop is not (the references are integrators of their rates)."""
    from cranectl.control.estimator import Estimate

    problem = paper_problem("initial.state=steady", "mpc.track=hold", "mpc.sample_time=0.2")
    s = bind(problem)
    model = build_reduced_model(problem.model)
    ref = hold_reference(s.model, s.X_init)
    lqr = LqrController(s, model, problem.mpc, ref)
    x0 = bind(problem, model="control").x0
    est = Estimate(x0, s.f0, np.zeros(3), s.p)
    e_bar = lqr.target(ref.values[:2, 0], est)
    e0 = lqr.regulated(est.X)
    assert abs(e_bar[1] - e0[1]) * s.problem.crane.z / s.problem.initial.u0 < 2e-4  # ν_t
    assert abs(e_bar[2] - e0[2]) < 2e-3  # radius [m]
    np.testing.assert_allclose(e_bar[6:], s.f0, rtol=2e-3)
    u = float(model.state(x0).u)
    Ad, Bd = lqr.sampled(e_bar, u, s.p)
    K = lqr.gain(e_bar, u, s.p)
    assert np.max(np.abs(np.linalg.eigvals(Ad))) >= 1.0 - 1e-9
    assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))) < 1.0
