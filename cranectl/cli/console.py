"""What the command line prints: :func:`say` (quiet-aware) and the one progress bar.

The bar serves sweep, robustness, library and library-check.

The studies report each finished task to a callback; the verbs turn those reports into
this bar on ``stderr`` (none with ``--quiet``). Written here rather than taken from a
library (tqdm, Dask's own bars): it is 40 lines, needs no new dependency, counts failures
and points reused from disk apart (the ETA extrapolates only the points computed in this
run), and writes one line per update when ``stderr`` is not a terminal (a log file).
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO


class ProgressBar:
    """A progress bar on the terminal: done / total, failures, ETA.

    On a terminal the bar is redrawn in place; otherwise (a log file) one line per update.
    The ETA extrapolates the rate of the tasks computed in this run (``reused`` ones, found
    on disk, do not count) since ``start`` (a :func:`time.perf_counter` value; default: now),
    which must be when the work began, not when its first task came back.
    """

    def __init__(
        self, total: int, stream: TextIO = sys.stderr, width: int = 24, start: float | None = None
    ):
        self.total, self.stream, self.width = total, stream, width
        self.done = self.failed = self.reused = 0
        self.start = time.perf_counter() if start is None else start
        self.tty = bool(getattr(stream, "isatty", lambda: False)())

    def update(self, failed: bool = False, reused: bool = False, note: str = "") -> None:
        """Count one finished task and redraw."""
        self.done += 1
        self.failed += failed
        self.reused += reused
        self.stream.write(("\r" if self.tty else "") + self.line(note) + ("" if self.tty else "\n"))
        if self.tty and self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()

    def line(self, note: str = "") -> str:
        fill = int(self.width * self.done / max(self.total, 1))
        text = f"[{'#' * fill:<{self.width}s}] {self.done}/{self.total}"
        text += f", {self.failed} failed" if self.failed else ""
        computed = self.done - self.reused
        if computed and self.done < self.total:
            rate = (time.perf_counter() - self.start) / computed
            text += f", ETA {_duration(rate * (self.total - self.done))}"
        text += f"  {note}" if note else ""
        return f"{text:<100s}" if self.tty else text


def _duration(seconds: float) -> str:
    minutes, s = divmod(int(round(seconds)), 60)
    return f"{minutes}m{s:02d}s" if minutes else f"{s}s"


def say(args, text: str) -> None:
    """Print ``text`` unless the verb runs with ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(text)


def bar_callback(
    quiet: bool,
    failed: Callable[[dict], bool],
    note: Callable[[dict], str],
    stream: TextIO | None = None,
) -> Callable[[dict], None] | None:
    """A study's progress callback drawing the bar: ``entry`` -> one update.

    ``entry["total"]`` sizes the bar on the first call; ``entry.get("reused")`` marks a
    point found on disk; ``failed(entry)`` and ``note(entry)`` say what became of it.
    None with ``quiet``. ``stream`` defaults to ``sys.stderr`` (when the bar starts).
    """
    if quiet:
        return None
    bar: list[ProgressBar] = []
    start = time.perf_counter()  # the study starts now; its first entry comes back later

    def show(entry: dict) -> None:
        if not bar:  # the total is known with the first entry, the start time is not
            bar.append(ProgressBar(entry["total"], stream or sys.stderr, start=start))
        bar[0].update(failed=failed(entry), reused=bool(entry.get("reused")), note=note(entry))

    return show


#: Seconds between two "still working" lines of :func:`heartbeat`.
HEARTBEAT = 15.0


@contextmanager
def heartbeat(
    quiet: bool, what: str, every: float = HEARTBEAT, stream: TextIO | None = None
) -> Iterator[None]:
    """While the block runs, a line ``  ... what: 45s so far`` every ``every`` seconds on
    ``stderr`` (none with ``quiet``): a solve that prints nothing of its own (the SQP, an
    IPOPT run without ``--progress``) still shows that it works. CasADi releases the GIL
    in its solvers, so the thread runs during them."""
    if quiet:
        yield
        return
    stop, start = threading.Event(), time.perf_counter()

    def beat() -> None:
        while not stop.wait(every):
            out = stream or sys.stderr
            out.write(f"  ... {what}: {_duration(time.perf_counter() - start)} so far\n")
            out.flush()

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
