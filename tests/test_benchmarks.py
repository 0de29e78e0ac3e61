"""Keep the benchmark machinery from rotting: run it once on tiny cases (no timing asserts)."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from cranectl.problem import bind

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # benchmarks/ is a top-level folder, not an installed package
    sys.path.insert(0, str(ROOT))

from benchmarks import (  # noqa: E402
    common,
    compiled,
    control_model,
    optimal_control,
    peer,
    profile_ocp,
    robustness,
    simulation,
)


def _quiet(*_args, **_kw):
    pass


def test_simulation_benchmark_runs_on_a_short_startup():
    b = simulation.run(t_end=2.0, repeats=1, methods_scipy=("LSODA",), log=_quiet)
    assert b.t_end == pytest.approx(2.0)
    assert set(b.methods) == {"idas", "cvodes", "LSODA"}
    for r in b.methods.values():
        assert r.rtol is not None, r.note
        assert r.error <= b.target
        assert len(r.run) == 1 and r.run[0] > 0
    assert np.all(np.isfinite(b.ratios))
    text = simulation.report(b)
    assert "CasADi IDAS" in text and "scipy LSODA" in text
    # Both per-call times are measured and positive; which is larger is a timing, and timings
    # belong in benchmarks/ (a loaded machine once measured 6.8e-6 s against 4.9e-6 s).
    assert b.compiled["rhs_call"] > 0 and b.compiled["jac_call"] > 0
    assert "Floor" in text


def test_ocp_benchmark_runs_on_a_tiny_grid():
    b = optimal_control.run(
        (25,), repeats=1, peer_N=(), warm=True, cold_of_warm_cases=False, log=_quiet
    )
    g = b.grids[25]
    assert len(g.build) == 1 and len(g.cold) == 1, g.failures
    assert np.isfinite(g.cost)
    # On this coarse grid a warm re-solve may fail (u0=22 does, IPOPT restoration): the
    # benchmark records it instead of crashing; every case is either timed or a failure.
    for key in optimal_control.WARM_CASES:
        assert key in g.warm or any(f.startswith(f"warm {key}") for f in g.failures)
    text = optimal_control.report(b)
    assert "Growth exponent" in text and "Warm re-solves" in text


def test_control_model_benchmark_runs_on_a_tiny_grid():
    rows = control_model.run(N=25, repeats=1, compile_modes=(False,), log=_quiet)
    assert [r["name"] for r in rows] == list(control_model.CONTENDERS)
    for r in rows:
        assert len(r["cold"]) == 1 and len(r["warm"]) == 1
    text = control_model.report(rows, 25)
    assert "full/this" in text and "largest |λ|" in text


@pytest.mark.slow
def test_compiled_benchmark_runs_on_a_tiny_grid(tmp_path, monkeypatch):
    # One compile of the crane's interval derivatives (~25 s), into a temporary cache.
    monkeypatch.setenv("CRANECTL_CACHE", str(tmp_path / "mine"))
    results = compiled.run((25,), repeats=1, log=_quiet)
    r = results[25]
    assert len(r.cold) == 1 and len(r.ratios) == 1, r.failures
    assert r.first_build > r.build[0]  # the first build compiled, the second loaded
    assert not (tmp_path / "mine").exists()  # the benchmark compiled into its own cache
    assert os.environ["CRANECTL_CACHE"] == str(tmp_path / "mine")  # and restored the setting
    assert "break-even" in compiled.report(results)


def test_profile_prints_every_nlp_function(capsys):
    assert profile_ocp.main(["25"]) == 0
    out = capsys.readouterr().out
    for name in ("nlp_hess_l", "nlp_jac_g", "nlp_grad_f", "IPOPT itself"):
        assert name in out


def test_robustness_counts_every_solve(capsys):
    args = ["--N", "25", "--ipopt", "max_iter=200", "--crane", "crane.m=2100"]
    assert robustness.main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 + len(robustness.CRANES) + 1
    assert "crane.m=2100" in out[-2]
    assert out[-1].startswith("cold: ") and "0 not succeeded" in out[-1]


def test_loglog_slope_recovers_a_power_law():
    n = np.array([25, 50, 100, 200])
    assert common.loglog_slope(n, 3.0 * n**1.5) == pytest.approx(1.5)


def _agree(N: int):
    pytest.importorskip("rockit", reason="rockit-meco not installed (pip install rockit-meco)")
    from cranectl.optimal import Optimizer

    problem = optimal_control.problem_for(N)
    opt = Optimizer(bind(problem), verbose=False)
    res = opt.solve()
    rk = peer.solve_with_rockit(problem)
    assert rk.success
    o = opt.crane_ocp.ocp
    dcost, dx, du = optimal_control.compare(res.solution, rk, o.x_scale, o.u_scale)
    assert dcost < 1e-6
    assert dx < 1e-4
    assert du < 1e-4


def test_rockit_and_cranectl_optima_agree():
    # N = 50: on coarser grids the two NLP formulations (rockit: explicit dynamics;
    # cranectl: mass-matrix form with its own row scaling) can converge to different local
    # optima (measured: 2.7e-4 apart in cost at N = 25, about 1 % at N <= 16).
    _agree(50)


def test_acados_peer_needs_its_own_folder(monkeypatch, tmp_path):
    """acados is optional: without a folder holding it the peer says how to install it."""
    from benchmarks import acados_peer

    monkeypatch.setattr("sys.argv", ["acados_peer", "--acados", str(tmp_path)])
    with pytest.raises(SystemExit, match="--no-deps --target"):
        acados_peer.main()
