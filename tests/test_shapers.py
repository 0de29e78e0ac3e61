"""Input shapers and the S-ramp against closed forms, a simulated oscillator and the literature.

The oscillator ``x'' + 2ζωx' + ω²x = ω² r(t)`` is integrated exactly for piecewise-linear ``r``
(matrix exponential with a first-order hold), so a shaped reference whose kinks lie on the grid
is simulated to rounding error. Plain numpy, to stay fast.
"""

from __future__ import annotations

import math
from dataclasses import FrozenInstanceError

import numpy as np
import pytest

from cranectl.simulation.shapers import (
    SHAPERS,
    Shaper,
    ei,
    ei_fixed_times,
    pendulum_frequency,
    residual_vibration,
    s_curve,
    shape,
    zv,
    zvd,
)

OMEGA = float(pendulum_frequency(20.0, 9.81))  # a 20 m rope: ω ≈ 0.70 rad/s
UNSHAPED = Shaper("none", np.array([0.0]), np.array([1.0]))


def damped_period(omega, zeta):
    return 2 * math.pi / (omega * math.sqrt(1 - zeta**2))


def expm(m):
    """Matrix exponential: Taylor series with scaling and squaring (small, well-scaled m)."""
    n = max(0, math.ceil(math.log2(np.abs(m).sum(axis=1).max() + 1e-300)) + 1)
    a, e, term = m / 2**n, np.eye(len(m)), np.eye(len(m))
    for k in range(1, 20):
        term = term @ a / k
        e = e + term
    for _ in range(n):
        e = e @ e
    return e


def swing(t, r, omega, zeta):
    """Amplitude of the free oscillation about ``r[-1]`` left at ``t[-1]`` (r settled by then).

    Exact for ``r`` linear between the samples of the uniform grid ``t``, from rest.
    """
    h = t[1] - t[0]
    m = np.zeros((4, 4))
    m[:2, :2] = [[0.0, 1.0], [-(omega**2), -2 * zeta * omega]]
    m[1, 2], m[2, 3] = omega**2, 1.0 / h  # input r and its rate (r_{k+1} − r_k)/h
    e = expm(m * h)
    phi, g0, g1 = e[:2, :2], e[:2, 2], e[:2, 3]
    x = np.zeros(2)
    for k in range(len(t) - 1):
        x = phi @ x + g0 * r[k] + g1 * (r[k + 1] - r[k])
    err, v = x[0] - r[-1], x[1]
    return math.hypot(err, (v + zeta * omega * err) / (omega * math.sqrt(1 - zeta**2)))


def band(v, vtol, brackets):
    """Edges of the band ``V ≤ vtol``: roots of ``V − vtol`` in two brackets of ω/ω_0."""
    edges = []
    for a, b in brackets:
        fa = v(a) - vtol
        assert fa * (v(b) - vtol) < 0, "no crossing in the bracket"
        for _ in range(60):
            mid = (a + b) / 2
            if (v(mid) - vtol) * fa > 0:
                a = mid
            else:
                b = mid
        edges.append((a + b) / 2)
    return tuple(edges)


# --- the impulse trains -------------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.0, 0.1])
@pytest.mark.parametrize("name", sorted(SHAPERS))
def test_amplitudes_sum_to_one_and_times_increase(name, zeta):
    s = SHAPERS[name](OMEGA, zeta)
    assert s.name == name
    assert s.amplitudes.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.all(s.amplitudes > 0)
    assert s.times[0] == 0.0 and np.all(np.diff(s.times) > 0)
    T_d = damped_period(OMEGA, zeta)
    expected = T_d / 2 if name == "zv" else T_d
    assert s.duration == pytest.approx(expected, rel=1e-12 if name != "ei" else 1e-2)


def test_shaper_is_frozen_and_checked():
    s = zv(OMEGA)
    with pytest.raises(FrozenInstanceError):
        s.name = "other"
    with pytest.raises(ValueError):
        s.times[1] = 0.0  # read-only array
    with pytest.raises(ValueError, match="sum"):
        Shaper("bad", np.array([0.0, 1.0]), np.array([0.5, 0.6]))
    with pytest.raises(ValueError, match="start at 0"):
        Shaper("bad", np.array([0.1, 1.0]), np.array([0.5, 0.5]))
    with pytest.raises(ValueError):
        zv(OMEGA, zeta=1.0)
    with pytest.raises(ValueError):
        ei(OMEGA, vtol=0.0)


