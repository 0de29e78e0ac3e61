"""Execution of a study's independent tasks on Dask (``dask.distributed``).

A study (the sweep, the trajectory library) is a set of independent tasks, each a plain
function of plain data. :func:`run_tasks` submits them to a Dask cluster and hands every
outcome to the study as it arrives, in the client process, which alone writes the study's
files. The cluster is either

* an embedded :class:`distributed.LocalCluster` (the default): ``jobs`` worker processes,
  one thread each, sized to the CPUs this process may use, on 127.0.0.1, its logs
  silenced, shut down when the study ends or is interrupted; or
* an existing cluster at ``scheduler`` (``dask scheduler`` and ``dask worker`` started by
  the user, or any Dask deployment), which is left running.

Contract of a task: ``function(*args)`` returns picklable data and raises nothing it can
foresee (a study's task turns its own errors into a status). Tasks ship problems as data
(:class:`ProblemSource`, YAML text), never CasADi objects; a worker builds its model and
optimiser once per problem and reuses them (:func:`worker_cached`, keyed by
:func:`fingerprint`). A task whose worker dies (killed, out of memory, a segfault) is
rescheduled by the scheduler; one that has been on ``allowed_failures + 1`` dying workers
(default 2) is reported as a :class:`TaskFailure`, not retried forever.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import logging
import os
import uuid
import warnings
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..errors import ProblemError
from ..problem import Problem, load_problem, parse_problem, problem_to_dict

#: Seconds to wait for an existing scheduler to answer, and for its first worker.
CONNECT_TIMEOUT_S = 20.0
#: Seconds the local cluster is given to shut down.
CLOSE_TIMEOUT_S = 10.0
#: Dask settings of the local cluster (its scheduler, client, nannies and the workers they
#: start): no statistical profiler sampling the running task's stack every 10 ms (the
#: dashboard's profile page), event-loop health checks and resource monitors every 1-5 s
#: instead of every 20-500 ms. On 2 cores every cycle of theirs is taken from the solves.
#: Measured (loaded machine, scratch psutil readings over 30 s): idle with 2 workers, the
#: client process 4.4-6.5 -> 1.1 % of a core and the workers 9.3-9.6 -> 0.9-1.0 % together;
#: a library point's worker CPU 5-10 % lower.
LOCAL_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def fingerprint(problem: Problem) -> str:
    """Hash of everything in the problem: results are reused only for the same one."""
    data = json.dumps(problem_to_dict(problem), sort_keys=True, default=str)
    return hashlib.sha256(data.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class ProblemSource:
    """A validated problem as data a task can carry: its YAML text (``extends`` resolved).

    ``load(overrides)`` on a worker gives the same problem as ``load_problem(path,
    overrides)`` in the client, without the file (workers of a remote cluster need not see
    it). ``key`` is the problem's :func:`fingerprint`.
    """

    text: str
    key: str

    @staticmethod
    def from_problem(problem: Problem) -> ProblemSource:
        text = yaml.safe_dump(problem_to_dict(problem), sort_keys=False)
        return ProblemSource(text, fingerprint(problem))

    @staticmethod
    def from_file(path: str | Path, overrides: tuple[str, ...] | list[str] = ()) -> ProblemSource:
        return ProblemSource.from_problem(load_problem(path, list(overrides)))

    def load(self, overrides: tuple[str, ...] | list[str] = ()) -> Problem:
        """The problem with ``--set``-style overrides (its warnings were shown in the client)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return parse_problem(self.text, list(overrides), source="<problem source>")


_CACHE: OrderedDict[tuple[str, str], Any] = OrderedDict()


def worker_cached(kind: str, key: str, build: Callable[[], Any], size: int = 4) -> Any:
    """The object ``build()`` made earlier in this process for ``(kind, key)``, or a new one.

    A worker process keeps the last ``size`` of them (least recently used goes first), so a
    worker builds an :class:`~cranectl.optimal.Optimizer` once per problem, not per task.
    """
    item = (kind, key)
    if item in _CACHE:
        _CACHE.move_to_end(item)
        return _CACHE[item]
    value = _CACHE[item] = build()
    while len(_CACHE) > size:
        _CACHE.popitem(last=False)
    return value


