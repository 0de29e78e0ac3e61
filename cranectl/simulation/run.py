"""Run helpers: a bound problem, a program and a grid in; a trajectory with its steady
reference out. Every study simulates through these, so the integrator settings of the
problem file (``simulation.method``, ``rtol``, ``atol``) are honoured in one place.
"""

from __future__ import annotations

import numpy as np

from ..problem import Problem, Setup, bind
from .programs import SupplyProgram
from .simulator import Simulator
from .steady import steady_reference
from .trajectory import Trajectory


def output_grid(problem: Problem, t_end: float | None = None) -> np.ndarray:
    """Output times ``0, dt, ..., t_end`` from the problem file."""
    t_end = problem.simulation.t_end if t_end is None else t_end
    n = int(round(t_end / problem.simulation.dt))
    return np.linspace(0.0, n * problem.simulation.dt, n + 1)


def simulator_for(
    setup: Setup,
    grid: np.ndarray,
    method: str | None = None,
    compile: bool = False,
    slip_compensation: bool | None = None,
    compile_outputs: bool = False,
) -> Simulator:
    """The problem's integrator (``simulation.method`` unless ``method``) on ``grid``.

    ``slip_compensation``: ``None`` uses the motors' ``slip_compensation`` gains from the
    file, ``False`` turns compensation off (commands that are supply frequencies already,
    such as the optimal references), ``True`` turns it on with the file's gain or, where
    that is 0, full compensation (gain 1). ``compile_outputs``: the output signals by
    compiled code from the disk cache (:class:`~.simulator.Simulator`).
    """
    s = setup.problem.simulation
    motors = (setup.problem.motors.slew, setup.problem.motors.hoist)
    if slip_compensation is None:
        compensation = tuple(m.compensation() for m in motors)
    elif slip_compensation:
        compensation = tuple(m.compensation(m.slip_compensation or 1.0) for m in motors)
    else:
        compensation = (None, None)
    # Slip compensation is a V/f converter's: a speed loop has no slip to compensate.
    compensation = tuple(
        c if m.control == "vf" else None for c, m in zip(compensation, motors, strict=True)
    )
    return Simulator(
        setup.model, grid, method or s.method, s.rtol, s.atol,
        compile=compile, compensation=compensation, compile_outputs=compile_outputs,
    )  # fmt: skip


def with_steady(
    tr: Trajectory, setup: Setup, d: np.ndarray | None = None, f_end: np.ndarray | None = None
) -> Trajectory:
    """``tr`` with the model's steady motion at its final rope length and references
    (``f_end``: other references [Hz], e.g. a closed loop's mean over its last seconds),
    under the steady disturbance ``d`` (None: calm; see
    :func:`~.steady.steady_reference`)."""
    if f_end is None:
        f_end = np.array([tr["f1"][-1], tr["f2"][-1]])
    return tr.with_steady(steady_reference(setup.model, setup.p, tr["u"][-1], f_end, d))


def run_program(
    setup: Setup,
    program: SupplyProgram,
    grid: np.ndarray,
    x0: np.ndarray | None = None,
    simulator: Simulator | None = None,
) -> Trajectory:
    """Simulate ``program`` from ``x0`` (default the problem's initial state) on ``grid``,
    with the steady reference attached."""
    sim = simulator if simulator is not None else simulator_for(setup, grid)
    tr = sim.run(setup.x0 if x0 is None else x0, setup.p, program)
    return with_steady(tr, setup)


def simulate(
    problem: Problem,
    supply: SupplyProgram | None = None,
    *,
    method: str | None = None,
    t_end: float | None = None,
    x0: np.ndarray | None = None,
) -> Trajectory:
    """Simulate a problem; by default its direct-on-line start-up over ``simulation.t_end``.

    Parameters
    ----------
    problem
        Validated problem.
    supply
        Supply-frequency program on the output grid (default: direct-on-line).
    method
        Overrides ``simulation.method``.
    t_end
        Overrides ``simulation.t_end``.
    x0
        Initial state (default: from ``problem.initial``).

    Raises
    ------
    IntegrationError
        If the integrator fails; the message names the time and what to look at.
    """
    setup = bind(problem)
    grid = output_grid(problem, t_end)
    if supply is None:
        supply = SupplyProgram.constant(setup.rated_frequencies, len(grid) - 1)
    return run_program(setup, supply, grid, x0, simulator_for(setup, grid, method))
