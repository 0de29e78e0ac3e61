"""Input shapers (ZV, ZVD, EI) and the converter's S-ramp, in plain numpy.

A shaper is a train of impulses ``A_i δ(t − t_i)`` (``Σ A_i = 1``, ``t_1 = 0``); convolving a
reference with it cancels the swing of a damped oscillator of natural frequency ``ω`` [rad/s]
and damping ratio ``ζ``. With ``ω_d = ω√(1−ζ²)``, the damped period ``T_d = 2π/ω_d`` and
``K = exp(−ζπ/√(1−ζ²))``, the residual vibration of a step shaped by it, relative to the
unshaped step, is

    V(ω, ζ) = exp(−ζ ω t_N) · √(C² + S²),
    C = Σ A_i exp(ζ ω t_i) cos(ω_d t_i),   S = Σ A_i exp(ζ ω t_i) sin(ω_d t_i).

For a hanging load the frequency is the pendulum's, ``ω = √(g/u)``. No import from the rest of
:mod:`cranectl`; SI units throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Shaper:
    """Impulse train ``Σ A_i δ(t − t_i)``.

    Attributes
    ----------
    name : str
    times : ndarray (N,)
        Impulse times ``t_i`` [s]: ``t_1 = 0``, strictly increasing.
    amplitudes : ndarray (N,)
        ``A_i`` [-], ``Σ A_i = 1`` (the shaped reference ends where the original does).
    """

    name: str
    times: np.ndarray
    amplitudes: np.ndarray

    def __post_init__(self):
        t = np.array(self.times, dtype=float)
        a = np.array(self.amplitudes, dtype=float)
        if t.ndim != 1 or t.shape != a.shape or t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise ValueError("shaper times must be 1-D, start at 0 and increase, one per amplitude")
        if abs(a.sum() - 1.0) > 1e-9:
            raise ValueError(f"shaper amplitudes sum to {a.sum()!r}, not 1")
        t.flags.writeable = a.flags.writeable = False
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "amplitudes", a)

    @property
    def duration(self) -> float:
        """Time of the last impulse ``t_N`` [s]: how much the shaper delays a move."""
        return float(self.times[-1])


def _damped(omega: float, zeta: float) -> tuple[float, float]:
    """``(T_d, K)`` after checking ``ω > 0`` and ``0 ≤ ζ < 1``."""
    if not omega > 0 or not 0 <= zeta < 1:
        raise ValueError(f"need omega > 0 and 0 <= zeta < 1, got omega={omega}, zeta={zeta}")
    root = math.sqrt(1.0 - zeta**2)
    return 2 * math.pi / (omega * root), math.exp(-zeta * math.pi / root)


def zv(omega: float, zeta: float = 0.0) -> Shaper:
    """Zero-vibration shaper: ``A = [1, K]/(1+K)`` at ``t = [0, T_d/2]``; ``V(ω, ζ) = 0``."""
    T_d, K = _damped(omega, zeta)
    return Shaper("zv", np.array([0.0, T_d / 2]), np.array([1.0, K]) / (1 + K))


def zvd(omega: float, zeta: float = 0.0) -> Shaper:
    """Zero-vibration-derivative shaper: ``A = [1, 2K, K²]/(1+K)²`` at ``[0, T_d/2, T_d]``.

    ``V = 0`` and ``∂V/∂ω = 0`` at the design frequency (undamped: ``V = cos²(πω/2ω_d)``).
    """
    T_d, K = _damped(omega, zeta)
    return Shaper("zvd", np.array([0.0, T_d / 2, T_d]), np.array([1.0, 2 * K, K**2]) / (1 + K) ** 2)


def _ei_equations(x: np.ndarray, zeta: float, vtol: float) -> np.ndarray:
    """The six EI conditions in units ``ω = 1``; ``x = (A_1, A_3, τ_2, τ_3, r_lo, r_hi)``."""
    a1, a3, t2, t3, r_lo, r_hi = x
    amps, taus = np.array([a1, 1 - a1 - a3, a3]), np.array([0.0, t2, t3])
    s = zeta + 1j * math.sqrt(1 - zeta**2)  # z(r) = Σ A_i e^{r(sτ_i − ζτ_3)}, |z(r)| = V(r)

    def z(r, derivative=False):
        k = s * taus - zeta * t3
        return np.sum(amps * (k if derivative else 1) * np.exp(r * k))

    z1, z_lo, z_hi = z(1.0), z(r_lo), z(r_hi)
    slope = np.real(np.conj(z1) * z(1.0, derivative=True))  # = V dV/dr at r = 1
    return np.array([abs(z1) - vtol, slope, z_lo.real, z_lo.imag, z_hi.real, z_hi.imag])


def _newton(v: np.ndarray, zeta: float, vtol: float) -> np.ndarray | None:
    """Newton's method on :func:`_ei_equations`, central-difference Jacobian (None: failed)."""
    with np.errstate(all="ignore"):
        for _ in range(30):
            f = _ei_equations(v, zeta, vtol)
            if np.max(np.abs(f)) < 1e-13 and 0 < v[4] < 1 < v[5] and 0 < v[2] < v[3]:
                return v
            h = 1e-6 * np.eye(len(v))
            f_plus = [_ei_equations(v + d, zeta, vtol) for d in h]
            f_minus = [_ei_equations(v - d, zeta, vtol) for d in h]
            jac = (np.array(f_plus) - np.array(f_minus)).T / 2e-6
            try:
                v = v - np.linalg.solve(jac, f)
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(v)):
                break
    return None