# ζ = 0.184: the rope's damping of the paper's pendulum; 0.48: its tangential mode with the
# V/f drive (the shapers' design, cranectl.model.modes)
@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.184, 0.48])
def test_zv_and_zvd_cancel_the_design_frequency(zeta):
    assert residual_vibration(UNSHAPED, OMEGA, zeta) == pytest.approx(1.0, abs=1e-15)
    for make in (zv, zvd):
        assert residual_vibration(make(OMEGA, zeta), OMEGA, zeta) <= 1e-14  # round-off
    assert residual_vibration(zv(OMEGA, zeta), 1.2 * OMEGA, zeta) > 0.05  # not zero everywhere


def test_zv_and_zvd_curves_equal_their_undamped_closed_forms():
    q = np.linspace(0.5, 1.5, 1001)  # ω / ω_d
    np.testing.assert_allclose(
        residual_vibration(zv(OMEGA), q * OMEGA), np.abs(np.cos(np.pi * q / 2)), rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        residual_vibration(zvd(OMEGA), q * OMEGA), np.cos(np.pi * q / 2) ** 2, rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.184, 0.48])
@pytest.mark.parametrize("name", ["zv", "zvd"])
def test_shaped_ramp_leaves_no_swing_on_a_simulated_oscillator(name, zeta):
    T_d = damped_period(OMEGA, zeta)
    n_half = 200  # impulses at multiples of T_d/2 and the ramp end fall on the grid
    t = np.arange(6 * n_half + 1) * (T_d / (2 * n_half))  # 3 T_d
    r = np.clip(t / t[120], 0.0, 1.0)  # ramp over 0.3 T_d: an unshaped swing of ~0.86
    s = SHAPERS[name](OMEGA, zeta)
    for q in (1.0, 0.8, 1.15):  # the design frequency and two mistuned pendulums
        unshaped, shaped = swing(t, r, q * OMEGA, zeta), swing(t, shape(s, t, r), q * OMEGA, zeta)
        assert unshaped > 0.3 * math.exp(-zeta * q * OMEGA * t[-1])
        # linearity: at equal times the swings differ by V exp(ζω t_N) (V: swing at t_N vs at 0)
        ratio = residual_vibration(s, q * OMEGA, zeta) * math.exp(zeta * q * OMEGA * s.duration)
        assert shaped == pytest.approx(ratio * unshaped, abs=1e-9)
        if q == 1.0:
            assert shaped <= 1e-6 * unshaped


# --- the extra-insensitive shaper -------------------------------------------------------------


@pytest.mark.parametrize("vtol", [0.02, 0.05, 0.1])
def test_ei_undamped_is_the_exact_form_and_the_solver_joins_it(vtol):
    T_d = damped_period(OMEGA, 0.0)
    s = ei(OMEGA, 0.0, vtol)
    np.testing.assert_array_equal(s.times, [0.0, T_d / 2, T_d])
    np.testing.assert_allclose(s.amplitudes, [(1 + vtol) / 4, (1 - vtol) / 2, (1 + vtol) / 4])
    nearly = ei(OMEGA, 1e-7, vtol)  # the Newton branch, continued from ζ = 0
    np.testing.assert_allclose(nearly.amplitudes, s.amplitudes, atol=1e-6)
    np.testing.assert_allclose(nearly.times, s.times, atol=1e-6 * T_d)


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.1])
def test_ei_insensitivity_band(zeta):
    vtol = 0.05
    s = ei(OMEGA, zeta, vtol)

    def v(q):
        return residual_vibration(s, q * OMEGA, zeta)

    assert v(1.0) == pytest.approx(vtol, abs=1e-12)
    assert v(0.999) < vtol and v(1.001) < vtol  # a local maximum at the design frequency
    q = np.linspace(0.5, 1.5, 20001)
    vq = v(q)
    below, above = q < 1, q > 1
    assert vq[below].min() < 1e-3 and vq[above].min() < 1e-3  # a zero on either side
    lo, hi = band(v, vtol, [(0.6, 0.85), (1.15, 1.4)])
    inside = (q >= lo) & (q <= hi)
    assert vq[inside].max() <= vtol + 1e-9
    assert v(lo - 1e-3) > vtol and v(hi + 1e-3) > vtol
    width = hi - lo
    assert width > 0.39
    if zeta == 0:  # the published 5 % EI band: 0.4 of the design frequency, about ±20 %
        assert width == pytest.approx(0.40, rel=0.03)
        assert lo == pytest.approx(0.80, rel=0.02) and hi == pytest.approx(1.20, rel=0.02)
    zvd_s = zvd(OMEGA, zeta)
    zvd_lo, zvd_hi = band(
        lambda x: residual_vibration(zvd_s, x * OMEGA, zeta), vtol, [(0.6, 1.0), (1.0, 1.4)]
    )
    assert width > 1.3 * (zvd_hi - zvd_lo)  # ZVD's 5 % band is ~0.29 wide


