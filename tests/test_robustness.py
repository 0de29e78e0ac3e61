"""cranectl robustness on a coarse grid: the nominal crane reproduces compare's numbers."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import PAPER

from cranectl.errors import ProblemError
from cranectl.studies.robustness import parse_errors, perturbed


def test_range_parser_and_perturbation():
    assert list(parse_errors("-0.2:0.2:3", "--rope-error")) == pytest.approx([-0.2, 0.0, 0.2])
    for bad in ("-0.2:0.2", "a:b:c", "0.2:-0.2:3", "-1:0:2"):
        with pytest.raises(ProblemError, match="--rope-error"):
            parse_errors(bad, "--rope-error")
    from conftest import paper_problem

    p = paper_problem()
    assert perturbed(p, "rope_length", 0.1).initial.u0 == pytest.approx(1.1 * p.initial.u0)
    assert perturbed(p, "mass", -0.5).crane.m == pytest.approx(0.5 * p.crane.m)
    assert perturbed(p, "resistance", 0.1).crane.M0 == pytest.approx(1.1 * p.crane.M0)


@pytest.mark.parametrize("e", [-0.2, 0.15])
def test_a_slip_error_is_a_rotor_resistance(e):
    """R_r (1 + e): the slip at every torque scales by 1 + e, the breakdown torque stays.

    Kloss with Δω_cr scaled: M'((1 + e) Δω) = M(Δω) exactly, on both branches."""
    from conftest import paper_problem

    from cranectl.model import drives
    from cranectl.problem.parameters import motor_parameters

    p = paper_problem()
    nominal, hot = p.motors.slew, perturbed(p, "critical_slip", e).motors.slew
    assert hot.s_n == pytest.approx((1 + e) * nominal.s_n)
    assert hot.s_cr == pytest.approx((1 + e) * nominal.s_cr)
    assert (hot.M_cr, hot.lam, hot.omega_0) == (nominal.M_cr, nominal.lam, nominal.omega_0)
    d, d_hot = motor_parameters(nominal), motor_parameters(hot)
    for dw in np.linspace(-80.0, 80.0, 9):
        M = drives.kloss(dw, d["domega_cr"], d["M_cr"])
        assert drives.kloss((1 + e) * dw, d_hot["domega_cr"], d_hot["M_cr"]) == pytest.approx(M)
    with pytest.raises(ProblemError, match="--slip-error"):
        perturbed(p, "critical_slip", 20.0)  # a slip beyond the synchronous speed


@pytest.mark.slow
def test_nominal_point_equals_the_comparison(tmp_path):
    coarse = ["--set", "optimal.collocation.intervals=40"]
    out = tmp_path / "rob"
    cmd = [sys.executable, "-m", "cranectl.cli", "robustness", str(PAPER), "--out", str(out),
           "--rope-error=-0.1:0.1:3", "--mass-error=0:0:1", "--quiet", *coarse]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    data = json.loads((out / "robustness.json").read_text())
    comp_out = tmp_path / "cmp"
    cmd = [sys.executable, "-m", "cranectl.cli", "compare", str(PAPER), "--out", str(comp_out),
           *coarse]  # fmt: skip
    assert subprocess.run(cmd, capture_output=True, text=True, timeout=600).returncode == 0
    table = json.loads((comp_out / "comparison.json").read_text())["metrics"]
    for key, curve in data["rope_length"].items():
        nominal = curve["residual_sway_rad"][curve["error"].index(0.0)]
        # The optimal references come back from their samples (rates by differences): their
        # residual (~2.5e-7 rad on the steady-motion end rows) agrees to the re-simulation's
        # accuracy, 1e-8 rad, far below the 0.001 mrad the reports print.
        rel, tol = (1e-4, 1e-8) if key == "optimal" else (1e-6, 0.0)
        assert nominal == pytest.approx(table["residual_sway_rad"][key], rel=rel, abs=tol), key
        assert data["mass"][key]["residual_sway_rad"][0] == pytest.approx(nominal, rel=1e-9)
    # Off the nominal rope the optimal commands leave more sway than on it.
    opt = data["rope_length"]["optimal"]["residual_sway_rad"]
    assert min(opt[0], opt[2]) > opt[1]
    assert (out / "robustness.png").read_bytes()[:4] == b"\x89PNG"
    assert np.isfinite(opt).all()
