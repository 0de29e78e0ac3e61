"""The Dask engine: problems travel as data, a task that kills its worker twice fails (and
the others finish), a setup runs on every worker before its tasks, the progress bar, and a
scheduler that does not answer is bad input."""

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


def remember_setup(tag: str, rank: int, size: int) -> None:
    """A worker's setup: its pid kept in the worker cache under ``tag``."""
    assert 0 <= rank < size == 2
    worker_cached("test-setup", tag, os.getpid)


def setup_ran_here(tag: str) -> bool:
    """A task: whether this worker process ran the setup of ``tag`` before it."""
    return worker_cached("test-setup", tag, lambda: None) == os.getpid()


def test_setup_runs_on_every_worker_before_its_tasks_while_the_client_prepares():
    outcomes, order = {}, []
    tasks = {k: ("tag",) for k in range(6)}

    def prepare():
        order.append("prepare")

    def finished(key, value):
        order.append("result")
        outcomes[key] = value

    options = EngineOptions(jobs=2)
    run_tasks(setup_ran_here, tasks, finished, options, setup=(remember_setup, ("tag",)),
              prepare=prepare)  # fmt: skip
    assert outcomes == dict.fromkeys(range(6), True)
    assert order == ["prepare"] + ["result"] * 6
    run_tasks(setup_ran_here, {0: ("other",)}, outcomes.__setitem__, options)
    assert outcomes[0] is False  # without the setup, a worker has not run it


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
