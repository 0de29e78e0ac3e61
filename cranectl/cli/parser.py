"""The parser of the command line: every verb, its arguments and its handler."""

from __future__ import annotations

import argparse
import sys
from importlib import import_module
from pathlib import Path

from .verbs import (
    cmd_check,
    cmd_compare,
    cmd_optimize,
    cmd_reproduce,
    cmd_robustness,
    cmd_simulate,
    cmd_sweep,
    library_verb,
)

DT_HELP = "step of the sampled CSVs [s] (default: the simulation's output grid)"
COMPILE_HELP = (
    "compile the NLP's per-interval function and derivatives to C (needs a C compiler; the "
    "first run for a model and grid compiles for ~30 s, later runs load the cached library: "
    "build and solve ~3x faster)"
)


def _backend_arguments(p: argparse.ArgumentParser) -> None:
    """``--solver``, ``--transcription``, ``--model``: appended to ``--set`` (the schema
    checks the value)."""
    for key, values in (
        ("solver", "ipopt|fatrop|sqp"),
        ("transcription", "collocation|multiple_shooting"),
        ("model", "full|control"),
    ):
        set_key = lambda v, k=key: f"optimal.{k}={v}"  # noqa: E731
        p.add_argument(f"--{key}", dest="set", action="append", type=set_key, metavar=values)


def _engine_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--jobs", type=int, default=None, help="local Dask workers (default: cores)")
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler: tcp://127.0.0.1:8786"
    )


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("problem", help="problem file (YAML)")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks of internal errors")  # fmt: skip
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a problem-file value by dotted key, e.g. crane.m=3000 (repeatable)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cranectl", description="Boom-crane dynamics and optimal start-up (CasADi)."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    # The package (its __init__) is imported before any of its modules: read its version
    # there rather than import the top of the layers from the command line.
    version = f"cranectl {sys.modules['cranectl'].__version__}"
    parser.add_argument("--version", action="version", version=version)
    sub = parser.add_subparsers(dest="command", required=True)

    _add_run_verbs(sub)
    _add_study_verbs(sub)
    _add_other_verbs(sub)
    return parser


def _add_run_verbs(sub) -> None:
    """simulate, optimize, compare."""
    sim = sub.add_parser("simulate", help="simulate the direct-on-line start-up")
    _common(sim)
    sim.add_argument("--out", required=True, type=Path, help="output folder")
    sim.add_argument("--method", choices=("idas", "cvodes"), help="integrator (default: file)")
    sim.add_argument("--quiet", action="store_true", help="print nothing on success")
    sim.add_argument("--dt", type=float, metavar="S", help=DT_HELP)
    sim.set_defaults(run=cmd_simulate)

    opt = sub.add_parser(
        "optimize", help="solve the optimal start-up/braking/cycle and re-simulate"
    )
    _common(opt)
    opt.add_argument("--out", required=True, type=Path, help="output folder")
    opt.add_argument(
        "--warm-start",
        type=Path,
        metavar="NPZ",
        help="solution.npz of an earlier run on the same grid",
    )
    opt.add_argument("--quiet", action="store_true", help="print nothing on success")
    opt.add_argument("--progress", action="store_true", help="show IPOPT's iterations")
    opt.add_argument("--dt", type=float, metavar="S", help=DT_HELP)
    opt.add_argument("--compile", action="store_true", help=COMPILE_HELP)
    _backend_arguments(opt)
    opt.set_defaults(run=cmd_optimize)

    cmp_ = sub.add_parser(
        "compare",
        help="the optimal start-up against every baseline (direct-on-line, ramps, damped "
        "shapers, slip compensation): report",
    )
    _common(cmp_)
    cmp_.add_argument("--out", required=True, type=Path, help="output folder")
    cmp_.add_argument("--progress", action="store_true", help="show IPOPT's iterations")
    cmp_.add_argument("--quiet", action="store_true", help="print nothing on success")
    cmp_.add_argument("--compile", action="store_true", help=COMPILE_HELP)
    _backend_arguments(cmp_)
    cmp_.set_defaults(run=cmd_compare)


