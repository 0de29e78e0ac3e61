import warnings
from pathlib import Path

import numpy as np
import pytest

from cranectl.model import build_model
from cranectl.problem import load_problem, parameter_vector

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper_startup.yaml"


def paper_problem(*overrides: str):
    """The paper's problem with overrides (the λ-mismatch warning is expected and silenced)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_problem(PAPER, list(overrides))


@pytest.fixture(scope="session")
def paper():
    return paper_problem()


@pytest.fixture(scope="session")
def baseline(paper):
    from cranectl.simulation import simulate

    return simulate(paper)


def model_and_p(problem):
    return build_model(problem.model), parameter_vector(problem)


def state(**kw) -> np.ndarray:
    """A 12-vector state from named coordinates/velocities (others zero)."""
    from cranectl.model import STATES

    x = np.zeros(12)
    for k, v in kw.items():
        x[STATES.index(k)] = v
    return x


def pytest_addoption(parser):
    parser.addoption(
        "--runslow", action="store_true", help="also run the cases marked slow (CI does)"
    )


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        # The long cases first: with two processes taking one case at a time (the README's
        # `-n 2 --dist load --maxschedchunk 1`) the short ones then fill in around them,
        # instead of one long case starting last while the other process idles.
        items.sort(key=lambda item: "slow" not in item.keywords)
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow (the README's test command does)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
