"""The control model against the full model, on one program: what ``cranectl check`` reports.

Both models run the same converter references from the same state (the control model's by
:func:`~cranectl.problem.bind` on it), each with IDAS (:class:`~cranectl.simulation.Simulator`
takes either model); the deviations are the largest over the run, the eigenvalues those of the
control model's Jacobian at every output time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem import Problem, Setup, bind
from ..simulation import Simulator, SupplyProgram, simulator_for
from ..simulation.programs import linear_ramp
from ..transcription.shooting import RK4_REAL_LIMIT

#: Signals compared, with the unit they are reported in (scale from SI).
COMPARED = {"nu_r": (1e3, "mrad"), "nu_t": (1e3, "mrad"), "M_el1": (1e-3, "kN·m")}


@dataclass(frozen=True)
class Agreement:
    """Largest deviations of the control model from the full model over one run.

    Attributes
    ----------
    deviation, span
        Per signal of :data:`COMPARED`: max |control − full| and the full model's range
        (peak to peak), in SI units.
    largest_eigenvalue
        max |λ| of ``∂f/∂x`` of the control model along its run [1/s].
    what
        The program, for the report.
    """

    deviation: dict[str, float]
    span: dict[str, float]
    largest_eigenvalue: float
    what: str

    @property
    def rk4_step_limit(self) -> float:
        """RK4's stability limit on the negative real axis at that |λ| [s]."""
        return RK4_REAL_LIMIT / self.largest_eigenvalue

    def lines(self) -> list[str]:
        """The report, one line per quantity."""
        out = [f"control model vs full model ({self.what}):"]
        for name, (scale, unit) in COMPARED.items():
            dev, span = scale * self.deviation[name], scale * self.span[name]
            out.append(f"  max |Δ{name}| {dev:10.3g} {unit:5s} (full model's range {span:.3g})")
        out.append(
            f"  largest |λ| of the control model {self.largest_eigenvalue:.3g} 1/s "
            f"(RK4 stable for steps up to {self.rk4_step_limit:.3g} s)"
        )
        return out


def compare_models(setup: Setup, program: SupplyProgram, grid: np.ndarray, what: str) -> Agreement:
    """Run ``program`` on both models (see the module docstring)."""
    full = simulator_for(setup, grid, slip_compensation=False).run(setup.x0, setup.p, program)
    on_control = bind(setup.problem, model="control")
    control = on_control.model
    sim = Simulator(control, grid, "idas", 1e-8, 1e-10)
    reduced = sim.run(on_control.x0, setup.p, program)
    deviation = {n: float(np.max(np.abs(full[n] - reduced[n]))) for n in COMPARED}
    span = {n: float(np.ptp(full[n])) for n in COMPARED}
    states = np.vstack([reduced[n] for n in control.state_names])
    refs = np.vstack([reduced["f1"], reduced["f2"]])
    jac = control.jacobian.map(grid.size)
    A = np.array(jac(states, refs, setup.p)).reshape(control.nx, control.nx, -1, order="F")
    lam = max(float(np.max(np.abs(np.linalg.eigvals(A[:, :, k])))) for k in range(grid.size))
    return Agreement(deviation, span, lam, what)


def ramp_agreement(problem: Problem, dt: float = 0.02) -> Agreement:
    """The problem's linear-ramp manoeuvre over ``optimal.final_time`` (else 20 s), plus
    10 s with the references held, on an output grid of ``dt``."""
    setup = bind(problem)
    T = problem.optimal.final_time if problem.optimal is not None else 20.0
    n = int(round((T + 10.0) / dt))
    grid = np.linspace(0.0, n * dt, n + 1)
    f = linear_ramp(problem, setup.f0, grid, T)
    what = f"linear converter ramps over {T:g} s, then held 10 s"
    return compare_models(setup, SupplyProgram.from_samples(grid, f), grid, what)
