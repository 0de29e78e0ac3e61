"""One registry per strategy: a strategy registered in one place reaches every output."""

import json

import numpy as np
import pytest
from conftest import paper_problem

from cranectl.simulation import strategies as registry
from cranectl.simulation.programs import linear_ramp
from cranectl.studies.compare import compare
from cranectl.studies.report import comparison_figures, comparison_outputs


def _half_ramp(d: registry.Design) -> np.ndarray:
    """A toy strategy: the linear ramps in half the time, then held."""
    return linear_ramp(d.setup.problem, d.setup.f0, d.grid, 0.5 * d.T)


TOY = registry.StrategySpec(
    "half_ramp", "half-time ramp", "shaper", "tab:olive", _half_ramp, "half-time ramp + s.c."
)


@pytest.fixture(scope="module")
def toy_run():
    problem = paper_problem("optimal.collocation.intervals=30")
    registry.register(TOY)  # the one place the toy strategy is named
    try:
        comp = compare(problem)
        yield comp, comparison_outputs(problem, comp, animate=False)
    finally:
        registry.unregister(TOY.key)


def test_a_registered_strategy_appears_in_compare_json_and_figures(toy_run):
    comp, files = toy_run
    data = json.loads(files["comparison.json"])
    for key, label in (("half_ramp", "half-time ramp"), ("half_ramp+sc", "half-time ramp + s.c.")):
        assert key in data["strategies"] and data["labels"][key] == label
        assert data["metrics"]["residual_sway_rad"][key] > 0
        assert key in data["commandability"]
        assert label in files["report.md"].decode()
    groups = {prefix: group for prefix, group, _ in comparison_figures(comp)}
    assert "half-time ramp" in groups["shapers_"]  # its family's figures
    assert "half-time ramp + s.c." in groups["slip_compensated_"]
    assert "shapers_fig6_rope_deviation.png" in files
    assert registry.colours()["half-time ramp"] == "tab:olive"


def test_the_registry_refuses_a_reused_key_and_an_unknown_strategy():
    with pytest.raises(ValueError, match="already registered"):
        registry.register(registry.StrategySpec("zv", "again", "shaper", "k", _half_ramp))
    with pytest.raises(ValueError, match="family"):
        registry.register(registry.StrategySpec("new", "new", "magic", "k", _half_ramp))
    with pytest.raises(KeyError, match="not registered"):
        registry.label("nowhere")
    with pytest.raises(KeyError, match="not registered"):
        registry.label("ramp+sc")  # the ramp has no slip-compensated twin
