"""The ``library``, ``library-check`` and ``library-export`` verbs: ``args`` in, exit code out.

:mod:`.parser` imports this module only when one of these verbs runs (it loads xarray).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

from ..errors import EXIT_OCP_FAILED, EXIT_OK, ProblemError, ToleranceError
from ..io import INTERRUPTS
from ..studies.engine import EngineOptions
from ..studies.library.build import parse_grid, run_library
from ..studies.library.check import check_library, check_markdown
from ..studies.library.figures import envelope_figure
from ..studies.library.read import Library
from ..studies.library.store import SOLVED, STORE, summary
from .console import bar_callback, say
from .outputs import Outputs


def engine_options(args: argparse.Namespace) -> EngineOptions:
    """``--jobs``, ``--scheduler`` -> where a study's tasks run."""
    if args.jobs is not None and args.jobs < 1:
        raise ProblemError("--jobs", f"is {args.jobs}; need at least 1 worker")
    return EngineOptions(scheduler=getattr(args, "scheduler", None), jobs=args.jobs)


def _bar(args: argparse.Namespace) -> Callable[[dict], None] | None:
    """Progress of library points and check samples (none with ``--quiet``)."""

    def note(entry: dict) -> str:
        if entry.get("reused"):
            return ""
        return f"{entry.get('manoeuvre', '')} {entry.get('status', '')}".strip()

    failed = lambda entry: entry.get("status", "") not in (SOLVED, "simulated")  # noqa: E731
    return bar_callback(args.quiet, failed, note)


def library_command(args: argparse.Namespace) -> int:
    """``cranectl library``: compute (or resume) the library in ``--out``."""
    axes = parse_grid(args.grid)
    out = Outputs(args.out)
    store = Path(args.out) / STORE
    INTERRUPTS.note = lambda: (
        f"{store} keeps the finished points (a rerun resumes); nothing else was written"
        if (store / "zarr.json").is_file()
        else "nothing was written"
    )
    ds = run_library(
        args.problem, args.set, axes, args.out, braking=args.braking, options=engine_options(args),
        progress=_bar(args), announce=None if args.quiet else lambda text: say(args, text),
        warm=not args.cold, model=args.library_model,
    )  # fmt: skip
    info = summary(ds)
    out.json("library.json", info)
    out.commit()
    grid = " x ".join(f"{key} ({len(values)})" for key, values in info["axes"])
    say(args, f"library over {grid} in {store}")
    for name, counts in info["manoeuvres"].items():
        say(args, f"  {name:10s} " + ", ".join(f"{n} {s}" for s, n in counts.items()))
    solved = sum(c.get(SOLVED, 0) for c in info["manoeuvres"].values())
    return EXIT_OK if solved else EXIT_OCP_FAILED


def check_command(args: argparse.Namespace) -> int:
    """``cranectl library-check``: interpolated commands re-simulated at random cranes."""
    if args.samples < 1:
        raise ProblemError("--samples", f"is {args.samples}; need at least 1")
    library = Library.open(args.library)
    out = Outputs(args.out or args.library)
    report = check_library(
        library, args.samples, args.seed, engine_options(args), progress=_bar(args),
        announce=None if args.quiet else lambda text: say(args, text),
    )  # fmt: skip
    out.json("check.json", report)
    out.text("check.md", check_markdown(report))
    figure = envelope_figure(library, report)
    if figure is not None:
        out.figures({"envelope": figure})
    out.commit()
    say(args, check_markdown(report))
    names = "check.json, check.md" + (", envelope.png" if figure is not None else "")
    say(args, f"wrote {names} to {args.out or args.library}")
    over = {m: s["simulated"] - s["within_target"] for m, s in report["summary"].items()}
    if any(over.values()):  # the files say which; the exit code must
        worst = ", ".join(f"{m}: {n}" for m, n in over.items() if n)
        raise ToleranceError(
            f"off-grid residual sway above {report['target_residual_sway_rad']:g} rad at "
            f"{worst} sample(s) (check.md)"
        )
    return EXIT_OK


def parse_at(items: list[str]) -> dict[str, float]:
    """``KEY=VALUE`` strings (``--at crane.m=2000`` or ``--at m=2000``) -> a point."""
    point = {}
    for item in items:
        name, sep, value = (s.strip() for s in item.partition("="))
        try:
            point[name] = float(value)
        except ValueError:
            point[name] = math.nan
        if not sep or not name or not math.isfinite(point[name]):
            raise ProblemError("--at", f"{item!r}: expected KEY=VALUE, e.g. crane.m=2000")
    return point


def export_command(args: argparse.Namespace) -> int:
    """``cranectl library-export``: a crane's commands as drive breakpoint tables (CSV)."""
    library = Library.open(args.library)
    point = parse_at(args.at)
    names = [args.manoeuvre] if args.manoeuvre else list(library.manoeuvres)
    out = Outputs(args.out)
    for name in names:
        commands = library.commands(name, **point)
        out.text(f"breakpoints_{name}.csv", commands.table())
        kind = "grid point" if commands.on_grid else "interpolated"
        say(args, f"{name}: {len(commands.t)} breakpoints over {commands.t[-1]:g} s ({kind})")
    out.commit()
    say(args, f"wrote {', '.join(f'breakpoints_{n}.csv' for n in names)} to {args.out}")
    return EXIT_OK
