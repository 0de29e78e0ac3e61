"""The ``cranectl mpc`` verb: the closed-loop study (:mod:`cranectl.studies.mpc`), its files."""

from __future__ import annotations

import argparse
import sys

from .. import errors
from ..problem import load_problem
from ..simulation.trajectory import CSV_COLUMNS
from ..studies.mpc import run_mpc_study, summary
from ..studies.mpc_outputs import controls_csv, estimates_csv, figures
from .outputs import Outputs


def run_cli(args: argparse.Namespace) -> int:
    """The ``cranectl mpc PROBLEM --out DIR`` verb."""
    problem = load_problem(args.problem, args.set)
    out = Outputs(args.out)

    def say(text: str) -> None:
        if not args.quiet:
            print(text, file=sys.stderr, flush=True)

    study = run_mpc_study(problem, say, realtime=not args.no_realtime)
    out.text(
        "trajectory.csv",
        study["trajectories"]["closed_loop"].csv_text((*CSV_COLUMNS, "F_r", "F_t")),
    )
    out.text("estimates.csv", estimates_csv(study["loop"]))
    out.text("controls.csv", controls_csv(study["loop"]))
    data = summary(problem, study)
    out.json("mpc.json", data)
    out.figures(figures(problem, study))
    out.commit()
    for key, m in data["metrics"].items():
        say(f"{key:>20s}: residual sway {m['residual_sway_rad']:.3g} rad, "
            f"calm {_seconds(m['calm_time_s'])}")  # fmt: skip
    say(f"step time median {data['step_time_median_s']:.3g} s, "
        f"p99 {data['step_time_p99_s']:.3g} s, max {data['step_time_max_s']:.3g} s "
        f"(sample {data['sample_time_s']} s); "
        f"{len(data['fallbacks'])} fallbacks")  # fmt: skip
    return errors.EXIT_OK


def _seconds(value: float | None) -> str:
    """A time for the terminal: ``26.7 s``, or ``never`` (not reached within the run)."""
    return "never" if value is None else f"{value:.3g} s"