@dataclass(frozen=True)
class EngineOptions:
    """Where and how tasks run.

    Attributes
    ----------
    scheduler
        Address of an existing Dask scheduler (``tcp://127.0.0.1:8786``); ``None`` starts a
        local cluster.
    jobs
        Worker processes of the local cluster (default: the CPUs this process may use,
        at most one per task). Ignored with ``scheduler``.
    allowed_failures
        Dying workers a task may be on before it is reported failed, minus one: 1 means a
        task that crashes its worker twice fails. Set on the local cluster's scheduler;
        an existing scheduler keeps its own (``distributed.scheduler.allowed-failures``).
    timeout
        Seconds to wait for an existing scheduler to answer, and for its first worker.
    """

    scheduler: str | None = None
    jobs: int | None = None
    allowed_failures: int = 1
    timeout: float = CONNECT_TIMEOUT_S


@dataclass(frozen=True)
class TaskFailure:
    """A task that did not return: its worker died too often, or it raised."""

    reason: str


def usable_cpus() -> int:
    """The CPUs this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def _has_dashboard() -> bool:
    """Whether bokeh, which serves the dashboard, is installed here."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return False
    return True


@contextlib.contextmanager
def _interrupt_deferred() -> Iterator[None]:
    """Hold a Ctrl-C that comes while the block runs until it has finished, then deliver it.

    A ``KeyboardInterrupt`` inside the ``LocalCluster`` constructor would leave a half-built
    cluster that nothing closes; deferred, it arrives with the cluster in hand, and the
    ``finally`` below shuts it down.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if pending:
            signal.raise_signal(signal.SIGINT)


@contextlib.contextmanager
def connect(options: EngineOptions, n_tasks: int) -> Iterator[Any]:
    """A :class:`distributed.Client` on the cluster ``options`` names (see the module)."""
    import dask
    from distributed import Client, LocalCluster

    if options.scheduler:
        try:
            client = Client(options.scheduler, timeout=options.timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            message = f"cannot connect to {options.scheduler}: {exc}"
            raise ProblemError("--scheduler", message) from None
        try:
            client.wait_for_workers(1, timeout=options.timeout)
        except TimeoutError:
            client.close()
            raise ProblemError(
                "--scheduler", f"no worker joined {options.scheduler} in {options.timeout:g} s"
            ) from None
        try:
            yield client
        finally:
            client.close(timeout=CLOSE_TIMEOUT_S)
        return
    jobs = options.jobs or max(1, min(usable_cpus(), n_tasks))
    if jobs < 1:
        raise ProblemError("--jobs", f"is {jobs}; need at least 1 worker")
    with _interrupt_deferred(), dask.config.set(LOCAL_CONFIG):
        cluster = LocalCluster(
            n_workers=jobs,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            # The scheduler's HTTP server (health, and the dashboard if bokeh is installed)
            # listens on a free loopback port, never on every interface.
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.CRITICAL,
            preload=["cranectl.studies.engine"],  # workers ignore Ctrl-C: see dask_setup
            scheduler_kwargs={"allowed_failures": options.allowed_failures},
        )
    client = None
    try:
        with _interrupt_deferred(), dask.config.set(LOCAL_CONFIG):
            client = Client(cluster)
        yield client
    finally:
        # Workers may be mid-solve: the nannies kill them, nothing waits for a solve.
        with contextlib.suppress(Exception):
            if client is not None:
                client.close(timeout=CLOSE_TIMEOUT_S)
        with contextlib.suppress(Exception):
            cluster.close(timeout=CLOSE_TIMEOUT_S)


def run_tasks(
    function: Callable[..., Any],
    tasks: Mapping[Hashable, tuple],
    on_result: Callable[[Hashable, Any], Mapping[Hashable, tuple] | None],
    options: EngineOptions = EngineOptions(),
    announce: Callable[[str], None] | None = None,
    setup: tuple[Callable[..., Any], tuple] | None = None,
    prepare: Callable[[], None] | None = None,
) -> None:
    """Run ``function(*tasks[key])`` for every key on Dask; ``on_result(key, outcome)`` in
    this process as each finishes (``outcome`` is the return value or a
    :class:`TaskFailure`), in completion order.

    ``on_result`` may return more tasks (key -> arguments), submitted at once: a study
    whose tasks start from their neighbours' results (the library's warm starts) grows its
    task set as results arrive. On any exception here (Ctrl-C included) the outstanding
    tasks are cancelled and the local cluster is shut down before it propagates.

    ``setup = (f, args)``: ``f(*args, rank, size)`` once on each of the ``size`` workers the
    cluster has when it is up (``rank`` 0 ... size - 1), before that worker's first task: a
    worker's one-time start (imports, the objects :func:`worker_cached` keeps), paid by all
    workers at once instead of by each worker's first tasks, and shared out by ``rank``
    where each worker need not do all of it first; its outcome is not waited for (a setup
    that fails leaves the work to the tasks). ``prepare()`` runs here right after, while the
    workers set up (the client's own start: the library creates its store there); the tasks
    are submitted when it returns.
    """
    from distributed import as_completed

    if not tasks:
        return
    with connect(options, len(tasks)) as client:
        if announce:
            announce(_describe(client, local=not options.scheduler))
        run = uuid.uuid4().hex[:8]  # keys unique on a shared scheduler
        count = itertools.count()
        futures: dict = {}
        started = [] if setup is None else _set_up(client, run, *setup)
        if prepare is not None:
            prepare()

        def submit(key: Hashable, args: tuple):
            name = f"{function.__name__}-{run}-{next(count)}"
            future = client.submit(function, *args, key=name, pure=False)
            futures[future] = key
            return future

        for key, args in tasks.items():
            submit(key, args)
        completed = as_completed(list(futures))
        try:
            for future in completed:
                more = on_result(futures[future], _outcome(future))
                for key, args in (more or {}).items():
                    completed.add(submit(key, args))
        except BaseException:
            client.cancel([*futures, *started], force=True)
            raise


def _set_up(client, run: str, function: Callable[..., Any], args: tuple) -> list:
    """``function(*args, rank, size)`` submitted once to each worker of ``client`` (restricted
    to it), ``rank`` in the scheduler's order of the workers."""
    workers = list(client.scheduler_info(n_workers=-1)["workers"])
    return [
        client.submit(
            function,
            *args,
            rank,
            len(workers),
            key=f"setup-{run}-{rank}",
            workers=[address],
            allow_other_workers=False,
            pure=False,
        )  # fmt: skip
        for rank, address in enumerate(workers)
    ]


def _outcome(future) -> Any:
    from distributed import KilledWorker

    if future.status == "finished":
        return future.result()
    if future.status == "cancelled":
        return TaskFailure("cancelled by the scheduler")
    exc = future.exception()
    if isinstance(exc, KilledWorker):
        return TaskFailure(
            f"crashed its worker {exc.allowed_failures + 1} times (killed, out of memory or "
            "a crash in compiled code); not retried"
        )
    return TaskFailure(f"{type(exc).__name__}: {exc}")


def _describe(client, local: bool) -> str:
    """``dask: N worker(s) at ADDRESS[; dashboard LINK]``."""
    text = f"dask: {len(client.nthreads())} worker(s) at {client.scheduler.address}"
    services = client.scheduler_info().get("services", {})
    shown = "dashboard" in services and (_has_dashboard() or not local)
    return f"{text}; dashboard {client.dashboard_link}" if shown else text


def dask_setup(worker) -> None:
    """Dask preload hook (``preload=["cranectl.studies.engine"]``): a worker of the local
    cluster ignores SIGINT, which a terminal's Ctrl-C sends to the whole process group;
    the client alone decides, cancels and shuts the cluster down."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
