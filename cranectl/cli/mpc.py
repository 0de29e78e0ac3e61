"""The ``cranectl mpc`` verb: the closed-loop study (:mod:`cranectl.studies.mpc`), its files."""

from __future__ import annotations

import argparse
import sys

from .. import errors
from ..problem import load_problem
from ..simulation.trajectory import CSV_COLUMNS
from ..studies.mpc import run_mpc_study, summary, verdict
from ..studies.mpc_outputs import controls_csv, estimates_csv, figures
from .outputs import Outputs


def run_cli(args: argparse.Namespace) -> int:
    """The ``cranectl mpc PROBLEM --out DIR`` verb: exit 0, or 6 (``EXIT_CONTROL_FAILED``,
    the files written) when the closed loop did not do its job (:func:`verdict`)."""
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
    for line in console_lines(data):
        say(line)
    failed = verdict(data)
    if failed:
        print(f"cranectl mpc: the closed loop failed: {failed}", file=sys.stderr)
        return errors.EXIT_CONTROL_FAILED
    return errors.EXIT_OK


def console_lines(data: dict) -> list[str]:
    """Every figure the README quotes, per strategy, then the steps (mpc.json has them)."""
    lines = []
    for key, m in data["metrics"].items():
        text = (f"{key:>20s}: residual sway {m['residual_sway_rad']:.3g} rad "
                f"({m['residual_sway_about_lean_rad']:.3g} about the lean "
                f"{m['lean_rad']:.3g}), calm {_seconds(m['calm_time_s'])}, "
                f"speed {m['speed_reached_rad_s']:.4g} rad/s for {m['speed_asked_rad_s']:.4g} "
                f"({m['speed_error_fraction']:.1%})")  # fmt: skip
        if "gust_recovery_s" in m:
            text += f", back within 1 mrad {_seconds(m['gust_recovery_s'])} after the gust"
        lines.append(text)
        for row in m.get("operator_steps", []):
            lines.append(
                f"{'':>22s}step at {row['t_step_s']:g} s to {row['speed_rad_s']:.3g} rad/s: "
                f"reached {_seconds(row['reached_s'])}, calm "
                f"{_seconds(row.get('calm_after_reached_s'))} after, speed error "
                f"{_percent(row.get('speed_error_fraction'))} once calm"
            )  # fmt: skip
        if "mass_estimate" in m:
            me = m["mass_estimate"]
            lines.append(f"{'':>22s}load mass estimate {me['final_kg']:.0f} kg (true "
                         f"{me['true_kg']:.0f} kg), within 5 % from "
                         f"{_seconds(me['within_5_percent_from_s'])}")  # fmt: skip
        if "fallback_count" in m:
            lines.append(f"{'':>22s}{m['solver']}: step median {m['step_time_median_s']:.3g} s, "
                         f"p99 {m['step_time_p99_s']:.3g} s, max {m['step_time_max_s']:.3g} s; "
                         f"{m['fallback_count']} fallbacks; real time "
                         f"{'yes' if m['real_time'] else 'no'}")  # fmt: skip
    n, share = len(data["step_times_s"]), data["fallback_fraction"]
    lines.append(f"sample time {data['sample_time_s']} s, {n} steps, "
                 f"{data['fallback_count']} fallbacks ({share:.1%})")  # fmt: skip
    return lines


def _seconds(value: float | None) -> str:
    """A time for the terminal: ``26.7 s``, or ``never`` (not reached within the run)."""
    return "never" if value is None else f"{value:.3g} s"


def _percent(value: float | None) -> str:
    """A fraction for the terminal: ``4.2%``, or ``-`` (not measured)."""
    return "-" if value is None else f"{value:.1%}"