def ei(omega: float, zeta: float = 0.0, vtol: float = 0.05) -> Shaper:
    """Extra-insensitive (EI) shaper of Singhose, Seering & Singer (after Singer & Seering 1990).

    Three impulses ``A_1, A_2, A_3`` at ``0, t_2, t_3`` such that the residual vibration
    :func:`residual_vibration` at the design frequency is exactly the tolerance and is a local
    maximum there, and vanishes at two frequencies bracketing it::

        Σ A_i = 1,   V(ω) = vtol,   ∂V/∂ω(ω) = 0,   V(ω_lo) = V(ω_hi) = 0,  ω_lo < ω < ω_hi

    (``A_2 = 1 − A_1 − A_3``; each zero is ``C = S = 0``: six equations in the six unknowns
    ``A_1, A_3, t_2, t_3, ω_lo, ω_hi``).
    Hence ``V ≤ vtol`` over the whole insensitivity band, about ±20 % of ``ω`` for
    ``vtol = 0.05``. For ``ζ = 0`` the solution is exact (with ``V = vtol``),

        A = [1+V, 2(1−V), 1+V]/4 at t = [0, T_d/2, T_d],   V(ω') = |(1−V)/2 + (1+V)/2 cos(πω'/ω)|;

    for ``ζ > 0`` it is solved by Newton's method, continued from ``ζ = 0`` in steps of 0.05.
    The amplitudes agree with Singhose's published curve fit (vtol ≤ 0.1, ζ ≤ 0.2) to 2e-3;
    ``t_3`` comes out slightly below ``T_d`` (0.998 ``T_d`` at ζ = 0.05), where the fit fixes
    ``t_3 = T_d`` and drops ``∂V/∂ω = 0``, so ``V`` exceeds ``vtol`` by ~1e-5 just below ``ω``.

    Raises
    ------
    ValueError
        Unless ``0 < vtol < 1``.
    RuntimeError
        If Newton's method fails (heavy damping, e.g. ζ = 0.6 at vtol = 0.05).
    """
    T_d, _ = _damped(omega, zeta)
    if not 0 < vtol < 1:
        raise ValueError(f"need 0 < vtol < 1, got {vtol}")
    if zeta == 0:
        return Shaper(
            "ei", np.array([0.0, T_d / 2, T_d]), np.array([1 + vtol, 2 * (1 - vtol), 1 + vtol]) / 4
        )
    phi = math.acos(-(1 - vtol) / (1 + vtol))  # undamped zeros: cos(π r) = −(1−V)/(1+V)
    v = np.array([(1 + vtol) / 4, (1 + vtol) / 4, math.pi, 2 * math.pi, phi / math.pi, 0.0])
    v[5] = 2 - v[4]
    for z in np.linspace(0.0, zeta, math.ceil(zeta / 0.05) + 1)[1:]:
        v = _newton(v, float(z), vtol)
        if v is None:
            raise RuntimeError(f"EI shaper (zeta={zeta}, vtol={vtol}): no solution at zeta={z:.3g}")
    a1, a3, t2, t3 = v[:4]
    return Shaper("ei", np.array([0.0, t2, t3]) / omega, np.array([a1, 1 - a1 - a3, a3]))


