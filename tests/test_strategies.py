"""The baselines' programs: what each promises about its references."""

import numpy as np
import pytest
from conftest import paper_problem

from cranectl.model.modes import SwayMode
from cranectl.problem import bind
from cranectl.simulation import shapers
from cranectl.simulation import strategies as registry
from cranectl.simulation.baselines import baseline_strategies

#: A design mode for tests of the programs: the pendulum at 22 m with ζ = 0.3.
MODE = SwayMode(22.0, 0.035, float(np.sqrt(9.81 / 22.0)), 0.3, 1.0, float(np.sqrt(9.81 / 22.0)))


def _mode(u: float) -> SwayMode:
    w = float(np.sqrt(9.81 / u))
    return SwayMode(u, 0.035, w, 0.0, 1.0, w)


@pytest.fixture(scope="module")
def strategies():
    setup = bind(paper_problem())
    grid = np.arange(0, 30.0 + 1e-9, 0.05)
    return setup, grid, baseline_strategies(setup, grid, 20.0, MODE)


def _refs(program, grid):
    return program.f0[:, None] + np.concatenate(
        [np.zeros((2, 1)), np.cumsum(program.rate * np.diff(grid), axis=1)], axis=1
    )


def test_every_baseline_is_there_and_ends_on_the_rated_references(strategies):
    setup, grid, found = strategies
    built = [k for k in registry.strategy_keys() if registry.spec(k).build is not None]
    assert list(found) == built
    for key, strategy in found.items():
        f = _refs(strategy.program, grid)
        assert strategy.slip_compensation == key.endswith("+sc")
        if strategy.slip_compensation:  # lowered by the steady slip it will add
            assert f[0, -1] < setup.rated_frequencies[0] - 0.5, key
            continue
        assert f[:, -1] == pytest.approx(setup.rated_frequencies, abs=1e-9), key
        if key != "dol":
            assert f[:, 0] == pytest.approx(setup.f0, abs=1e-9), key
            done = grid >= 20.0 + 0.05 - 1e-9  # within one grid step (references on the grid)
            assert np.allclose(f[:, done], f[:, -1:], atol=1e-9), f"{key} ends by T"


def test_a_shaped_ramp_is_the_shorter_ramp_convolved_with_the_shaper(strategies):
    setup, grid, found = strategies
    zv = shapers.zv(MODE.frequency, MODE.damping_ratio)
    f = _refs(found["zv"].program, grid)[0]
    # Before the second impulse the shaped ramp is the first impulse's share of the ramp.
    T_ramp = 20.0 - zv.duration
    early = grid < zv.duration
    f0, f_n = setup.f0[0], setup.rated_frequencies[0]
    ramp = f0 + (f_n - f0) * np.clip(grid / T_ramp, 0, 1)
    assert f[early] == pytest.approx(f0 + zv.amplitudes[0] * (ramp[early] - f0), abs=1e-9)
    # The S-ramp's rounding is one damped period: its slope never exceeds the linear ramp's.
    s = _refs(found["s_curve"].program, grid)[0]
    rounding = min(2 * np.pi / MODE.damped_frequency, 10.0)
    assert np.max(np.diff(s) / np.diff(grid)) <= (f_n - f0) / (20.0 - rounding) + 1e-9


def test_every_converter_strategy_is_commandable_and_dol_is_not():
    """Re-simulated: the references within the converter's range and both motors on the
    stable Kloss branch, except direct-on-line (which starts at slip 1, beyond s_cr)."""
    from cranectl.analysis.commandability import commandability
    from cranectl.simulation import run_program, simulator_for

    setup, grid, found = _coarse()
    for key, strategy in found.items():
        sim = simulator_for(setup, grid, slip_compensation=strategy.slip_compensation)
        tr = run_program(setup, strategy.program, grid, simulator=sim)
        check = commandability(tr, setup.problem)
        assert check["commandable"] == (key != "dol"), (key, check)
        assert check["max_slip_ratio_slew"] > (1.0 if key == "dol" else 0.1)


def _coarse():
    setup = bind(paper_problem())
    grid = np.arange(0, 26.0 + 1e-9, 0.02)
    return setup, grid, baseline_strategies(setup, grid, 20.0, _mode(20.2))


def test_a_heavily_damped_mode_gets_the_fixed_time_ei_and_says_so(strategies):
    """ζ = 0.574 (the 3000 kg crane's V/f mode): the free-time EI has no solution, the
    baseline is the fixed-time EI, with a note; the others are as documented."""
    setup, grid, _ = strategies
    w = MODE.frequency
    damped = SwayMode(22.0, 0.035, w, 0.574, 1.0, w)
    found = baseline_strategies(setup, grid, 20.0, damped)
    for key in ("ei", "ei+sc"):
        assert found[key].program is not None and "0, T_d/2, T_d" in found[key].note
    assert all(not s.note for k, s in found.items() if not k.startswith("ei"))
    ramp = _refs(found["ramp"].program, grid)
    ei = _refs(found["ei"].program, grid)
    assert np.isclose(ei[0, -1], ramp[0, -1]) and not np.allclose(ei[0], ramp[0])


def test_a_baseline_that_cannot_be_designed_is_left_out_with_its_reason(strategies):
    setup, grid, _ = strategies

    def impossible(design):
        raise RuntimeError("no design on this mode")

    registry.register(registry.StrategySpec("never", "never", "shaper", "k", impossible))
    try:
        found = baseline_strategies(setup, grid, 20.0, MODE)
    finally:
        registry.unregister("never")
    assert found["never"].program is None
    assert found["never"].reason == "cannot be designed here: no design on this mode"
    assert found["ramp"].program is not None
