"""The Dask engine: problems travel as data, a task that kills its worker twice fails (and
the others finish), the progress bar, and a scheduler that does not answer is bad input."""

import io
import os
import signal

import pytest
from conftest import PAPER, paper_problem

from cranectl.cli.console import ProgressBar
from cranectl.errors import ProblemError
from cranectl.studies.engine import (
    EngineOptions,
    ProblemSource,
    TaskFailure,
    fingerprint,
    run_tasks,
    worker_cached,
)


def square_or_die(x: int) -> int:
    """A task: ``x * x``, except that ``x < 0`` kills the worker process running it."""
    if x < 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return x * x


def test_problem_source_gives_the_same_problem_without_the_file():
    source = ProblemSource.from_file(PAPER, ["crane.m=2500"])
    assert source.load() == paper_problem("crane.m=2500")
    assert source.load(["initial.u0=22"]) == paper_problem("crane.m=2500", "initial.u0=22")
    assert source.key == fingerprint(paper_problem("crane.m=2500"))
    assert source.key != fingerprint(paper_problem())


def test_worker_cache_builds_once_per_key():
    built = []
    for key in ("a", "b", "a", "a"):
        worker_cached("test", key, lambda k=key: built.append(k) or k)
    assert built == ["a", "b"]


def test_task_that_kills_its_worker_twice_is_failed_and_the_others_finish():
    outcomes = {}
    tasks = {x: (x,) for x in (2, -1, 3)}
    run_tasks(square_or_die, tasks, outcomes.__setitem__, EngineOptions(jobs=2))
    assert outcomes[2] == 4 and outcomes[3] == 9
    failed = outcomes[-1]
    assert isinstance(failed, TaskFailure)
    assert "crashed its worker 2 times" in failed.reason


def test_results_may_submit_further_tasks_that_start_from_them():
    """A chain 1 -> 1 + 1 -> ...: each task's argument is its predecessor's result."""
    outcomes = {}

    def chained(key, value):
        outcomes[key] = value
        return {key + 1: (value + 1,)} if key < 3 else None

    run_tasks(square_or_die, {0: (1,)}, chained, EngineOptions(jobs=1))
    assert outcomes == {0: 1, 1: 4, 2: 25, 3: 676}


def test_unreachable_scheduler_is_bad_input_naming_the_option():
    with pytest.raises(ProblemError, match="--scheduler"):
        options = EngineOptions(scheduler="tcp://127.0.0.1:9", timeout=2)
        run_tasks(square_or_die, {1: (1,)}, print, options)


def test_progress_bar_counts_failures_and_reused_points():
    stream = io.StringIO()
    bar = ProgressBar(4, stream)
    bar.update(reused=True)
    bar.update(failed=True, note="startup infeasible")
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("[######") and "1/4" in lines[0]
    assert "2/4, 1 failed, ETA" in lines[1] and lines[1].endswith("startup infeasible")
