"""The load's sway modes, identified on the linearised model (what a sway test measures).

At a steady motion ``x_s`` (column slewing at Ω, rope paying out, supply frequencies held)
the model linearised in the state, ``δẋ = A δx`` with ``A = ∂f/∂x (x_s, f_s, p)``, has the
eigenvalues ``λ = −ζω ± iω√(1−ζ²)``. The load modes are the complex pairs near the pendulum
``√(g/u)``: everything the full model couples to the load is in ``A``, the Coriolis split
(``2Ω`` mixes radial and tangential sway), the rope's Rayleigh damping
(``ζ = b / (2 m u √(g u))`` for the pendulum alone) and the drive: with a V/f converter the
Kloss curve's slope ``∂M/∂φ̇`` ties the column to the load, so the tangential swing the
slewing drive excites decays much faster than the radial one. A sway test on the real crane
(let the load swing with the drive holding its frequency, read period and decay) measures the
same two numbers. The drive decides the mode: on plain V/f the slope damps it (ζ ≈ 0.48
on the paper's crane), slip compensation flattens the slope (ζ ≈ 0.19) and a speed loop holds
the motor speed, the column swinging on the transmission spring (ζ ≈ 0.12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import equilibrium
from .functions import CraneModel

#: Load modes are sought with natural frequencies in this band around √(g/u).
BAND = (0.5, 1.5)


@dataclass(frozen=True)
class SwayMode:
    """One load mode of the linearised crane.

    Attributes
    ----------
    rope_length : float
        ``u`` of the design state [m].
    slew_speed : float
        Column speed ``Ω`` of the design state [rad/s].
    frequency : float
        Natural frequency ``ω = |λ|`` [rad/s].
    damping_ratio : float
        ``ζ = −Re λ / |λ|`` [-].
    tangential_share : float
        ``|δν_t| / (|δν_r| + |δν_t|)`` in the mode shape [-]: 1 is a purely tangential swing.
    pendulum_frequency : float
        ``√(g/u)`` [rad/s], for comparison.
    shape : ndarray (nx,) complex or None
        The eigenvector (mode shape in the state), ``δx(t) = Re(shape e^{λt})``.
    """

    rope_length: float
    slew_speed: float
    frequency: float
    damping_ratio: float
    tangential_share: float
    pendulum_frequency: float
    shape: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def damped_frequency(self) -> float:
        """``ω_d = ω √(1 − ζ²)`` [rad/s]: the swing's observed angular frequency."""
        return self.frequency * math.sqrt(1.0 - self.damping_ratio**2)


def _jacobian(model: CraneModel, p, x_s, f_supply, compensation) -> np.ndarray:
    r"""``A`` at the steady motion ``x_s``; with slip compensation the converters' filter
    states ``Δf`` join the state (:class:`~.drives.SlipCompensation`):
    ``ẋ = f(x, f_ref + Δf)``, ``τ_c Δḟ = K s_n f_n M(x, f_ref + Δf)/(i η M_n) − Δf``, with the
    references ``f_ref = f_s − Δf_ss`` that supply ``f_s`` in the steady motion."""
    x = ca.SX.sym("x", model.nx)
    if not any(c is not None for c in compensation):
        return np.array(ca.Function("A", [x], [ca.jacobian(model.f(x, f_supply, p), x)])(x_s))
    tau_s = np.array(model.drive_torques(x_s, f_supply, p)).ravel()
    df = ca.SX.sym("df", 2)
    df_s = np.array([0.0 if c is None else c.rate(0.0, t) * c.time_constant
                     for c, t in zip(compensation, tau_s, strict=True)])  # fmt: skip
    supply = f_supply - df_s + df
    tau = ca.vertsplit(model.drive_torques(x, supply, p))
    rates = [0 * df[k] if c is None else c.rate(df[k], tau[k]) for k, c in enumerate(compensation)]
    X = ca.vertcat(x, df)
    rhs = ca.vertcat(model.f(x, supply, p), *rates)
    return np.array(ca.Function("A", [X], [ca.jacobian(rhs, X)])(np.concatenate([x_s, df_s])))


def load_modes(
    model: CraneModel, p: np.ndarray, u: float, f_supply, compensation=(None, None)
) -> list[SwayMode]:
    """Every load mode at the steady motion with rope length ``u`` and supply ``f_supply``.

    ``compensation``: the converters' slip compensation (:class:`~.drives.SlipCompensation`
    or None per motor), whose filters then take part in the mode. A speed-controlled motor's
    loop is part of the model (its states are in ``model.f``). Returns the complex
    eigenvalue pairs of ``A`` with ``|λ|`` in :data:`BAND` times ``√(g/u)``, most tangential
    first.
    """
    f_supply = np.asarray(f_supply, dtype=float)
    st = equilibrium.steady_motion(model, p, float(u), f_supply)
    names = model.state_names
    A = _jacobian(model, p, st.x, f_supply, tuple(compensation))
    lam, vec = np.linalg.eig(A)
    pd = dict(zip(model.parameter_names, p, strict=True))
    g, z, x_load = pd["g"], pd["z"], st.x[names.index("x")]
    omega_p = math.sqrt(g / u)
    modes = []
    for k in np.nonzero(lam.imag > 0)[0]:
        w = abs(lam[k])
        if not BAND[0] * omega_p <= w <= BAND[1] * omega_p:
            continue
        v = vec[:, k]
        # ν_t = √(z x)(φ − ψ)/u and ν_r = (x − z)/u, linearised about the steady motion
        tangential = abs(math.sqrt(z * x_load) * (v[names.index("phi")] - v[names.index("psi")]))
        radial = abs(v[names.index("x")])
        modes.append(
            SwayMode(
                rope_length=float(u),
                slew_speed=st.slew_speed,
                frequency=float(w),
                damping_ratio=float(-lam[k].real / w),
                tangential_share=float(tangential / (tangential + radial)),
                pendulum_frequency=omega_p,
                shape=v,
            )
        )
    return sorted(modes, key=lambda m: -m.tangential_share)


def sway_mode(
    model: CraneModel, p: np.ndarray, u: float, f_supply, compensation=(None, None)
) -> SwayMode:
    """The tangential load mode at ``(u, f_supply)``: the one the slewing drive excites
    (``compensation`` as in :func:`load_modes`).

    Raises
    ------
    ValueError
        If the linearised model has no oscillatory load mode there (overdamped load).
    """
    modes = load_modes(model, p, u, f_supply, compensation)
    if not modes:
        raise ValueError(f"no oscillatory load mode near √(g/u) at u = {u:.4g} m")
    return modes[0]
