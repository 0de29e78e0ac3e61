"""``bind(problem, model=...)``: the model, its parameters and the initial state, built in one
place.

Every study and command unpacks a problem through :func:`bind` instead of building the
model, the parameter vector and the initial state itself. ``model`` names the model the
Setup is on (``"full"``, the default, or ``"control"``, the reduced model of
:mod:`cranectl.model.reduced`); the initial state is in that model's layout, so no caller
converts a full-model state by hand.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemError
from ..model import CraneModel, build_model, drives, equilibrium
from ..model.options import ModelOptions
from ..model.reduced import build_reduced_model
from .parameters import motor_parameters, parameter_vector
from .schema import Problem


@dataclass(frozen=True, eq=False)
class Setup:
    """A problem bound to its model.

    Attributes
    ----------
    problem
        The validated problem.
    model
        The model for ``problem.model`` (built once per process): the full model, or the
        reduced (control) model (``bind(problem, model="control")``).
    p
        Numeric model parameters ``p`` (in the order of ``model.parameter_names``; the same
        for both models).
    x0
        Initial state from ``problem.initial``, in ``model``'s layout (``model.nx``).
    f0
        Converter references at t = 0 [Hz] (2,): the rated frequencies in steady motion,
        else the references whose Kloss torques hold the elastic torques, ``M_i = −M_el,i``
        (so no drive is jerked at t = 0).
    """

    problem: Problem
    model: CraneModel
    p: np.ndarray
    x0: np.ndarray
    f0: np.ndarray

    @property
    def X_init(self) -> np.ndarray:
        """Initial state with the converter references, ``(x0, f1(0), f2(0))``."""
        return np.concatenate([self.x0, self.f0])

    @property
    def rated_frequencies(self) -> np.ndarray:
        """``(f_n1, f_n2)`` [Hz]."""
        return rated_frequencies(self.problem)


#: The models a problem binds to, by :attr:`CraneModel.kind` (``optimal.model``'s values).
MODELS = ("full", "control")


def bind(problem: Problem, model: str = "full") -> Setup:
    """Build (or fetch from the per-process caches) everything a study needs, on ``model``
    (:data:`MODELS`): the full model, or the reduced one with the full model's initial state
    in its layout (:attr:`~cranectl.model.reduced.ReducedModel.from_full`) and the same
    references."""
    if model not in MODELS:
        raise ProblemError("optimal.model", f"is {model!r}; expected one of {MODELS}")
    full = _bind_full(problem)
    if model == "full":
        return full
    reduced = build_reduced_model(problem.model)
    x0 = np.asarray(reduced.from_full(full.x0, full.p), dtype=float).ravel()
    return Setup(problem, reduced, full.p, x0, full.f0)


def _bind_full(problem: Problem) -> Setup:
    model = build_model(problem.model)
    p = parameter_vector(problem)
    x0 = initial_state(problem)
    if problem.initial.state == "steady":
        f0 = rated_frequencies(problem)
    else:
        y = model.output(np.array(model.outputs(x0, np.zeros(model.nu), p)).ravel())
        speeds = model.state(x0)[["alpha_dot", "beta_dot"]]  # the mechanism axes
        f0 = references_for(problem, [-y.M_el1, -y.M_el2], speeds)
    return Setup(problem, model, p, x0, f0)


def rated_frequencies(problem: Problem) -> np.ndarray:
    """``(f_n1, f_n2)`` [Hz]."""
    return np.array([problem.motors.slew.f_n, problem.motors.hoist.f_n], dtype=float)


def initial_state(problem: Problem) -> np.ndarray:
    """Initial state from ``problem.initial`` (see :class:`cranectl.problem.schema.Initial`).

    'paper' is eq. (36) as printed (with ``u0``); 'static' and 'steady' are the model's
    equilibria, solved once per crane and process.
    """
    c, u0 = problem.crane, problem.initial.u0
    if problem.initial.state == "paper":
        model = build_model(problem.model)
        x0 = model.pack_state(alpha=c.M0 / c.C1, beta=c.n * u0 / c.r, x=c.z, u=u0)
        if model.drive_state_names:  # a speed loop holds what the V/f reference would
            p = parameter_vector(problem)
            y = model.output(np.array(model.outputs(x0, np.zeros(model.nu), p)).ravel())
            held = model.holding_drive_states([-y.M_el1, -y.M_el2], p)
            values = dict(zip(model.state_names, x0, strict=True))
            values.update(zip(model.drive_state_names, held, strict=True))
            x0 = model.pack_state(values)
        return x0
    f_n = tuple(rated_frequencies(problem))
    p = tuple(parameter_vector(problem))
    return _equilibrium(problem.model, p, u0, problem.initial.state, f_n).x.copy()


@functools.lru_cache(maxsize=64)
def _equilibrium(
    options: ModelOptions, p: tuple, u0: float, state: str, f_n: tuple
) -> equilibrium.SteadyMotion:
    model = build_model(options)
    if state == "static":
        return equilibrium.rest(model, np.array(p), u0)
    return equilibrium.steady_motion(model, np.array(p), u0, list(f_n))


def steady_initial_motion(problem: Problem) -> equilibrium.SteadyMotion:
    """The equilibrium behind a 'static' or 'steady' initial state (cached)."""
    p = tuple(parameter_vector(problem))
    f_n = tuple(rated_frequencies(problem))
    return _equilibrium(problem.model, p, problem.initial.u0, problem.initial.state, f_n)


def references_for(problem: Problem, torques, speeds) -> np.ndarray:
    """Converter references [Hz] at which the motors deliver ``torques`` at ``speeds`` (a
    speed loop's: the speed itself, in the converter's Hz)."""
    motors = (problem.motors.slew, problem.motors.hoist)
    return np.array(
        [
            float(drives.supply_frequency(M, w, motor_parameters(m)))
            if m.control == "vf"
            else float(w * m.i * m.f_n / m.omega_0)  # a speed loop: the speed it runs at
            for M, w, m in zip(torques, speeds, motors, strict=True)
        ]
    )


def under_references(setup: Setup, f0: np.ndarray) -> Setup:
    """The crane of ``setup`` started under the converter references ``f0`` of another crane
    (the shared commands of a robust start-up, the nominal commands of a robustness run).

    A crane at rest whose V/f slewing motor differs from the one ``f0`` was set for (another
    rotor resistance) is not held by ``f0``: its motor delivers the holding torque
    ``M = −M_el1`` only at another slip speed. Its own consistent initial state is then the
    slow steady creep at which it does, ``i ω = ω₀ f₀/f_n − δ Δω_cr`` with
    ``δ = μ/(1 + √(1 − μ²))``, ``μ = M/(i η M_cr)`` (drive, column and load turning at ω,
    everything else as in ``setup.x0``); for a crane whose motor ``f0`` holds already (another
    rope or load) ω = 0 and nothing changes.
    """
    model, x0 = setup.model, setup.x0
    out = dataclasses.replace(setup, f0=np.asarray(f0, dtype=float))
    s = model.state(x0)
    if setup.problem.motors.slew.control != "vf" or abs(s.alpha_dot) > 0 or abs(s.phi_dot) > 0:
        return out  # a speed loop holds any crane at its reference; a moving crane: as given
    d = motor_parameters(setup.problem.motors.slew)
    y = model.output(np.array(model.outputs(x0, np.zeros(model.nu), setup.p)).ravel())
    mu = -y.M_el1 / (d["i"] * d["eta"] * d["M_cr"])
    delta = mu / (1 + np.sqrt(1 - mu**2))
    f_slew = model.input(np.asarray(f0, dtype=float)).f1
    omega = (d["omega_0"] * f_slew / d["f_n"] - delta * d["domega_cr"]) / d["i"]
    values = dict(zip(model.state_names, x0, strict=True))
    values.update(alpha_dot=omega, phi_dot=omega, psi_dot=omega)
    return dataclasses.replace(out, x0=model.pack_state(values))
