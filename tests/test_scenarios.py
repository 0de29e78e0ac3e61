"""Scenario stacking: shared controls over several models equal the hand-stacked OCP."""

import casadi as ca
import numpy as np
import pytest

from cranectl.transcription import OCP, Collocation, Transcription
from cranectl.transcription.scenarios import stack_scenarios


def _scalar(a: float) -> OCP:
    """ẋ = a x + p u, x(0) = 1, min ∫ x² + u² dt, |u| <= 2, x(T) <= 0.2 (p: input gain)."""
    x, u, p = ca.SX.sym("x"), ca.SX.sym("u"), ca.SX.sym("p")
    return OCP(
        dynamics=ca.Function("f", [x, u, p], [a * x + p * u]),
        T=2.0,
        stage_cost=ca.Function("L", [x, u, p], [x**2 + u**2]),
        u_lb=-2.0,
        u_ub=2.0,
        x0=None,
        initial=ca.Function("h0", [x, p], [x - 1.0]),
        terminal=ca.Function("hf", [x, u, p], [x]),
        terminal_lb=-np.inf,
        terminal_ub=0.2,
    )


def _by_hand() -> OCP:
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("p", 2)
    return OCP(
        dynamics=ca.Function(
            "f", [x, u, p], [ca.vertcat(0.5 * x[0] + p[0] * u, -1.0 * x[1] + p[1] * u)]
        ),
        T=2.0,
        stage_cost=ca.Function(
            "L", [x, u, p], [0.5 * (x[0] ** 2 + u**2) + 0.5 * (x[1] ** 2 + u**2)]
        ),
        u_lb=-2.0,
        u_ub=2.0,
        initial=ca.Function("h0", [x, p], [x - 1.0]),
        terminal=ca.Function("hf", [x, u, p], [x]),
        terminal_lb=-np.inf,
        terminal_ub=0.2,
    )


def test_two_scenarios_equal_the_hand_stacked_problem():
    method = Collocation(N=30, degree=3)
    stacked = Transcription(stack_scenarios([_scalar(0.5), _scalar(-1.0)]), method, verbose=False)
    by_hand = Transcription(_by_hand(), method, verbose=False)
    p = np.array([1.0, 0.7])
    a, b = stacked.solve(p=p), by_hand.solve(p=p)
    assert a.success and b.success
    assert a.cost == pytest.approx(b.cost, rel=1e-9)
    assert np.allclose(a.u, b.u, atol=1e-8)
    assert np.allclose(a.x_grid, b.x_grid, atol=1e-8)
    # The shared command is a compromise: neither scenario's own optimum.
    alone = Transcription(_scalar(0.5), method, verbose=False).solve(p=[1.0])
    assert not np.allclose(alone.u, a.u, atol=1e-3)


def test_scenarios_must_share_controls_and_horizon():
    other = _scalar(0.5)
    longer = OCP(dynamics=other.dynamics, T=3.0, stage_cost=other.stage_cost)
    with pytest.raises(ValueError, match="same horizon"):
        stack_scenarios([_scalar(0.5), longer])


@pytest.mark.slow
def test_two_identical_crane_scenarios_reproduce_the_nominal_optimum():
    """The crane OCP stacked with itself has the nominal cost: the stacking adds nothing."""
    from conftest import paper_problem

    from cranectl.optimal import build_crane_ocp
    from cranectl.problem import bind
    from cranectl.transcription import Guess

    setup = bind(paper_problem())
    c = build_crane_ocp(setup)
    n = c.numbers(setup)
    single = Transcription(c.ocp, c.method, verbose=False).solve(p=n.parameters, guess=n.guess)
    both = Transcription(stack_scenarios([c.ocp, c.ocp]), c.method, verbose=False).solve(
        p=np.concatenate([n.parameters, n.parameters]),
        guess=Guess(x=np.vstack([n.guess.x, n.guess.x]), u=n.guess.u, T=n.guess.T),
    )
    assert single.success and both.success
    assert both.cost == pytest.approx(single.cost, rel=1e-6)
    assert np.allclose(both.u, single.u, atol=1e-4 * np.max(np.abs(single.u)))