@pytest.mark.parametrize("zeta", [0.02, 0.05, 0.1])
@pytest.mark.parametrize("vtol", [0.02, 0.05, 0.1])
def test_ei_agrees_with_the_published_curve_fit(vtol, zeta):
    """Singhose et al.'s fit (t_3 = T_d fixed) of the damped EI shaper, 0 ≤ ζ ≤ 0.3, V ≤ 0.15."""
    V, z = vtol, zeta
    a1 = 0.24968 + 0.24961 * V + 0.80008 * z + 1.23328 * V * z + 0.49599 * z**2 + 3.17316 * V * z**2
    a3 = 0.25149 + 0.21474 * V - 0.83249 * z + 1.41498 * V * z + 0.85181 * z**2 - 4.90094 * V * z**2
    t2 = (
        0.49990
        + 0.46159 * V * z
        + 4.26169 * V * z**2
        + 1.75601 * V * z**3
        + 8.57843 * V**2 * z
        - 108.644 * V**2 * z**2
        + 336.989 * V**2 * z**3
    )
    s = ei(OMEGA, zeta, vtol)
    T_d = damped_period(OMEGA, zeta)
    np.testing.assert_allclose(s.amplitudes, [a1, 1 - a1 - a3, a3], rtol=0, atol=2e-3)
    np.testing.assert_allclose(s.times / T_d, [0.0, t2, 1.0], rtol=0, atol=1e-2)
    assert s.duration < T_d  # ∂V/∂ω = 0 at ω makes it a little shorter than the fit's T_d


# --- shape -------------------------------------------------------------------------------


def test_shape_keeps_a_constant_and_works_row_by_row():
    t = np.sort(np.r_[0.0, np.random.default_rng(0).uniform(0, 30, 200)])
    s = ei(OMEGA, 0.05)
    np.testing.assert_allclose(shape(s, t, np.full_like(t, 3.5)), 3.5, rtol=1e-14)
    rows = np.vstack([np.sin(t), np.clip(t / 7, 0, 1)])
    both = shape(s, t, rows)
    assert both.shape == rows.shape
    np.testing.assert_array_equal(both[1], shape(s, t, rows[1]))
    with pytest.raises(ValueError):
        shape(s, t, rows.T)


@pytest.mark.parametrize("name", sorted(SHAPERS))
def test_shaping_delays_the_end_of_a_ramp_by_the_duration(name):
    s = SHAPERS[name](OMEGA, 0.05)
    T_r = 4.0
    end = T_r + s.duration
    t = np.unique(np.r_[np.geomspace(1e-3, 40.0, 400), 0.0, T_r, end])  # non-uniform grid
    y = shape(s, t, 2.0 * np.clip(t / T_r, 0.0, 1.0))
    assert y[0] == 0.0
    np.testing.assert_allclose(y[t >= end], 2.0, rtol=1e-14)
    assert np.all(y[t < end - 1e-9] < 2.0)
    assert np.all(np.diff(y) >= 0)  # positive impulses: still monotone


# --- the S-ramp --------------------------------------------------------------------------

T, TAU = 5.0, 1.5
TT = np.arange(-1000, 7501) * 1e-3  # [-1, 7.5] s, step 1e-3, through t = 0


def test_s_curve_without_rounding_is_the_linear_ramp():
    np.testing.assert_array_equal(s_curve(TT, 2.0, -3.0, T, 0.0), 2.0 - 5.0 * np.clip(TT / T, 0, 1))
    with pytest.raises(ValueError):
        s_curve(TT, 0.0, 1.0, T, T + 0.1)


def test_s_curve_ends_slope_and_smoothness():
    y = s_curve(TT, 1.0, 4.0, T, TAU)
    assert np.all(y[TT <= 0] == 1.0) and np.all(y[TT >= T + TAU] == 4.0)
    h = TT[1] - TT[0]
    slope = np.diff(y) / h
    assert slope.max() == pytest.approx(3.0 / T, rel=1e-9)  # the linear ramp's slope
    assert slope.min() >= 0.0
    k0 = np.searchsorted(TT, 0.0)
    assert slope[k0] <= 3.0 * h / (2 * T * TAU) * (1 + 1e-6)  # zero slope at t = 0
    bound = 3.0 / (T * TAU) * h  # |S''| · h: the slope never jumps
    assert np.abs(np.diff(slope)).max() <= bound * (1 + 1e-6)
    linear = np.diff(s_curve(TT, 1.0, 4.0, T, 0.0)) / h
    assert np.abs(np.diff(linear)).max() > 100 * bound  # (the linear ramp's slope does jump)


