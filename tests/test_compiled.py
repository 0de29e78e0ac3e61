"""Compiled interval functions (cranectl.compiled): same numbers, cached, clear failures."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import paper_problem
from test_collocation import CRANE_GUESS, _acceleration_limited

from cranectl import compiled
from cranectl.errors import ProblemError
from cranectl.optimal import Optimizer
from cranectl.problem import bind
from cranectl.transcription import Collocation, Transcription


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CRANECTL_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _derivatives(t: Transcription, w0, l0):
    """Cost, gradient, rows, Jacobian, Hessian (compiled: all through the library)."""
    fun = t.derivatives
    f, grad = fun["grad_f"](w0, [])
    g, jac = fun["jac_g"](w0, [])
    return (
        float(f),
        np.array(grad).ravel(),
        np.array(g).ravel(),
        np.array(ca.densify(jac)),
        np.array(ca.densify(fun["hess_lag"](w0, [], 0.7, l0))),
    )


def test_compiled_derivatives_equal_the_virtual_machine_and_are_cached(cache) -> None:
    ocp = _acceleration_limited(True, True)
    method = Collocation(N=6, degree=3)
    plain = Transcription(ocp, method, verbose=False)
    first = Transcription(ocp, method, verbose=False, compile=True)
    again = Transcription(ocp, method, verbose=False, compile=True)
    assert (first.compiled_from_cache, again.compiled_from_cache) == (False, True)
    assert len(list(cache.glob("collocation-*.so"))) == 1
    assert not list(cache.glob("tmp*")), "no temporary files left behind"

    rng = np.random.default_rng(3)
    w0 = plain.initial_point(CRANE_GUESS) + 0.1 * rng.standard_normal(plain.n_w)
    l0 = rng.standard_normal(plain.n_g)
    for reference, value in zip(
        _derivatives(plain, w0, l0), _derivatives(again, w0, l0), strict=True
    ):
        np.testing.assert_allclose(value, reference, rtol=1e-12, atol=1e-12)

    a, b = plain.solve(guess=CRANE_GUESS), again.solve(guess=CRANE_GUESS)
    assert a.success and b.success
    assert b.cost == pytest.approx(a.cost, rel=1e-10)
    np.testing.assert_allclose(b.w, a.w, atol=1e-8)


def test_another_problem_compiles_its_own_library(cache) -> None:
    Transcription(_acceleration_limited(True, True), Collocation(N=6), verbose=False, compile=True)
    other = Transcription(
        _acceleration_limited(True, True), Collocation(N=7), verbose=False, compile=True
    )
    assert other.compiled_from_cache is False  # h = T/N is part of the interval's code
    assert len(list(cache.glob("collocation-*.so"))) == 2


def test_missing_compiler_is_a_clear_error(cache, monkeypatch) -> None:
    monkeypatch.setenv("CC", "no-such-compiler")
    monkeypatch.setenv("PATH", "")
    with pytest.raises(compiled.CompileError, match="no C compiler"):
        Transcription(_acceleration_limited(True, True), Collocation(N=4), compile=True)
    assert not cache.exists() or not list(cache.iterdir())


def test_failing_compiler_leaves_no_library(cache, monkeypatch, tmp_path) -> None:
    fake = tmp_path / "bin" / "cc"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho 'code.c:1: error: broken' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    with pytest.raises(compiled.CompileError, match="broken"):
        Transcription(_acceleration_limited(True, True), Collocation(N=4), compile=True)
    assert not list(cache.glob("*.so")) and not list(cache.glob("tmp*"))


def test_optimizer_reports_a_missing_compiler_by_the_option(cache, monkeypatch) -> None:
    monkeypatch.setenv("CC", "no-such-compiler")
    monkeypatch.setenv("PATH", "")
    with pytest.raises(ProblemError, match="--compile"):
        Optimizer(
            bind(paper_problem("optimal.collocation.intervals=20")), verbose=False, compile=True
        )


@pytest.mark.slow
def test_compiled_crane_ocp_has_the_same_optimum(cache) -> None:
    # The crane's interval derivatives compile in about 25 s.
    problem = paper_problem("optimal.collocation.intervals=40")
    plain = Optimizer(bind(problem), verbose=False).solve()
    fast = Optimizer(bind(problem), verbose=False, compile=True).solve()
    assert fast.solution.cost == pytest.approx(plain.solution.cost, rel=1e-9)
    np.testing.assert_allclose(fast.solution.w, plain.solution.w, atol=1e-6)


def test_unwritable_cache_is_a_clear_error(tmp_path, monkeypatch) -> None:
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("CRANECTL_CACHE", str(blocked / "cache"))
    with pytest.raises(compiled.CompileError, match="CRANECTL_CACHE"):
        Transcription(_acceleration_limited(True, True), Collocation(N=4), compile=True)
