"""cranectl: dynamics and optimal control of boom cranes (slewing and hoisting), on CasADi.

The public API::

    problem = load_problem("problems/paper_startup.yaml", ["crane.m=3000"])
    baseline = simulate(problem)                 # direct-on-line start-up -> Trajectory
    metrics = compute_metrics(baseline)
    result = optimize(problem)                   # OCP + IDAS re-simulation -> OptimalResult
    comparison = compare(problem)                # DOL vs linear ramp vs optimal

The subpackages are the layers (README, "Architecture"); every import points down:
``cli -> studies -> control -> optimal -> transcription -> analysis -> simulation -> problem
-> model``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names, for type checkers and IDEs; at run time they load lazily
    from .analysis.metrics import compute_metrics
    from .errors import CraneError
    from .model import CraneModel, build_model
    from .optimal import OptimalResult, Optimizer, optimize
    from .problem import Problem, load_problem
    from .simulation import Trajectory, simulate
    from .studies import Comparison, compare
    from .studies.library.read import Library

#: Public name -> the module that defines it. Imported on first use, so that
#: ``cranectl --version`` and the command line's Ctrl-C handler are up before CasADi loads.
_EXPORTS = {
    "compute_metrics": ".analysis.metrics",
    "CraneError": ".errors",
    "CraneModel": ".model",
    "build_model": ".model",
    "OptimalResult": ".optimal",
    "Optimizer": ".optimal",
    "optimize": ".optimal",
    "Problem": ".problem",
    "load_problem": ".problem",
    "Trajectory": ".simulation",
    "simulate": ".simulation",
    "Comparison": ".studies",
    "compare": ".studies",
    "Library": ".studies.library.read",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cranectl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


__version__ = "0.2.0"

__all__ = [
    "Comparison",
    "CraneError",
    "CraneModel",
    "Library",
    "OptimalResult",
    "Optimizer",
    "Problem",
    "Trajectory",
    "build_model",
    "compare",
    "compute_metrics",
    "load_problem",
    "optimize",
    "simulate",
]
