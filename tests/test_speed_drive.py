"""The speed-controlled (vector) drive: its loop against its linear design, its steady state on
the crane, and the energy the loop's torque puts in."""

import math

import casadi as ca
import numpy as np
import pytest
from conftest import paper_problem

from cranectl.model import drives, equilibrium
from cranectl.problem import bind
from cranectl.problem.parameters import motor_parameters
from cranectl.simulation import SupplyProgram, run_program, simulator_for
from cranectl.simulation.programs import linear_ramp


@pytest.fixture(scope="module")
def speed():
    return bind(paper_problem().replace(motors=_speed_motors(paper_problem())))


def _speed_motors(problem, **changes):
    import dataclasses

    slew = dataclasses.replace(problem.motors.slew, control="speed", **changes)
    return dataclasses.replace(problem.motors, slew=slew)


def _drive_alone(d, inertia):
    """``(A, B, C)`` of the loop on the drive inertia alone, ``I ω̇ = i η M_c``, linearised
    at rest; state ``(ω, ξ, M_c)``, input the speed reference [Hz], output the motor speed."""
    x, f = ca.SX.sym("x", 3), ca.SX.sym("f")
    xi_dot, M_c_dot, _ = drives.speed_loop_rates(f, x[0], x[1], x[2], inertia, d)
    rhs = ca.vertcat(d["i"] * d["eta"] * x[2] / inertia, xi_dot, M_c_dot)
    A = np.array(ca.Function("A", [x, f], [ca.jacobian(rhs, x)])(np.zeros(3), 0.0))
    B = np.array(ca.Function("B", [x, f], [ca.jacobian(rhs, f)])(np.zeros(3), 0.0))
    C = np.array([[d["i"], 0.0, 0.0]]) * d["f_n"] / d["omega_0"]  # motor speed in the ref's Hz
    return A, B, C


def _step_and_bandwidth(A, B, C, t_end=1.0):
    """Peak of the unit step response and the −3 dB frequency of ``C (sI − A)⁻¹ B``."""
    from scipy.linalg import expm

    dt = 1e-4
    n = A.shape[0]
    M = expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * dt)
    Phi, Gam = M[:n, :n], M[:n, n:]
    x, peak = np.zeros((n, 1)), 0.0
    for _ in range(int(t_end / dt)):
        x = Phi @ x + Gam
        peak = max(peak, float((C @ x)[0, 0]))
    w = np.logspace(-1, 4, 4000)
    gain = np.array([abs((C @ np.linalg.solve(1j * wk * np.eye(n) - A, B))[0, 0]) for wk in w])
    return peak, float(w[np.argmax(gain < 1 / math.sqrt(2))])


def _design(omega_c, zeta):
    """The design (I s² + i²η K_p s + i²η K_i): peak and −3 dB frequency of
    ``(2ζω s + ω²)/(s² + 2ζω s + ω²)``."""
    A = np.array([[0.0, 1.0], [-(omega_c**2), -2 * zeta * omega_c]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[omega_c**2, 2 * zeta * omega_c]])
    return _step_and_bandwidth(A, B, C)


@pytest.mark.parametrize("zeta", [0.7, 1.0])
def test_the_speed_loop_on_the_drive_inertia_is_its_linear_design(zeta):
    motor = paper_problem().motors.slew
    inertia = paper_problem().crane.I1
    d = {**motor_parameters(motor), "zeta_c": zeta, "tau_c": 1e-5}
    peak, bandwidth = _step_and_bandwidth(*_drive_alone(d, inertia))
    peak_design, bandwidth_design = _design(d["omega_c"], zeta)
    assert peak == pytest.approx(peak_design, abs=2e-3)
    assert bandwidth == pytest.approx(bandwidth_design, rel=0.01)
    # the design rule: the −3 dB frequency is ω_c √(1 + 2ζ² + √((1 + 2ζ²)² + 1))
    a = 1 + 2 * zeta**2
    assert bandwidth_design == pytest.approx(d["omega_c"] * math.sqrt(a + math.sqrt(a * a + 1)),
                                             rel=0.01)  # fmt: skip
    # the default current loop (2 ms) is a lag the design may ignore: a few % more overshoot
    d_lag = {**d, "tau_c": motor.current_lag}
    peak_lag, bandwidth_lag = _step_and_bandwidth(*_drive_alone(d_lag, inertia))
    assert peak_design <= peak_lag <= peak_design + 0.05
    assert bandwidth_lag == pytest.approx(bandwidth_design, rel=0.2)


