"""Failing and interrupted runs of the command line leave the output folder as it was.

A successful ``simulate`` fills a folder once (module fixture); each test copies it, runs a
failing command (bad input, an integration failure, Ctrl-C) into the copy, and checks the exit
code, the message, that every earlier file is byte-identical and that no temporary file
remains.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cranectl.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTEGRATION_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper_startup.yaml"
CLI = [sys.executable, "-m", "cranectl.cli"]


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*CLI, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=ROOT
    )


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` (hidden ones too) by relative path."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def earlier_results(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("earlier") / "results"
    res = run_cli("simulate", PAPER, "--out", out, "--set", "simulation.t_end=2")
    assert res.returncode == EXIT_OK, res.stderr
    (out / "notes.txt").write_text("an engineer's own file, not cranectl's\n")
    return out


@pytest.fixture()
def results(earlier_results, tmp_path) -> tuple[Path, dict[str, bytes]]:
    out = tmp_path / "results"
    shutil.copytree(earlier_results, out)
    before = snapshot(out)
    assert {"trajectory.csv", "metrics.json", "notes.txt"} <= set(before)
    return out, before


def assert_untouched(out: Path, before: dict[str, bytes]) -> None:
    after = snapshot(out)
    assert sorted(after) == sorted(before), set(after) ^ set(before)
    for name, data in before.items():
        assert after[name] == data, f"{name} changed"
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


@pytest.mark.parametrize(
    ("overrides", "code", "needle"),
    [
        (["crane.m=-1"], EXIT_BAD_INPUT, "crane.m"),
        (["crane.M_0=1"], EXIT_BAD_INPUT, "did you mean 'M0'"),
        (["motors.hoist.omega_n=170"], EXIT_BAD_INPUT, "motors.hoist.omega_n"),
        # Physically valid, but a stiff undamped rope (14 kHz) exhausts IDAS's step budget.
        (
            ["crane.C2=1e12", "crane.b2=0", "simulation.dt=1", "simulation.t_end=2"],
            EXIT_INTEGRATION_FAILED,
            "IDAS failed",
        ),
    ],
    ids=["bad-value", "unknown-key", "impossible-motor", "integration-failure"],
)
def test_failed_run_leaves_earlier_results_byte_identical(results, overrides, code, needle):
    out, before = results
    args = [a for o in overrides for a in ("--set", o)]
    res = run_cli("simulate", PAPER, "--out", out, *args)
    assert res.returncode == code, res.stderr
    assert "Traceback" not in res.stderr
    assert res.stderr.splitlines()[-1].startswith("error: ")
    assert needle in res.stderr
    assert "wrote" not in res.stdout
    assert_untouched(out, before)


def test_output_path_that_is_a_file_is_bad_input(tmp_path):
    target = tmp_path / "results"
    target.write_bytes(b"not a folder")
    res = run_cli("simulate", PAPER, "--out", target, "--set", "simulation.t_end=0.5")
    assert res.returncode == EXIT_BAD_INPUT, res.stderr
    assert "Traceback" not in res.stderr and "--out" in res.stderr
    assert target.read_bytes() == b"not a folder"
    assert [p.name for p in tmp_path.iterdir()] == ["results"]


def test_interrupted_run_writes_nothing(results):
    """Ctrl-C during a long simulation: exit 130, nothing written, nothing half-written."""
    out, before = results
    proc = subprocess.Popen(
        [*CLI, "simulate", PAPER, "--out", out]
        + ["--set", "simulation.t_end=3000", "--set", "simulation.dt=0.01"]
        + ["--set", "motors.hoist.overload=3"],  # an ignored overload: warned when loaded
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        # As from a terminal: a shell that started the test run in the background (nohup,
        # `&`) leaves SIGINT ignored, and Python keeps an ignored SIGINT ignored.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        # The ignored-overload warning is printed once the problem is loaded (imports done):
        # from then on the run is in main()'s hands, simulating ~60 000 samples and plotting.
        first = proc.stderr.readline()
        assert first.startswith("warning: "), first
        time.sleep(1.0)
        assert proc.poll() is None, "the run finished before it could be interrupted"
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == EXIT_INTERRUPTED, stderr
    assert "Traceback" not in stderr
    assert "interrupted: nothing was written" in stderr
    assert "wrote" not in stdout
    assert_untouched(out, before)