def ei_fixed_times(omega: float, zeta: float = 0.0, vtol: float = 0.05) -> Shaper:
    """EI shaper with its impulses at the damped half-periods, ``t = [0, T_d/2, T_d]``.

    The formulation of Singhose, Seering & Singer's first EI shapers (the times fixed, as for
    ZVD): the two amplitudes ``A_1, A_3`` (``A_2 = 1 − A_1 − A_3``) solve

        V(ω) = vtol,   ∂V/∂ω(ω) = 0,

    so ``V ≤ vtol`` about the design frequency, without the two exact zeros of :func:`ei`. It
    exists where :func:`ei` does not: on a heavily damped mode (ζ ≳ 0.53 at vtol = 0.05) the
    free-time solution degenerates (``A_3 → 0``, ``t_2 → t_3``). For ``ζ = 0`` both are the
    same shaper, ``A = [1+V, 2(1−V), 1+V]/4``.

    Raises
    ------
    ValueError
        Unless ``0 < vtol < 1``.
    RuntimeError
        If Newton's method fails or an amplitude comes out negative.
    """
    T_d, _ = _damped(omega, zeta)
    if not 0 < vtol < 1:
        raise ValueError(f"need 0 < vtol < 1, got {vtol}")
    root = math.sqrt(1 - zeta**2)
    k = (zeta + 1j * root) * np.array([0.0, math.pi, 2 * math.pi]) / root
    k = k - k[-1].real  # units ω = 1: z(r) = Σ A_i e^{r k_i}, |z(r)| = V(r ω)

    def amplitudes(pair):
        a1, a3 = pair
        return np.array([a1, 1 - a1 - a3, a3])

    def equations(pair):
        amps = amplitudes(pair)
        z1, dz1 = np.sum(amps * np.exp(k)), np.sum(amps * k * np.exp(k))
        return np.array([abs(z1) - vtol, np.real(np.conj(z1) * dz1)])

    x = np.array([(1 + vtol) / 4, (1 + vtol) / 4])
    with np.errstate(all="ignore"):
        for _ in range(50):
            f = equations(x)
            if np.max(np.abs(f)) < 1e-13:
                break
            h = 1e-7 * np.eye(2)
            jac = np.array([(equations(x + d) - equations(x - d)) / 2e-7 for d in h]).T
            try:
                x = x - np.linalg.solve(jac, f)
            except np.linalg.LinAlgError:
                break
    amps = amplitudes(x)
    if not np.max(np.abs(equations(x))) < 1e-10 or np.any(amps <= 0):
        raise RuntimeError(f"EI shaper at fixed times (zeta={zeta:.3g}, vtol={vtol}): no solution")
    return Shaper("ei", np.array([0.0, T_d / 2, T_d]), amps)


SHAPERS = {"zv": zv, "zvd": zvd, "ei": ei}
"""Shaper constructors by name: ``SHAPERS[name](omega, zeta)``."""