def test_on_the_crane_the_loop_keeps_its_bandwidth(speed):
    """Linearised at the steady motion, reference f₁ to motor speed: the spring to the column
    and the load hardly move the loop's −3 dB frequency (ω_c is 4x the elastic mode)."""
    model, p = speed.model, speed.p
    st = equilibrium.steady_motion(model, p, 20.2, [27.34, 25.0])
    x, f = ca.SX.sym("x", model.nx), ca.SX.sym("f", 2)
    xdot = model.f(x, f, p)
    A = np.array(ca.Function("A", [x, f], [ca.jacobian(xdot, x)])(st.x, [27.34, 25.0]))
    B = np.array(ca.Function("B", [x, f], [ca.jacobian(xdot, f)])(st.x, [27.34, 25.0]))[:, :1]
    d = motor_parameters(speed.problem.motors.slew)
    C = np.zeros((1, model.nx))
    C[0, model.index("alpha_dot")] = d["i"] * d["f_n"] / d["omega_0"]
    # the fast hoist modes stay; only the −3 dB point of the slewing loop is read
    _, bandwidth = _step_and_bandwidth(A, B, C, t_end=1e-3)
    _, bandwidth_design = _design(d["omega_c"], d["zeta_c"])
    assert bandwidth == pytest.approx(bandwidth_design, rel=0.25)


def test_the_steady_motion_runs_the_motor_at_its_reference(speed):
    model, p = speed.model, speed.p
    st = equilibrium.steady_motion(model, p, 20.0, [50.0, 50.0])
    d = motor_parameters(speed.problem.motors.slew)
    assert st.slew_speed == pytest.approx(d["omega_0"] / d["i"], rel=1e-9)  # no slip left
    s = model.state(st.x)
    assert s.M_c1 * d["i"] * d["eta"] == pytest.approx(speed.problem.crane.M0, rel=1e-9)
    assert s.xi1 == pytest.approx(s.M_c1, rel=1e-12)  # zero error: the integrator holds it
    assert np.max(np.abs(np.array(model.f(st.x, [50.0, 50.0], p)).ravel()[6:])) < 1e-6
    # and the simulated crane stays there (the rope pays out, the load's radius creeps: the
    # column's speed moves by parts per 1e4, the loop holds the motor's)
    grid = np.arange(0.0, 10.0 + 1e-9, 0.05)
    tr = run_program(speed, SupplyProgram.constant([50.0, 50.0], len(grid) - 1), grid, x0=st.x)
    assert np.max(np.abs(tr["phi_dot"] / st.slew_speed - 1)) < 1e-4
    assert np.max(np.abs(tr["alpha_dot"] / st.slew_speed - 1)) < 1e-5
    assert np.max(np.abs(tr["M1"] / speed.problem.crane.M0 - 1)) < 5e-3


def test_the_loops_torque_is_limited_and_does_not_wind_up(speed):
    """Direct-on-line to a speed reference: the torque stays below its limit and the speed
    overshoots by no more than the linear design's step would (back-calculation)."""
    motor = speed.problem.motors.slew
    grid = np.arange(0.0, 40.0 + 1e-9, 0.02)
    refs = np.vstack([np.full(len(grid), 50.0), np.full(len(grid), 50.0)])
    tr = run_program(speed, SupplyProgram.from_samples(grid, refs), grid)
    limit = motor.i * motor.eta * motor.torque_limit * motor.M_n
    assert np.max(np.abs(tr["M1"])) <= limit * (1 + 1e-6)  # to the integrator's tolerance
    assert np.max(tr["M1"]) > 0.95 * limit  # the start-up is torque-limited
    top = motor.omega_0 / motor.i
    assert np.max(tr["alpha_dot"]) < 1.1 * top
    assert tr["alpha_dot"][-1] == pytest.approx(top, rel=1e-3)
    # a step a V/f converter cannot give (4.5x the critical slip) is one a speed loop can: its
    # torque limit keeps the motor on the stable side of its Kloss curve
    from cranectl.analysis.commandability import commandability

    slip = commandability(tr, speed.problem)["max_slip_ratio_slew"]
    mu = motor.torque_limit * motor.M_n / motor.M_cr
    assert slip == pytest.approx(mu / (1 + math.sqrt(1 - mu**2)), rel=1e-3)


