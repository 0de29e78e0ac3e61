"""The receding-horizon OCP of ``mpc:`` for a controller: the crane statement in the
receding-horizon role (:mod:`.horizon`) with the controller's transcription."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem import Setup
from ..problem.mpc_schema import Mpc
from ..transcription import OCP, Collocation, Guess, MultipleShooting
from .blocks import RATES
from .horizon import RecedingHorizon, check_intervals
from .parameters import Fields
from .statement import Statement, crane_statement


def build_horizon_ocp(
    setup: Setup,
    settings_: Mpc,
    horizon: float,
    solver: str,
    track_frequencies: bool = True,
    sway_reference: bool = False,
) -> HorizonOCP:
    """The receding-horizon OCP of ``mpc:`` (:mod:`.horizon`) on ``setup``'s model, for the
    controller ``solver``: ``"ipopt"`` (collocation, degree ``mpc.degree``, implicit
    dynamics) or ``"rti"`` (multiple shooting with one RK4 step per interval, ``h`` the
    sample time, checked; the least squares of the same cost terms)."""
    N = check_intervals(settings_, horizon, solver)
    role = RecedingHorizon(settings_, float(horizon), N, track_frequencies, sway_reference)
    statement = crane_statement(setup, role, implicit=solver != "rti")
    if solver == "rti":
        method = MultipleShooting(N=N, substeps=1)
    else:
        method = Collocation(N=N, degree=int(settings_.degree), scheme="radau")
    return HorizonOCP(statement, method, role)


@dataclass(frozen=True, eq=False)
class HorizonOCP:
    """The receding-horizon OCP with its transcription method and knot grid."""

    statement: Statement
    method: Collocation | MultipleShooting
    role: RecedingHorizon

    @property
    def ocp(self) -> OCP:
        return self.statement.ocp

    @property
    def fields(self) -> Fields:
        return self.statement.variables.fields

    @property
    def N(self) -> int:
        return self.role.N

    @property
    def horizon(self) -> float:
        return self.role.horizon

    @property
    def h(self) -> float:
        """Interval length [s]."""
        return self.role.horizon / self.role.N

    @property
    def sway_reference(self) -> bool:
        return self.role.sway_reference

    def parameters(self, p, X_init, d, knots) -> np.ndarray:
        """``P`` from model parameters, the initial ``(x, f)``, ``d`` and the knots
        ``(signals, N+1)`` (:data:`.horizon.TRACKED`, then the planned sway's)."""
        names = [n for n in self.fields.names if n.startswith("ref_")]
        knots = np.asarray(knots, dtype=float).reshape(len(names), self.N + 1)
        refs = dict(zip(names, knots, strict=True))
        return self.fields.pack({"p": p, "X_init": X_init, "d": d, **refs})

    def initial_guess(self, X_init: np.ndarray, coords) -> Guess:
        """A constant guess at the initial state (a cold start), the clock on the grid."""
        Y0 = coords.from_model(X_init)
        t = np.linspace(0, self.horizon, self.N + 1)
        x = np.vstack([np.tile(Y0[:, None], (1, t.size)), t])
        return Guess(x=x, u=np.zeros((len(RATES) + 1, self.N)))
