"""The closed loop's plant: wind by virtual work, true parameters, sensors, one sample a step."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import paper_problem

from cranectl.model.wind import generalised_force
from cranectl.problem import bind
from cranectl.problem.mpc_schema import Gust, Sensor, Sensors
from cranectl.simulation import simulate
from cranectl.simulation.plant import Plant, gust_force, plant_problem
from cranectl.simulation.sensing import SENSOR_NAMES, SensorNoise


def test_wind_enters_by_virtual_work(paper):
    """Q = Jᵀ F: a tangential force turns the load about the axis (Q_ψ = x F_t), a radial one
    pushes it out (Q_x = F_r); a column torque enters the column's row only."""
    import casadi as ca

    setup = bind(paper)
    q = np.array([0.01, 300.0, 0.2, 0.19, 40.3, 20.0])  # swung out and lagging
    d = np.array([120.0, 650.0, 900.0])
    qs, ps, ds = ca.SX.sym("q", 6), ca.SX.sym("p", setup.p.size), ca.SX.sym("d", 3)
    Q_of = ca.Function("Q", [qs, ps, ds], [generalised_force(qs, setup.model.params(ps), ds)])
    Q = np.array(Q_of(q, setup.p, d)).ravel()
    np.testing.assert_allclose(Q, [0, 0, 900.0, q[4] * 650.0, 120.0, 0], atol=1e-9)


def test_tangential_force_accelerates_the_load_at_rest(paper):
    """At rest under the boom tip (ν = 0) the load's slew row is decoupled: ψ̈ = F_t/(m x)."""
    setup = bind(paper_problem("initial.state=static"))
    f_d = setup.model.f_disturbed
    x = setup.x0
    a0 = np.array(f_d(x, setup.f0, setup.p, [0, 0, 0])).ravel()
    a1 = np.array(f_d(x, setup.f0, setup.p, [0, 650.0, 0])).ravel()
    m, z = paper.crane.m, x[4]
    assert a1[9] - a0[9] == pytest.approx(650.0 / (m * z), rel=1e-9)


def test_one_cosine_gust():
    g = Gust(peak=650.0, start=5.0, duration=5.0)
    t = np.linspace(0, 15, 15001)
    F = gust_force(g, t)
    assert F[t < 5].max() == 0 and F[t > 10].max() == 0
    assert F.max() == pytest.approx(650.0) and t[np.argmax(F)] == pytest.approx(7.5)
    assert np.trapezoid(F, t) == pytest.approx(650.0 * 5.0 / 2, rel=1e-6)


def test_plant_without_wind_is_the_simulator(paper):
    """Stepping sample by sample reproduces the open-loop simulator's direct-on-line start."""
    setup = bind(paper)
    plant = Plant(setup.model, setup.p, 0.2, 40)
    plant.reset(setup.x0, setup.rated_frequencies)
    for _ in range(25):
        plant.step(np.zeros(2))
    tr, ref = plant.trajectory(), simulate(paper, t_end=5.0)
    for name in ("phi_dot", "nu_t", "M_el1"):
        err = np.max(np.abs(tr[name] - np.interp(tr.t, ref.t, ref[name])))
        assert err <= 1e-5 * np.max(np.abs(ref[name])), name


def test_plant_overrides_only_the_given_keys(paper):
    pb = paper_problem("plant.crane.m=2600", "plant.motors.slew.M_cr=80")
    true = plant_problem(pb)
    assert true.crane.m == 2600 and true.motors.slew.M_cr == 80
    assert true.crane.M0 == pb.crane.M0 and true.motors.hoist == pb.motors.hoist
    assert plant_problem(paper) is paper


def test_sensor_noise_is_seeded_and_delayed():
    sensors = Sensors(column_angle=Sensor(noise=0.0, delay=0.4))
    a, b = SensorNoise(sensors, 0.2, seed=7), SensorNoise(sensors, 0.2, seed=7)
    ys = [np.full(len(SENSOR_NAMES), float(k)) for k in range(5)]
    out_a = [a(y) for y in ys]
    out_b = [b(y) for y in ys]
    np.testing.assert_array_equal(out_a, out_b)
    column = SENSOR_NAMES.index("column_angle")
    assert [o[column] for o in out_a] == [0.0, 0.0, 0.0, 1.0, 2.0]  # two samples late