def residual_vibration(shaper: Shaper, omega, zeta: float = 0.0) -> np.ndarray:
    """Residual vibration of a shaped unit step relative to the unshaped one (1 = no effect).

    ``V = exp(−ζωt_N) √(C² + S²)`` with ``C, S = Σ A_i exp(ζωt_i) (cos, sin)(ω_d t_i)`` for an
    oscillator of natural frequency ``omega`` [rad/s] (scalar or array) and damping ``zeta``;
    evaluated as ``|Σ A_i exp((ζω + iω_d) t_i − ζω t_N)|``, which cannot overflow.

    This is Singer & Seering's measure: the shaped swing at ``t_N`` over the unshaped swing at
    0, crediting the shaper with the decay during its own duration. Compared at the same time
    after the move, shaped and unshaped swings differ by ``V exp(ζω t_N)`` (same zeros).
    """
    w = np.asarray(omega, dtype=float)[..., np.newaxis]
    k = (zeta + 1j * math.sqrt(1 - zeta**2)) * shaper.times - zeta * shaper.duration
    return np.abs(np.sum(shaper.amplitudes * np.exp(w * k), axis=-1))


def shape(shaper: Shaper, t, signal) -> np.ndarray:
    """Convolve a sampled reference with the impulses: ``y(t) = Σ A_i r(t − t_i)``.

    Parameters
    ----------
    t : array (K,)
        Increasing sample times [s] (any spacing), starting at 0.
    signal : array (K,) or (n, K)
        The reference ``r`` on ``t``; ``r(t < 0) = r(0)``, linear between samples, held after.

    Returns
    -------
    ndarray, the shape of ``signal``
        ``y`` on ``t``.
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(signal, dtype=float)
    if t.ndim != 1 or r.shape[-1:] != t.shape or r.ndim > 2:
        raise ValueError("signal must be (len(t),) or (n, len(t)) for a 1-D time grid t")
    rows = np.atleast_2d(r)
    y = np.zeros_like(rows)
    for a, ti in zip(shaper.amplitudes, shaper.times, strict=True):
        y += a * np.array([np.interp(t - ti, t, row) for row in rows])
    return y.reshape(r.shape)


def s_curve(t, start, end, T: float, rounding: float) -> np.ndarray:
    """Jerk-limited ("S-") ramp of the converter from ``start`` to ``end``.

    The linear ramp ``L(t) = start + Δ clip(t/T, 0, 1)``, ``Δ = end − start``, averaged over
    the trailing window ``[t − τ, t]`` of width ``τ = rounding`` (``0 ≤ τ ≤ T``):
    ``S(t) = (1/τ) ∫ L(s) ds``. In closed form, ``S = start + Δ p(t)`` with

        p = 0                          t ≤ 0
        p = t² / (2Tτ)                 0 ≤ t ≤ τ
        p = (t − τ/2) / T              τ ≤ t ≤ T
        p = 1 − (T + τ − t)² / (2Tτ)   T ≤ t ≤ T + τ
        p = 1                          t ≥ T + τ

    C¹, zero slope at ``0`` and ``T + τ``, the linear ramp's slope ``Δ/T`` in between,
    symmetric about ``(T + τ)/2``; ``τ = 0`` is the linear ramp exactly.

    Parameters
    ----------
    t : array (K,)
        Times [s].
    start, end : float or array (n,)
        Initial and final values.

    Returns
    -------
    ndarray (K,) or (n, K)
    """
    if not T > 0 or not 0 <= rounding <= T:
        raise ValueError(f"need T > 0 and 0 <= rounding <= T, got T={T}, rounding={rounding}")
    t = np.asarray(t, dtype=float)
    if rounding == 0:
        p = np.clip(t / T, 0.0, 1.0)
    else:
        tau, tc = rounding, np.clip(t, 0.0, T + rounding)
        p = np.where(tc <= tau, tc**2 / (2 * T * tau), (tc - tau / 2) / T)
        p = np.where(tc >= T, 1 - (T + tau - tc) ** 2 / (2 * T * tau), p)
    s = np.asarray(start, dtype=float)
    d = np.asarray(end, dtype=float) - s
    return s.reshape(s.shape + (1,) * p.ndim) + np.multiply.outer(d, p)


def pendulum_frequency(rope_length, g: float) -> np.ndarray:
    """Natural frequency of a load on a rope of length ``u`` [m]: ``ω = √(g/u)`` [rad/s]."""
    u = np.asarray(rope_length, dtype=float)
    if np.any(u <= 0) or not g > 0:
        raise ValueError("rope length and g must be positive")
    return np.sqrt(g / u)
