"""Where a whole ``cranectl optimize`` spends its time: ``python -m benchmarks.profile_optimize``.

Each repeat runs the real command line (``cranectl.cli.main``) in a fresh interpreter,
under ``cProfile``, and reads from the profile the cumulative time of the phases below
(a phase is a function on the command's path; what it imports on demand is counted in
it). "process" is the wall time of the whole child process, interpreter start-up
included, measured by the parent; "imports" is ``import cranectl.cli`` in the child
before the command runs. cProfile's own overhead inflates Python-heavy phases a little;
the wall times without it are the "process" column of a second, unprofiled run
(``--no-profile``).

Usage::

    python -m benchmarks.profile_optimize [PROBLEM] [--set KEY=VALUE ...] [--repeats K]
        [--compile] [--no-profile]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .common import machine

#: Phases: label -> (module path suffix, function name) of the function whose cumulative
#: time is the phase.
PHASES: dict[str, tuple[str, str]] = {
    "load problem": ("problem/loader.py", "load_problem"),
    "build OCP (statement + transcription)": ("optimal/optimizer.py", "__init__"),
    "  of it: the NLP solver's construction": ("transcription/solvers.py", "_nlpsol"),
    "solve (NLP solver: IPOPT, ...)": ("transcription/transcription.py", "solve"),
    "solve (Gauss-Newton SQP)": ("transcription/gauss_newton.py", "solve"),
    "re-simulation (IDAS) + metrics": ("optimal/resimulation.py", "resimulated"),
    "polish (control model)": ("optimal/polish.py", "polished"),
    "CSV texts": ("simulation/trajectory.py", "csv_text"),
    "figures (build)": ("analysis/plots.py", "build_figures"),
    "figures (render PNG)": ("cli/outputs.py", "figures"),
    "write files": ("cli/outputs.py", "commit"),
}

_CHILD = r"""
import cProfile, json, pstats, sys, time
t0 = time.perf_counter()
import cranectl.cli
imports = time.perf_counter() - t0
argv, phases, profile = json.loads(sys.argv[1])
if profile:
    prof = cProfile.Profile()
    t1 = time.perf_counter()
    code = prof.runcall(cranectl.cli.main, argv)
else:
    t1 = time.perf_counter()
    code = cranectl.cli.main(argv)
run = time.perf_counter() - t1
out = {"imports": imports, "run": run, "code": code, "phases": {}}
if profile:
    stats = pstats.Stats(prof).stats
    for label, (suffix, name) in phases.items():
        total = 0.0
        for (path, _line, func), (_cc, _nc, _tt, ct, _callers) in stats.items():
            if func == name and path.replace("\\", "/").endswith(suffix):
                total = max(total, ct)
        out["phases"][label] = total
print("PROFILE " + json.dumps(out))
"""


def run_once(argv: list[str], profile: bool) -> dict:
    """One ``cranectl`` run in a fresh interpreter; its phases and the process wall time."""
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, json.dumps([argv, PHASES, profile])],
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - start
    line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("PROFILE ")), None)
    if line is None or proc.returncode != 0:
        raise RuntimeError(f"cranectl {' '.join(argv)} failed:\n{proc.stderr[-2000:]}")
    out = json.loads(line.removeprefix("PROFILE "))
    out["process"] = wall
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.profile_optimize")
    ap.add_argument("problem", nargs="?", default="problems/paper_startup.yaml")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--compile", action="store_true", help="pass --compile to optimize")
    ap.add_argument("--model", default=None, help="pass --model to optimize")
    ap.add_argument("--transcription", default=None, help="pass --transcription")
    ap.add_argument("--no-profile", action="store_true", help="no cProfile: wall times only")
    args = ap.parse_args(argv)
    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="profile_optimize_") as tmp:
        cli = ["optimize", args.problem, "--out", str(Path(tmp) / "out")]
        for kv in args.set:
            cli += ["--set", kv]
        if args.compile:
            cli.append("--compile")
        if args.model:
            cli += ["--model", args.model]
        if args.transcription:
            cli += ["--transcription", args.transcription]
        for k in range(args.repeats):
            print(f"run {k + 1}/{args.repeats}: cranectl {' '.join(cli)}", file=sys.stderr)
            rows.append(run_once(cli, profile=not args.no_profile))
    info = machine()
    print(f"`cranectl {' '.join(cli[:2] + cli[4:])}`; {info['cpu']}, {info['date']}")
    print(f"load average at the end: {info.get('load', _load())}")
    print()
    print("| phase | " + " | ".join(f"run {k + 1} [s]" for k in range(len(rows))) + " |")
    print("|---|" + "---:|" * len(rows))
    keys = ["process", "imports", "run"] + ([] if args.no_profile else list(PHASES))
    labels = {"process": "whole process (parent's clock)", "imports": "import cranectl.cli",
              "run": "the command (after imports)"}  # fmt: skip
    for key in keys:
        values = [r[key] if key in r else r["phases"].get(key, 0.0) for r in rows]
        print(f"| {labels.get(key, key)} | " + " | ".join(f"{v:.2f}" for v in values) + " |")
    return 0


def _load() -> str:
    try:
        return Path("/proc/loadavg").read_text().split(" ", 3)[:3].__str__()
    except OSError:
        return "unknown"


if __name__ == "__main__":
    raise SystemExit(main())
