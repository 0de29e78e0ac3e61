"""The sway mode the shapers are designed on: identified on the linearised crane, it must be
the mode a free swing of the simulated crane shows (period and decay)."""

import math

import numpy as np
import pytest
from conftest import paper_problem

from cranectl.model import equilibrium
from cranectl.model.modes import load_modes, sway_mode
from cranectl.problem import bind
from cranectl.simulation import SupplyProgram, run_program, simulator_for
from cranectl.simulation.baselines import design_mode

U, F = 20.2, np.array([27.34, 25.0])  # the paper's mid-manoeuvre design state


@pytest.fixture(scope="module")
def setup():
    return bind(paper_problem())


def _free_swing(setup, mode, eps=2e-3, t_end=20.0):
    """ν_t of the crane released from the steady motion displaced along the mode shape,
    minus the undisplaced run: the linear free response of that mode alone."""
    grid = np.arange(0.0, t_end + 1e-9, 0.01)
    x_s = equilibrium.steady_motion(setup.model, setup.p, U, F).x
    program = SupplyProgram.constant(F, len(grid) - 1)
    sim = simulator_for(setup, grid, slip_compensation=False)
    shape = mode.shape / np.max(np.abs(mode.shape[:6]))
    runs = [
        run_program(setup, program, grid, x0=x, simulator=sim)
        for x in (x_s, x_s + eps * shape.real)
    ]
    return grid, runs[1]["nu_t"] - runs[0]["nu_t"]


def test_identified_mode_is_the_decay_of_a_simulated_free_swing(setup):
    mode = sway_mode(setup.model, setup.p, U, F)
    t, nu = _free_swing(setup, mode)
    k = (
        np.nonzero((np.abs(nu[1:-1]) > np.abs(nu[:-2])) & (np.abs(nu[1:-1]) >= np.abs(nu[2:])))[0]
        + 1
    )
    k = k[np.abs(nu[k]) > 1e-3 * np.max(np.abs(nu))][:3]  # the first extrema, above noise
    assert len(k) >= 2
    w_d = math.pi / (t[k[1]] - t[k[0]])  # extrema of e^{−σt} cos(ω_d t + θ) are π/ω_d apart
    sigma = math.log(abs(nu[k[0]] / nu[k[1]])) * w_d / math.pi
    assert w_d == pytest.approx(mode.damped_frequency, rel=0.03)
    assert sigma / math.hypot(sigma, w_d) == pytest.approx(mode.damping_ratio, rel=0.05)


def test_radial_mode_has_the_rope_damping_and_the_drive_damps_the_tangential_one(setup):
    c = setup.problem.crane
    zeta_rope = c.b / (2 * c.m * U * math.sqrt(c.g * U))  # the pendulum alone, ≈ 0.18
    modes = load_modes(setup.model, setup.p, U, F)
    radial, tangential = min(modes, key=lambda m: m.tangential_share), modes[0]
    assert radial.damping_ratio == pytest.approx(zeta_rope, rel=0.06)
    assert radial.frequency == pytest.approx(math.sqrt(c.g / U), rel=0.03)
    # the V/f drive's Kloss slope ties the column to the load: the tangential swing decays
    # much faster than the rope alone would make it
    assert tangential.tangential_share > 0.7 and tangential.damping_ratio > 2 * zeta_rope


def test_the_design_state_is_the_linear_ramps_mid_manoeuvre(setup):
    grid = np.arange(0.0, 20.0 + 1e-9, 0.05)
    mode = design_mode(setup, grid, 20.0)
    assert mode.rope_length == pytest.approx(20.22, abs=0.02)
    assert mode.slew_speed == pytest.approx(0.035, rel=0.01)  # half the rated speed


def _speed_setup():
    import dataclasses

    problem = paper_problem()
    slew = dataclasses.replace(problem.motors.slew, control="speed")
    return bind(problem.replace(motors=dataclasses.replace(problem.motors, slew=slew)))


def _decay(t, nu):
    """``(ω_d, ζ)`` from the first extrema of a free swing ``e^{−σt} cos(ω_d t + θ)``."""
    k = np.nonzero((np.abs(nu[1:-1]) > np.abs(nu[:-2])) & (np.abs(nu[1:-1]) >= np.abs(nu[2:])))[0]
    k = (k + 1)[np.abs(nu[k + 1]) > 1e-3 * np.max(np.abs(nu))][:4]
    w_d = math.pi * (len(k) - 1) / (t[k[-1]] - t[k[0]])
    sigma = math.log(abs(nu[k[0]] / nu[k[-1]])) * w_d / (math.pi * (len(k) - 1))
    return w_d, sigma / math.hypot(sigma, w_d)


@pytest.mark.parametrize(
    ("drive", "zeta_notes"), [("vf", 0.479), ("vf+slip_compensation", 0.193), ("speed", 0.121)]
)
def test_each_drives_mode_is_the_decay_of_its_own_free_swing(setup, drive, zeta_notes):
    """On each drive the mode identified on the linearised crane (with the compensation's
    filters, or the speed loop's states) is what the simulated crane does when its load is
    released along the mode shape from the steady motion; the damping is the drive's
    (independently measured: ζ 0.479 V/f, 0.193 compensated, 0.121 with the motor speed held,
    the independent model's sway-mode table)."""
    s = _speed_setup() if drive == "speed" else setup
    motors = (s.problem.motors.slew, s.problem.motors.hoist)
    compensated = drive == "vf+slip_compensation"
    comp = tuple(m.compensation(1.0) for m in motors) if compensated else (None, None)
    mode = sway_mode(s.model, s.p, U, F, comp)
    grid = np.arange(0.0, 25.0 + 1e-9, 0.01)
    x_s = equilibrium.steady_motion(s.model, s.p, U, F).x
    tau = np.array(s.model.drive_torques(x_s, F, s.p)).ravel()
    df_s = np.array(
        [
            0.0 if c is None else c.rate(0.0, t) * c.time_constant
            for c, t in zip(comp, tau, strict=True)
        ]
    )
    program = SupplyProgram.constant(F - df_s, len(grid) - 1)
    sim = simulator_for(s, grid, slip_compensation=compensated)
    shape = mode.shape.real / np.max(np.abs(mode.shape[:6]))
    n = s.model.nx
    tail = shape[n:] if shape.size > n else np.zeros(2)  # the compensation filters, if any
    runs = [sim.run(x_s + e * shape[:n], s.p, program, df_s + e * tail) for e in (0.0, 2e-3)]
    w_d, zeta = _decay(grid, runs[1]["nu_t"] - runs[0]["nu_t"])
    assert w_d == pytest.approx(mode.damped_frequency, rel=0.03)
    assert zeta == pytest.approx(mode.damping_ratio, rel=0.08)
    assert mode.damping_ratio == pytest.approx(zeta_notes, abs=0.03)
