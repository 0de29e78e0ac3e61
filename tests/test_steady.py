"""The steady reference the residual sway is measured against, while the rope pays out."""

import numpy as np
import pytest
from conftest import paper_problem

from cranectl.analysis.metrics import sway_deviation
from cranectl.problem import bind
from cranectl.simulation import SupplyProgram, run_program, simulator_for
from cranectl.simulation.programs import linear_ramp


@pytest.fixture(scope="module")
def long_hold():
    """A linear-ramp start-up held for 60 s: every swing has decayed (ζ ≥ 0.18)."""
    setup = bind(paper_problem())
    grid = np.arange(0.0, 80.0 + 1e-9, 0.05)
    ramp = SupplyProgram.from_samples(grid, linear_ramp(setup.problem, setup.f0, grid, 20.0))
    sim = simulator_for(setup, grid, slip_compensation=False)
    return setup, run_program(setup, ramp, grid, simulator=sim)


def test_a_decayed_swing_ends_on_the_steady_reference_with_pay_out_and_coriolis(long_hold):
    setup, tr = long_hold
    st = tr.steady
    # the centrifugal radius grows with the rope: ẋ = (dx/du) u̇, as the simulation shows
    assert st["x_dot"] == pytest.approx(tr["x_dot"][-1], rel=0.01)
    # the Coriolis force 2mΩẋ tilts the rope tangentially by ≈ 2Ωẋ/g
    g = setup.problem.crane.g
    assert st["nu_t"] == pytest.approx(2 * st["phi_dot"] * st["x_dot"] / g, rel=0.05)
    assert st["nu_t"] == pytest.approx(tr["nu_t"][-1], rel=0.1)
    # with ẋ = 0 and ν_t = 0 the decayed swing sat 4e-5 rad off the reference
    assert sway_deviation(tr)[-1] < 5e-6


def test_the_end_rows_aim_at_the_steady_reference_not_at_a_held_radius():
    """The OCP's end rows vanish on the motion the reports measure against (the rope paying
    out, ẋ = (dx/du) u̇, the Coriolis tilt), at and away from the expected rope length; on the
    motion with the radius held (ẋ = 0) they do not: 0.9 mm of radius, the tilt in the lag."""
    from cranectl.model import equilibrium
    from cranectl.optimal.statement import build_crane_ocp, numeric_parameters

    setup = bind(paper_problem())
    cocp = build_crane_ocp(setup)
    P = numeric_parameters(setup, cocp.fields)
    u_e, f_end = float(cocp.fields.get(P, "end_u")), cocp.fields.get(P, "end_f")
    names = cocp.row_names["terminal"]

    def rows(x):
        X = np.concatenate([x, f_end, [7e4]])
        Y = cocp.variables.coords.from_model(X)
        values = np.array(cocp.ocp.terminal(Y, np.zeros(2), P, np.zeros(X.size))).ravel()
        return dict(zip(names, values, strict=True))

    for u in (u_e - 1.0, u_e, u_e + 1.0):
        st, _ = equilibrium.paying_out(setup.model, setup.p, u, f_end)
        assert max(abs(r) for r in rows(st.x).values()) < 2e-3  # mrad, cm, 0.01 m/s, Hz
    held = rows(equilibrium.steady_motion(setup.model, setup.p, u_e, f_end).x)
    assert held["end: load radius x [cm]"] > 0.05  # the spurious damping force's 0.9 mm
    assert held["end: load lag psi - phi [mrad]"] > 5e-3  # the Coriolis tilt left out


def test_a_plant_started_on_its_steady_motion_under_wind_reports_no_sway_about_it():
    """A plant slewing and paying out rope on its own steady motion under a settled 288 N
    tangential wind (``plant.wind.settled``: the model's equilibrium with the wind, the
    rope's lengthening carried in ẋ and ψ̇) stays there: the closed-loop study's sway about
    the plant's steady motion is ~0. About the calm motion with the lean −F_t/(m g) added
    (the metric before) it was not: the wind's torque on the column makes the V/f drive
    slew faster, and the centrifugal radius grows with the speed."""
    from conftest import ROOT

    from cranectl.control.reference import hold_reference
    from cranectl.model import equilibrium
    from cranectl.problem import load_problem
    from cranectl.simulation.plant import plant_problem, steady_wind
    from cranectl.simulation.run import with_steady
    from cranectl.studies.mpc import open_loop, plant_steady
    from cranectl.studies.mpc_outputs import scenario_metrics

    problem = load_problem(
        ROOT / "problems" / "mpc_gust.yaml",
        ["plant.wind.gust_tangential=null", "plant.wind.tangential=288", "mpc.t_end=20",
         "plant.wind.settled=true"],
    )  # fmt: skip
    true = bind(plant_problem(problem))
    d = steady_wind(problem.plant.wind)
    windy, _ = equilibrium.paying_out(true.model, true.p, problem.initial.u0, true.f0, d=d)
    tr = open_loop(problem, lambda t: np.tile(true.f0[:, None], (1, np.size(t))), true=true)
    y0 = true.model.output(np.array(true.model.outputs(windy.x, windy.tau, true.p)).ravel())
    assert tr["nu_t"][0] == pytest.approx(float(y0.nu_t), abs=1e-9)  # it starts leaning
    reference = hold_reference(true.model, true.X_init)
    m = scenario_metrics(problem, plant_steady(tr, problem, true), reference)
    assert m["residual_radial_sway_rad"] < 5e-6
    assert m["residual_tangential_sway_rad"] < 5e-6
    c = true.problem.crane
    assert m["lean_rad"] == pytest.approx(-288 / (c.m * c.g), rel=0.02)
    # Not void: the wind speeds the drive up by ~3 %, so about the calm motion (and
    # −F_t/(m g)) the load that stays on its own steady motion shows > 1 mrad radially.
    calm = with_steady(tr, true)
    assert calm.steady["phi_dot"] < 0.98 * true.model.state(windy.x).phi_dot
    lean_only = tr["nu_r"][tr.t >= 2 * tr.t[-1] / 3] - calm.steady["nu_r"]
    assert np.max(np.abs(lean_only)) > 1e-3


def test_a_settled_wind_needs_a_steady_motion_to_settle_on():
    from conftest import ROOT

    from cranectl.errors import ProblemError
    from cranectl.problem import load_problem
    from cranectl.studies.mpc import check_events

    problem = load_problem(ROOT / "problems" / "mpc_startup.yaml", ["plant.wind.settled=true"])
    with pytest.raises(ProblemError, match=r"plant\.wind\.settled.*initial\.state 'paper'"):
        check_events(problem)
