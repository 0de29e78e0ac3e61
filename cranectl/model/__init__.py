"""The crane model: energies, Lagrange's equations, drives, wind, CasADi Functions, equilibria.

Plain numbers and option records in, CasADi Functions out; this layer knows no problem
file, integrator or optimiser. :mod:`.protocol` is what every model offers (named layout,
Functions); :class:`CraneModel` (:func:`build_model`) is the full model implementing it.
"""

from .functions import OUTPUTS, PARAMETERS, STATES, CraneModel, build_model
from .options import ModelOptions
from .protocol import CraneModelProtocol, NamedView, Names

__all__ = [
    "OUTPUTS",
    "PARAMETERS",
    "STATES",
    "CraneModel",
    "CraneModelProtocol",
    "ModelOptions",
    "NamedView",
    "Names",
    "build_model",
]
