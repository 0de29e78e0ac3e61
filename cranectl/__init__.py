"""cranectl: dynamics and optimal control of boom cranes (slewing and hoisting), on CasADi.

The public API::

    problem = load_problem("problems/paper_startup.yaml", ["crane.m=3000"])
    baseline = simulate(problem)                 # direct-on-line start-up -> Trajectory
    metrics = compute_metrics(baseline)
    result = optimize(problem)                   # OCP + IDAS re-simulation -> OptimalResult
    comparison = compare(problem)                # DOL vs linear ramp vs optimal
"""

from .compare import Comparison, compare
from .errors import CraneError
from .metrics import compute_metrics
from .model import CraneModel, build_model
from .optimal import OptimalResult, Optimizer, optimize
from .problem import Problem, load_problem
from .simulate import simulate
from .trajectory import Trajectory

__all__ = [
    "Comparison",
    "CraneError",
    "CraneModel",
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