def test_energy_balance_with_the_loop(speed):
    """E(T) − E(0) = ∫ (P_in − 2R) dt along a start-up: the loop's torque does the work."""
    model, p = speed.model, speed.p
    grid = np.arange(0.0, 20.0 + 1e-9, 0.005)
    lin = linear_ramp(speed.problem, speed.f0, grid, 15.0)
    sim = simulator_for(speed, grid, slip_compensation=False)
    tr = run_program(speed, SupplyProgram.from_samples(grid, lin), grid, simulator=sim)
    X = np.vstack([tr[n] for n in model.state_names])
    tau = np.vstack([tr["M1"], tr["M2"]])
    n = len(grid)
    power = np.array(model.input_power.map(n)(X, tau, p)).ravel()
    R = np.array(model.rayleigh.map(n)(X, p)).ravel()
    E = np.array(model.energy.map(n)(X, p)).ravel()
    net = power - 2 * R
    work = np.concatenate([[0.0], np.cumsum(0.5 * (net[1:] + net[:-1]) * np.diff(grid))])
    scale = np.trapezoid(np.abs(power), grid)
    assert np.max(np.abs((E - E[0]) - work)) < 1e-4 * scale
    assert tr["P1"][-1] > 0  # the slewing loop drives the crane


def test_a_speed_loops_commands_are_speed_references_in_rpm():
    from cranectl.simulation.trajectory import breakpoint_csv

    text = breakpoint_csv(np.array([0.0, 1.0]), np.array([[0.0, 50.0], [0.0, 50.0]]),
                          ((50.0, 104.67), (50.0, 157.0)), (True, False))  # fmt: skip
    head, _, last = text.strip().splitlines()
    assert head.split(",")[3:5] == ["n1_ref [rpm]", "n2_sync [rpm]"]
    assert float(last.split(",")[3]) == pytest.approx(104.67 * 60 / (2 * math.pi), abs=1e-4)


@pytest.mark.slow
def test_the_optimal_startup_on_a_speed_drive_ends_calm(speed):
    """The crane OCP with the speed loop's states (their rates explicit beside M q̈ = rhs):
    its commands, re-simulated on the full model with the loop, end on the steady motion."""
    from cranectl.optimal import Optimizer

    problem = speed.problem.replace(
        optimal=dataclasses_replace(speed.problem.optimal, intervals=40)
    )
    result = Optimizer(bind(problem)).solve()
    assert result.solution.success
    assert result.metrics["residual_sway_rad"] < 1e-4
    tr = result.trajectory
    d = motor_parameters(problem.motors.slew)
    assert tr["alpha_dot"][-1] == pytest.approx(d["omega_0"] / d["i"], rel=1e-4)
    assert tr["xi1"][-1] == pytest.approx(tr["M_c1"][-1], rel=1e-3)  # the loop at rest


def dataclasses_replace(opt, intervals):
    import dataclasses

    return dataclasses.replace(
        opt, collocation=dataclasses.replace(opt.collocation, intervals=intervals)
    )


def test_the_closed_loops_plant_takes_a_speed_drive(speed):
    """The MPC's plant advances the crane with its speed loop as the simulator does."""
    from cranectl.simulation.plant import Plant

    plant = Plant(speed.model, speed.p, 0.1, substeps=5)
    plant.reset(speed.x0, speed.f0)
    for _ in range(20):
        plant.step(np.array([2.5, 2.5]))
    grid = np.arange(0.0, 2.0 + 1e-9, 0.02)
    program = SupplyProgram(speed.f0, np.full((2, len(grid) - 1), 2.5))
    tr = run_program(speed, program, grid)
    mine = plant.trajectory()
    for name in ("phi_dot", "M_c1", "xi1", "nu_t"):
        assert mine[name][-1] == pytest.approx(tr[name][-1], rel=1e-5, abs=1e-9), name
