"""Ctrl-C at any moment of a long command: exit 130, one line, no traceback, nothing written.

CasADi turns a KeyboardInterrupt inside IPOPT or IDAS into its own errors
(``NonIpopt_Exception_Thrown``, ``IDA_RES_FAIL``, ``NotImplementedError``), and a failed
integration is re-run interval by interval to locate the failure; each case below sends
SIGINT at a different moment (while the problem is built, during IPOPT's iterations,
during the IDAS re-simulation, inside the sweep's worker pool) and checks the outcome.
The bound on the time to exit is generous (a loaded CI machine): it catches a run that
keeps computing after the interrupt (the 8 s pool wait, the 24 s failure location), not a
performance figure.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from cranectl.errors import EXIT_INTERRUPTED

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper_startup.yaml"
CLI = [sys.executable, "-m", "cranectl.cli"]
#: Seconds from the signal to the exit that count as "stopped at once" on a loaded machine.
PROMPT = 10.0


class Run:
    """A cranectl subprocess whose output is read line by line as it comes."""

    def __init__(self, args: list[str], group: bool = False, env: dict | None = None):
        self.group = group
        self.proc = subprocess.Popen(
            [*CLI, *map(str, args)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            env={**os.environ, **(env or {})},
            start_new_session=group,
            # As from a terminal: a shell that started the tests in the background leaves
            # SIGINT ignored, and Python keeps an ignored SIGINT ignored.
            preexec_fn=None if group else lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
        self.lines: dict[str, list[str]] = {"stdout": [], "stderr": []}
        self.readers = [
            threading.Thread(target=self._read, args=(name,), daemon=True)
            for name in ("stdout", "stderr")
        ]
        for reader in self.readers:
            reader.start()

    def _read(self, name: str) -> None:
        for line in getattr(self.proc, name):
            self.lines[name].append(line.rstrip("\n"))

    def wait_for(self, stream: str, text: str, timeout: float = 120.0) -> None:
        end = time.monotonic() + timeout
        while not any(text in line for line in self.lines[stream]):
            assert self.proc.poll() is None, f"finished before {text!r}: {self.lines}"
            assert time.monotonic() < end, f"no {text!r} within {timeout} s: {self.lines}"
            time.sleep(0.05)

    def interrupt(self, after: float = 0.0) -> tuple[int, float, list[str]]:
        """SIGINT after ``after`` s; returns exit code, seconds to exit, stderr lines since."""
        time.sleep(after)
        assert self.proc.poll() is None, "the run finished before it could be interrupted"
        seen = len(self.lines["stderr"])
        start = time.monotonic()
        if self.group:  # Ctrl-C in a terminal: the whole process group, workers too
            os.killpg(self.proc.pid, signal.SIGINT)
        else:
            self.proc.send_signal(signal.SIGINT)
        try:
            code = self.proc.wait(timeout=120)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
        elapsed = time.monotonic() - start
        for reader in self.readers:
            reader.join(timeout=10)
        return code, elapsed, self.lines["stderr"][seen:]


def assert_clean_interrupt(code: int, elapsed: float, after: list[str], out: Path, note: str):
    assert code == EXIT_INTERRUPTED, after
    assert elapsed < PROMPT, f"took {elapsed:.1f} s to stop"
    assert len(after) == 1, after  # one line: no CasADi warning, no traceback
    assert after[0].startswith("interrupted: ") and note in after[0], after
    assert not out.exists() or not [p for p in out.rglob("*") if p.is_file()]


@pytest.mark.parametrize(
    ("verb", "marker", "delay"),
    [
        ("optimize", "building the optimal control problem", 0.3),  # statement, NLP build
        ("optimize", "iter    objective", 0.5),  # inside IPOPT's iterations
        ("compare", "iter    objective", 0.3),
        ("compare", "iter    objective", 6.0),  # past IPOPT: the IDAS runs of the baselines
    ],
    ids=["optimize-build", "optimize-ipopt", "compare-ipopt", "compare-idas"],
)
def test_interrupted_solve_exits_130_at_once(tmp_path, verb, marker, delay):
    out = tmp_path / "out"
    run = Run([verb, PAPER, "--out", out, "--progress"])
    run.wait_for("stdout", marker)
    assert_clean_interrupt(*run.interrupt(after=delay), out, "nothing was written")
    # an interrupted IPOPT is not an infeasible problem: no "failed", no hint solve
    assert not [ln for ln in run.lines["stdout"] if "failed" in ln or "shortest" in ln]


@pytest.mark.parametrize("delay", [0.2, 1.0, 2.5])
def test_interrupted_integration_exits_130_at_once(tmp_path, delay):
    """IDAS on a long run: the interrupt lands inside the integrator (IDA_RES_FAIL)."""
    out = tmp_path / "out"
    odd = ["--set", "motors.hoist.overload=3"]  # an ignored overload: warned when loaded
    run = Run(["simulate", PAPER, "--out", out, "--set", "simulation.t_end=600", *odd])
    run.wait_for("stderr", "warning: ")  # the problem is loaded: simulating from here on
    assert_clean_interrupt(*run.interrupt(after=delay), out, "nothing was written")


def test_interrupted_compile_exits_130_and_leaves_no_compiler(tmp_path):
    if not (shutil.which("cc") or shutil.which("gcc")):
        pytest.skip("no C compiler")
    out = tmp_path / "out"
    env = {"CRANECTL_CACHE": str(tmp_path / "cache")}
    run = Run(["optimize", PAPER, "--out", out, "--compile"], env=env)
    run.wait_for("stderr", "compiling ")
    assert_clean_interrupt(*run.interrupt(after=1.0), out, "nothing was written")
    assert not list((tmp_path / "cache").glob("*.so"))


def test_interrupted_sweep_keeps_its_finished_points_and_stops_its_workers(tmp_path):
    """Ctrl-C from a terminal reaches the workers too: they ignore it, the parent stops them."""
    out = tmp_path / "sweep"
    args = ["sweep", PAPER, "--final-time", "20:26:4", "--out", out, "--jobs", "2"]
    run = Run([*args, "--set", "optimal.collocation.intervals=30"], group=True)
    run.wait_for("stderr", "1/4")
    code, elapsed, after = run.interrupt()
    assert code == EXIT_INTERRUPTED, after
    assert elapsed < PROMPT, f"took {elapsed:.1f} s to stop"
    assert len(after) == 1 and "Traceback" not in "".join(run.lines["stderr"]), after
    kept = sorted(p.name for p in (out / "points").glob("T_*.json"))
    assert 1 <= len(kept) < 4
    assert f"kept the {len(kept)} finished point(s)" in after[0]
    assert sorted(p.name for p in out.iterdir()) == ["points"]  # no sweep.json, no figures
    time.sleep(1.0)
    group = subprocess.run(["pgrep", "-a", "-g", str(run.proc.pid)], capture_output=True, text=True)
    alive = [line for line in group.stdout.splitlines() if "<defunct>" not in line]
    assert not alive, f"workers still running: {alive}"
