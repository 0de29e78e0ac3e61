"""The verbs of the command line: one function per verb, ``args`` in, exit code out.

Each loads its problem, runs its study and publishes its files through
:class:`cranectl.cli.outputs.Outputs` (all or nothing).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
from pathlib import Path

from .. import errors
from ..io import INTERRUPTS
from ..problem import bind
from .console import bar_callback, heartbeat
from .console import say as _say
from .outputs import Outputs


def cmd_simulate(args: argparse.Namespace) -> int:
    from ..analysis.metrics import compute_metrics
    from ..analysis.plots import build_figures
    from ..problem import load_problem
    from ..simulation import simulate

    problem = load_problem(args.problem, args.set)
    if problem.optimal is not None and problem.optimal.kind != "startup":
        what = f"is {problem.optimal.kind!r}: simulate runs the direct-on-line start-up, not"
        raise errors.ProblemError("optimal.kind", f"{what} this; use cranectl optimize")
    out = Outputs(args.out)
    tr = simulate(problem, method=args.method)
    metrics = compute_metrics(tr)
    out.text("trajectory.csv", tr.csv_text(dt=args.dt))
    out.json("metrics.json", metrics)
    out.figures(build_figures(tr))
    written = out.commit()
    _say(
        args,
        f"{problem.name}: {len(tr.t)} samples to t = {tr.t[-1]:g} s with "
        f"{tr.method.upper()} in {tr.stats['wall_time_s'] * 1e3:.0f} ms",
    )
    _say_metrics(args, metrics, written)
    _say(args, f"(energies over 0-{tr.t[-1]:g} s, simulation.t_end; compare's over its own run)")
    return errors.EXIT_OK


def cmd_optimize(args: argparse.Namespace) -> int:
    from ..analysis.plots import build_figures
    from ..optimal import Optimizer, WarmStart, commands_csv, controls_csv
    from ..optimal.feasibility import with_hint
    from ..problem import load_problem

    problem = load_problem(args.problem, args.set)
    out = Outputs(args.out)
    warm = WarmStart.load(args.warm_start) if args.warm_start else None
    _say(args, f"{problem.name}: building the optimal control problem ...")
    with heartbeat(args.quiet or args.progress, "solving"):
        if problem.optimal is not None and problem.optimal.free_final_time and warm is None:
            from ..optimal.minimum_time import minimum_time  # time first, the rest second

            result, optimizer = minimum_time(problem, verbose=args.progress, compile=args.compile)
        else:
            optimizer = Optimizer(bind(problem), verbose=args.progress, compile=args.compile)
            result = with_hint(problem, lambda: optimizer.solve(warm_start=warm), _say_to(args))
    out.text("commands.csv", commands_csv(result, problem))
    out.text("controls.csv", controls_csv(result, dt=args.dt))
    out.text("trajectory.csv", result.trajectory.csv_text(dt=args.dt))
    out.json("metrics.json", result.metrics)
    out.json("solver.json", result.solver_summary())
    warm_start = WarmStart.from_result(result.solution, optimizer.transcription)
    out.bytes("solution.npz", warm_start.npz_bytes())
    out.figures(build_figures(result.trajectory, hold_start=result.final_time))
    written = out.commit()
    s = result.solver_summary()
    _say(
        args,
        f"{s['status']} in {s['iterations']} iterations: build {s['build_time_s']:.2f} s, "
        f"solve {s['solve_time_s']:.2f} s; re-simulation deviation "
        f"{s['max_relative_deviation']:.2e} of the state ranges",
    )
    _say_metrics(args, result.metrics, written)
    return errors.EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    from ..optimal.feasibility import with_hint
    from ..problem import load_problem
    from ..studies.compare import compare
    from ..studies.report import comparison_outputs, console_table

    problem = load_problem(args.problem, args.set)
    out = Outputs(args.out)
    _say(args, f"{problem.name}: solving the optimal control problem ...")
    with heartbeat(args.quiet or args.progress, "solving and simulating"):
        run = lambda: compare(problem, args.progress, args.compile)  # noqa: E731
        comp = with_hint(problem, run, _say_to(args))
    with heartbeat(args.quiet or args.progress, "figures, animation and report"):
        for name, data in comparison_outputs(problem, comp).items():
            out.bytes(name, data)
    written = out.commit()
    _say(args, console_table(comp))
    _say(args, f"wrote {len(written)} files to {args.out} (report.md, report.html)")
    return errors.EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..analysis.plots import build_front_figure, build_trade_off_figure
    from ..studies.compare import LABELS
    from ..studies.ranges import parse_values
    from ..studies.sweep import (
        dominance,
        dominance_words,
        interrupted_note,
        no_solution_message,
        pareto_fronts,
        run_sweep,
        solved_count,
        sweep_markdown,
        trade_off_rows,
    )
    from .library import engine_options

    times = parse_values(args.final_time, "--final-time", above=0.0)
    options = engine_options(args)
    out = Outputs(args.out)
    INTERRUPTS.note = lambda: interrupted_note(Path(args.out) / "points")
    points = run_sweep(
        args.problem, args.set, times, args.out, jobs=options.jobs,
        progress=sweep_progress(args.quiet), scheduler=options.scheduler,
        announce=None if args.quiet else lambda t: _say(args, t),
    )  # fmt: skip
    fronts = pareto_fronts(points)
    check = dominance(fronts)
    out.json("sweep.json", {"points": points, "fronts": fronts, "dominance": check})
    out.text("sweep.md", sweep_markdown(points))
    rows = trade_off_rows(points)
    if rows:  # nothing solved or simulated: no figure, the table says why
        out.figures({"tradeoff": build_trade_off_figure(rows)})
    if fronts:
        out.figures({"fronts": build_front_figure(fronts, LABELS)})
    out.commit()
    _say(args, sweep_markdown(points))
    words = dominance_words(check)
    _say(args, f"optimal front dominates every baseline point (calm 15-40 s): {words}")
    _say(args, f"wrote {', '.join(out.files)} and points/ to {args.out}")
    if not solved_count(points):  # the files say so too; the exit code must
        raise errors.OCPError(no_solution_message(args.final_time, points))
    return errors.EXIT_OK


def sweep_progress(quiet: bool, stream=None):
    """The progress bar fed by sweep points (none with ``--quiet``)."""
    from ..studies.sweep import succeeded

    def note(point: dict) -> str:
        state = "reused" if point.get("reused") else point["optimal"].get("status")
        return f"T = {point['final_time_s']:6.2f} s  optimal: {state}"

    return bar_callback(quiet, lambda p: not succeeded(p["optimal"]), note, stream)


def cmd_robustness(args: argparse.Namespace) -> int:
    from ..analysis.plots import build_robustness_figure
    from ..problem import load_problem
    from ..studies.compare import LABELS
    from ..studies.robustness import parse_errors, robustness_markdown, run_robustness
    from .library import engine_options

    errors_by = {}
    if args.rope_error:
        errors_by["rope_length"] = parse_errors(args.rope_error, "--rope-error")
    if args.mass_error:
        errors_by["mass"] = parse_errors(args.mass_error, "--mass-error")
    if args.slip_error:
        errors_by["critical_slip"] = parse_errors(args.slip_error, "--slip-error")
    if args.resistance_error:
        errors_by["resistance"] = parse_errors(args.resistance_error, "--resistance-error")
    options = engine_options(args)
    problem = load_problem(args.problem, args.set)
    out = Outputs(args.out)
    _say(args, f"{problem.name}: solving the nominal optimal control problem ...")
    progress = bar_callback(
        args.quiet, lambda e: False, lambda e: f"{e['perturbation']} {e['error']:+.3f}"
    )
    data = run_robustness(
        problem, errors_by, options, progress,
        announce=None if args.quiet else lambda t: _say(args, t),
    )  # fmt: skip
    out.json("robustness.json", data)
    out.text("robustness.md", robustness_markdown(data))
    out.figures({"robustness": build_robustness_figure(data, LABELS)})
    out.commit()
    _say(args, robustness_markdown(data))
    _say(args, f"wrote robustness.json, robustness.md, robustness.png to {args.out}")
    return errors.EXIT_OK


def cmd_check(args: argparse.Namespace) -> int:
    from ..problem import load_problem
    from ..problem.derived import derived_quantities
    from ..problem.messages import last_line
    from ..studies.control_check import ramp_agreement

    problem = load_problem(args.problem, args.set)
    derived = derived_quantities(problem)
    print(f"{args.problem}: valid ({problem.name})")
    for name, (value, unit, formula) in derived.items():
        text = f"{value:12.6g}" if math.isfinite(value) else f"{'—':>12s}"
        print(f"  {name:32s} {text} {unit:6s}  {formula}")
    solver_output = io.StringIO()  # CasADi's warnings of a failed run: summarised below
    try:
        with contextlib.redirect_stderr(solver_output):
            agreement = ramp_agreement(problem)
    except (RuntimeError, errors.CraneError) as exc:  # a crane the ramp cannot run
        why = str(exc) if isinstance(exc, errors.CraneError) else "IDAS failed"
        print(f"control model vs full model: not compared (the linear ramp: {last_line(why)})")
    else:
        print("\n".join(agreement.lines()))
    return errors.EXIT_OK


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ..analysis.reproduction import check_paper_crane, failures, markdown_table
    from ..problem import load_problem
    from ..simulation import simulate

    problem = load_problem(args.problem, args.set)
    check_paper_crane(problem)
    tr = simulate(problem)
    print(markdown_table(tr), end="")
    if failures(tr):
        raise errors.ToleranceError(f"out of tolerance: {'; '.join(failures(tr))}")
    return errors.EXIT_OK


def _say_metrics(args: argparse.Namespace, metrics: dict, written: list) -> None:
    for k, v in metrics.items():
        _say(args, f"  {k:32s} {v if v is None else f'{v:.6g}'}")
    _say(args, f"wrote {len(written)} files to {args.out}")


def _say_to(args: argparse.Namespace):
    return lambda text: _say(args, text)


def library_verb(name: str):
    """A verb of :mod:`cranectl.cli.library` (imported when it runs)."""

    def run(args: argparse.Namespace) -> int:
        from . import library

        return getattr(library, name)(args)

    return run
