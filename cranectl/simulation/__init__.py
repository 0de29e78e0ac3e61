"""Simulation: programs (direct-on-line, ramps), the IDAS/CVODES simulator, trajectories.

Layer rule: may import :mod:`cranectl.problem`, :mod:`cranectl.model` and the leaf modules.
"""

from . import baselines  # noqa: F401  (registers the built-in strategies)
from .programs import SupplyProgram, TorqueProgram
from .run import output_grid, run_program, simulate, simulator_for, with_steady
from .simulator import INTEGRATORS, Simulator
from .trajectory import Trajectory

__all__ = [
    "INTEGRATORS",
    "Simulator",
    "SupplyProgram",
    "TorqueProgram",
    "Trajectory",
    "output_grid",
    "run_program",
    "simulate",
    "simulator_for",
    "with_steady",
]
