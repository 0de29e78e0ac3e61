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