def test_s_curve_is_symmetric_and_vectorised_over_start_end():
    y = s_curve(TT, 1.0, 4.0, T, TAU)
    np.testing.assert_allclose(y + s_curve(T + TAU - TT, 1.0, 4.0, T, TAU), 5.0, rtol=0, atol=1e-12)
    many = s_curve(TT, np.array([1.0, 0.0, 2.0]), np.array([4.0, -1.0, 2.0]), T, TAU)
    assert many.shape == (3, TT.size)
    np.testing.assert_array_equal(many[0], y)
    np.testing.assert_allclose(many[1], -s_curve(TT, 0.0, 1.0, T, TAU), rtol=0, atol=1e-15)
    assert np.all(many[2] == 2.0)


def test_s_curve_is_the_moving_average_of_the_linear_ramp():
    def linear(x):
        return 1.0 + 3.0 * np.clip(x / T, 0, 1)

    def average(tk):  # trapezoid with the kinks as nodes: exact for a piecewise-linear ramp
        nodes = np.unique(
            np.r_[np.linspace(tk - TAU, tk, 5), [b for b in (0, T) if tk - TAU < b < tk]]
        )
        y = linear(nodes)
        return np.sum((y[1:] + y[:-1]) / 2 * np.diff(nodes)) / TAU

    tk = TT[::25]
    expected = [average(x) for x in tk]
    np.testing.assert_allclose(s_curve(tk, 1.0, 4.0, T, TAU), expected, rtol=0, atol=1e-9)


def test_s_curve_rounded_over_one_period_leaves_no_swing():
    """A moving average over τ multiplies the swing by |sinc(ωτ/2)|: zero for τ = 2π/ω."""
    T_p = 2 * math.pi / OMEGA
    t = np.linspace(0.0, 3 * T_p, 12001)
    ramp_time = 1.3 * T_p
    linear = swing(t, s_curve(t, 0.0, 1.0, ramp_time, 0.0), OMEGA, 0.0)
    assert linear > 0.1
    full = swing(t, s_curve(t, 0.0, 1.0, ramp_time, T_p), OMEGA, 0.0)
    half = swing(t, s_curve(t, 0.0, 1.0, ramp_time, T_p / 2), OMEGA, 0.0)
    assert full <= 1e-6 * linear
    assert half == pytest.approx(2 / math.pi * linear, rel=1e-5)


def test_pendulum_frequency():
    assert pendulum_frequency(9.81, 9.81) == pytest.approx(1.0)
    np.testing.assert_allclose(pendulum_frequency([1.0, 4.0], 9.81), np.sqrt(9.81) / [1, 2])
    with pytest.raises(ValueError):
        pendulum_frequency(0.0, 9.81)


@pytest.mark.parametrize("zeta", [0.0, 0.3, 0.574, 0.8])
def test_the_fixed_time_ei_is_insensitive_where_the_free_time_one_has_no_design(zeta):
    """Impulses at 0, T_d/2, T_d: V = vtol with a maximum at the design frequency, positive
    amplitudes summing to 1; at ζ = 0 it is the exact EI; at ζ = 0.574 (the 3000 kg crane's
    V/f mode) the free-time EI fails and this one holds V ≤ vtol over ±20 %."""
    w, vtol = 0.63, 0.05
    s = ei_fixed_times(w, zeta, vtol)
    T_d = 2 * math.pi / (w * math.sqrt(1 - zeta**2))
    np.testing.assert_allclose(s.times, [0.0, T_d / 2, T_d])
    assert np.all(s.amplitudes > 0)
    v = residual_vibration(s, w * np.array([0.98, 1.0, 1.02]), zeta)
    assert v[1] == pytest.approx(vtol, abs=1e-9) and max(v[0], v[2]) <= vtol + 1e-6
    if zeta == 0:
        np.testing.assert_allclose(s.amplitudes, ei(w, 0.0, vtol).amplitudes, atol=1e-9)
    if zeta > 0.55:
        with pytest.raises(RuntimeError):
            ei(w, zeta, vtol)
        band = residual_vibration(s, w * np.linspace(0.8, 1.2, 41), zeta)
        assert np.max(band) <= vtol + 2e-3
