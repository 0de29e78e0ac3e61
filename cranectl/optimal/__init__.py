"""The crane's optimal control problem: the blocks it shares with the MPC, named
parameters, statement, guess, and the :class:`Optimizer` that solves it and re-simulates
its commands. Structure (:class:`CraneOCP`) is built once; a crane's numbers
(:class:`CraneNumbers`) change without a rebuild.

Layer rule: may import :mod:`cranectl.transcription`, :mod:`cranectl.analysis` and below.
"""

from .optimizer import (
    CRANE_WARM_START,
    OptimalResult,
    Optimizer,
    WarmStart,
    commands_csv,
    controls_csv,
    optimize,
    resimulate,
)
from .statement import CraneNumbers, CraneOCP, build_crane_ocp, hold_duration

__all__ = [
    "CRANE_WARM_START",
    "CraneNumbers",
    "CraneOCP",
    "OptimalResult",
    "Optimizer",
    "WarmStart",
    "build_crane_ocp",
    "commands_csv",
    "controls_csv",
    "hold_duration",
    "optimize",
    "resimulate",
]
