"""The EKF on its own: covariance consistency (NEES), convergence from a wrong state, and the
load mass learnt on a plant whose load differs from the model's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import paper_problem
from scipy.stats import chi2

from cranectl.control.estimator import Ekf, expm, initial_std
from cranectl.model.reduced import build_reduced_model
from cranectl.problem import bind
from cranectl.problem.mpc_schema import Estimator, Sensors
from cranectl.simulation.plant import Plant
from cranectl.simulation.sensing import SensorNoise, measurement_function

TS = 0.2


def _run(problem, K, estimator, x0_estimate, disturbance, seed=0):
    """The EKF on the controller's own model as the plant; returns NEES and estimates."""
    s = bind(problem)
    plant = Plant(s.model, s.p, TS, 4, disturbance, "cvodes", 1e-8, 1e-10)
    plant.reset(s.x0, s.f0)
    ekf = Ekf(s.model, s.model, s.p, TS, Sensors(), estimator, s.x0)
    u0, z = problem.initial.u0, problem.crane.z
    est = ekf.initial(x0_estimate(s), np.zeros(3), initial_std(ekf, estimator, u0, z))
    noise, h = SensorNoise(Sensors(), TS, seed), measurement_function(s.model)
    nees, errors = [], []
    for k in range(K):
        X = plant.state
        y = noise(np.array(h(X[:12], X[12:], s.p)).ravel())
        est = ekf.update(est, y, X[12:])
        d_true = disturbance(np.array([k * TS + 1e-9]))[:, 0]
        nees.append(ekf.nees(est, X[:12], d_true))
        errors.append(np.abs(ekf.estimate(est, X[12:]).x - X[:12]))
        est = ekf.predict(est, X[12:], np.zeros(2))
        plant.step(np.zeros(2))
    return np.array(nees), np.array(errors)


def test_expm_matches_the_series():
    A = np.array([[0.0, 1.0], [-4.0, -0.2]]) * 3
    series = sum(np.linalg.matrix_power(A, k) / math.factorial(k) for k in range(60))
    np.testing.assert_allclose(expm(A), series, rtol=1e-10)


@pytest.mark.slow
def test_nees_within_chi2_bounds_on_a_long_run():
    """Truth: the filter's own model, the disturbances random walks of the filter's
    intensities, the sensors' noise. Over 60 s of steady slewing, NEES decimated every 2 s
    (beyond the errors' correlation time) averages within its two-sided 99 % χ² bounds."""
    problem = paper_problem("initial.state=steady")
    est = Estimator(acceleration=0.0, column_torque=1000.0, mass=False)
    K, rng = 300, np.random.default_rng(1)
    q = np.array([est.wind_force, est.wind_force, est.column_torque])
    steps = rng.standard_normal((K, 3)) * q * np.sqrt(TS)
    D = np.cumsum(np.vstack([np.zeros((1, 3)), steps]), axis=0).T

    def dist(t):
        return D[:, np.minimum((np.asarray(t) / TS).astype(int), K)]

    nees, _ = _run(problem, K, est, lambda s: s.x0, dist)
    sample = nees[25::10]
    n_z = bind(problem).model.nx + 3  # the state and the disturbance
    lo, hi = chi2.ppf([0.005, 0.995], n_z * sample.size) / sample.size
    assert lo <= sample.mean() <= hi, (sample.mean(), lo, hi)


def test_converges_from_a_wrong_initial_state():
    """Started 0.01 rad of sway and 0.02 rad/s of slewing off, the estimate of the sway
    angles comes within 3e-4 rad, the column speed within 1e-3 rad/s, in 10 s."""
    problem = paper_problem("initial.state=steady")

    def wrong(s):
        x = s.x0.copy()
        x[3] += 0.01 * x[5] / x[4]  # psi: 0.01 rad of tangential sway
        x[4] += 0.01 * x[5]  # radial sway 0.01 rad
        x[8] += 0.02
        return x

    _, errors = _run(problem, 50, Estimator(), wrong, lambda t: np.zeros((3, np.size(t))))
    u, z = problem.initial.u0, problem.crane.z
    assert np.max(errors[-5:, 3]) * z / u < 3e-4
    assert np.max(errors[-5:, 4]) / u < 3e-4
    assert np.max(errors[-5:, 8]) < 1e-3


def test_the_load_mass_is_learnt_on_a_heavier_plant():
    """The control model's filter, told the load is 2000 kg, on the full model's plant
    with 2600 kg in steady slewing (the measured drive torques and sway): the mass estimate
    leaves its nominal value and ends within 3 % of the truth, inside its own 3σ."""
    problem = paper_problem("initial.state=steady")
    s = bind(problem)
    heavy = bind(paper_problem("initial.state=steady", "crane.m=2600"))
    plant = Plant(heavy.model, heavy.p, TS, 4, lambda t: np.zeros((3, np.size(t))),
                  "cvodes", 1e-8, 1e-10)  # fmt: skip
    plant.reset(heavy.x0, heavy.f0)
    model, settings = build_reduced_model(problem.model), Estimator()
    x0 = bind(problem, model="control").x0
    ekf = Ekf(model, s.model, s.p, TS, Sensors(), settings, x0)
    u0, z = problem.initial.u0, problem.crane.z
    est = ekf.initial(x0, np.zeros(3), initial_std(ekf, settings, u0, z))
    noise, h = SensorNoise(Sensors(), TS, 0), measurement_function(s.model)
    masses = []
    for _ in range(100):
        X = plant.state
        est = ekf.update(est, noise(np.array(h(X[:12], X[12:], heavy.p)).ravel()), X[12:])
        masses.append(float(ekf.estimate(est, X[12:]).p[model.parameter_names.index("m")]))
        est = ekf.predict(est, X[12:], np.zeros(2))
        plant.step(np.zeros(2))
    sigma = ekf.std(est)[ekf.names.index("m")]
    late = np.array(masses[-25:])
    assert np.max(np.abs(late - 2600.0)) < 0.03 * 2600.0
    assert abs(masses[-1] - 2600.0) < 3 * sigma
