"""``bind(problem)``: the model, its parameters and the initial state, built in one place.

Every study and command unpacks a problem through :func:`bind` instead of building the
model, the parameter vector and the initial state itself.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..model import CraneModel, build_model, drives, equilibrium
from ..model.options import ModelOptions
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
        The model for ``problem.model`` (built once per process).
    p
        Numeric model parameters ``p`` (in the order of ``model.parameter_names``).
    x0
        Initial state (12,) from ``problem.initial``.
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
        """Initial state with the converter references, ``(x0, f1(0), f2(0))`` (14,)."""
        return np.concatenate([self.x0, self.f0])

    @property
    def rated_frequencies(self) -> np.ndarray:
        """``(f_n1, f_n2)`` [Hz]."""
        return rated_frequencies(self.problem)


def bind(problem: Problem) -> Setup:
    """Build (or fetch from the per-process caches) everything a study needs."""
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
        x0 = np.zeros(12)
        x0[[0, 1, 4, 5]] = [c.M0 / c.C1, c.n * u0 / c.r, c.z, u0]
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
    """Converter references [Hz] at which the motors deliver ``torques`` at ``speeds``."""
    motors = (problem.motors.slew, problem.motors.hoist)
    return np.array(
        [
            float(drives.supply_frequency(M, w, motor_parameters(m)))
            for M, w, m in zip(torques, speeds, motors, strict=True)
        ]
    )