def _add_study_verbs(sub) -> None:
    """sweep, library, library-check, library-export."""
    swp = sub.add_parser(
        "sweep", help="optimal vs every baseline over a range of manoeuvre times (Pareto fronts)"
    )
    _common(swp)
    swp.add_argument(
        "--final-time", required=True, metavar="START:STOP:COUNT", help="final times, e.g. 6:20:8"
    )
    swp.add_argument("--out", required=True, type=Path, help="output folder (resumable)")
    _engine_arguments(swp)
    swp.add_argument("--quiet", action="store_true", help="no progress")
    swp.set_defaults(run=cmd_sweep)

    lib = sub.add_parser("library", help="optimal start-up and braking over a grid of cranes")
    _common(lib)
    lib.add_argument(
        "--grid", action="append", default=[], metavar="KEY=SPEC",
        help="axis over a problem key: START:STOP:COUNT, a value or a,b,c (repeatable)",
    )  # fmt: skip
    lib.add_argument(
        "--braking", metavar="FILE", help="braking problem (default: the sibling *braking*.yaml"
        " of PROBLEM's *startup* name; 'none': start-up only)",
    )  # fmt: skip
    lib.add_argument(
        "--model", dest="library_model", choices=("full", "control"), default="control",
        help="the long solves' model: control (default: Gauss-Newton SQP on multiple "
        "shooting, re-simulated on the full model, polished where needed) or full "
        "(collocation, IPOPT)",
    )  # fmt: skip
    lib.add_argument(
        "--cold", action="store_true",
        help="start every point from the file's guess (default: from a solved neighbour)",
    )  # fmt: skip
    lib.add_argument("--out", required=True, type=Path, help="output folder (resumable)")
    _engine_arguments(lib)
    lib.add_argument("--quiet", action="store_true", help="no progress")
    lib.set_defaults(run=library_verb("library_command"))

    lch = sub.add_parser("library-check", help="interpolated commands at random cranes")
    lch.add_argument("library", type=Path, help="folder of a library")
    lch.add_argument("--samples", type=int, default=50, help="random cranes (default 50)")
    lch.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    lch.add_argument("--out", type=Path, help="output folder (default: the library's)")
    _engine_arguments(lch)
    lch.add_argument("--quiet", action="store_true", help="no progress")
    lch.set_defaults(run=library_verb("check_command"))

    lex = sub.add_parser("library-export", help="a crane's commands as drive breakpoint tables")
    lex.add_argument("library", type=Path, help="folder of a library")
    lex.add_argument(
        "--at", action="append", default=[], metavar="KEY=VALUE",
        help="a grid axis by its --grid key or name: crane.m=2000 or m=2000 (repeatable)",
    )  # fmt: skip
    lex.add_argument("--manoeuvre", help="startup or braking (default: every manoeuvre)")
    lex.add_argument("--out", required=True, type=Path, help="output folder")
    lex.add_argument("--quiet", action="store_true", help="print nothing on success")
    lex.set_defaults(run=library_verb("export_command"))


def _add_other_verbs(sub) -> None:
    """robustness, mpc, reproduce, check."""
    rob = sub.add_parser(
        "robustness",
        help="every strategy's nominal commands on cranes with other rope, load, motor slip or M0",
    )
    _common(rob)
    rob.add_argument("--out", required=True, type=Path, help="output folder")
    rob.add_argument(
        "--rope-error",
        metavar="START:STOP:COUNT",
        default="-0.3:0.3:13",
        help="rope-length errors as fractions of the nominal (default -0.3:0.3:13)",
    )
    rob.add_argument(
        "--mass-error",
        metavar="START:STOP:COUNT",
        default="-0.5:0.5:11",
        help="load-mass errors as fractions of the nominal (default -0.5:0.5:11)",
    )
    rob.add_argument(
        "--slip-error",
        metavar="START:STOP:COUNT",
        default="",
        help="the slewing motor's critical-slip errors (its rotor resistance) as fractions of "
        "the nominal (default: not run)",
    )
    rob.add_argument(
        "--resistance-error",
        metavar="START:STOP:COUNT",
        default="",
        help="resistance-torque (crane.M0) errors as fractions of the nominal (default: not run)",
    )
    _engine_arguments(rob)
    rob.add_argument("--quiet", action="store_true", help="no progress")
    rob.set_defaults(run=cmd_robustness)

    mpc = sub.add_parser("mpc", help="closed loop (EKF + MPC) against a disturbed plant")
    _common(mpc)
    mpc.add_argument("--out", required=True, type=Path, help="output folder")
    mpc.add_argument("--quiet", action="store_true", help="print nothing on success")
    mpc.add_argument("--no-realtime", action="store_true", help="record overruns, no fallback")
    mpc.set_defaults(run=lambda a: import_module("cranectl.cli.mpc").run_cli(a))

    rep = sub.add_parser("reproduce", help="print the 'paper vs cranectl' table (Markdown)")
    _common(rep)
    rep.set_defaults(run=cmd_reproduce)

    chk = sub.add_parser("check", help="validate a problem file and print derived quantities")
    _common(chk)
    chk.set_defaults(run=cmd_check)
