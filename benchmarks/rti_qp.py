"""QP solvers inside the real-time iteration, side by side on one problem.

    python -m benchmarks.rti_qp [--N 50 100] [--samples 200] [--no-compile]

The container crane (multiple shooting, RK4 × 4, its cost as least-squares residuals,
tests/test_rti.py) is converged by the RTI, then fed ``samples`` initial states perturbed
around the optimal one (the trolley and the rope by 1 cm, the rates by 1 cm/s, the sway
by 1 mrad, normally distributed, seeded): one preparation and one feedback each. Printed
per QP solver and option set: the preparation and feedback medians / 99th percentiles /
maxima and the QP iterations (median / max), and the largest control deviation from
HPIPM's first configuration (the solvers must agree). Run it alone on the machine.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "tests") not in sys.path:
    sys.path.insert(0, str(ROOT / "tests"))

#: (label, solver, options) compared.
CONFIGS = (
    ("hpipm robust", "hpipm", {}),
    ("hpipm robust warm_start 2", "hpipm", {"warm_start": 2}),
    ("hpipm balance", "hpipm", {"mode": "balance"}),
    (
        "hpipm robust tol 1e-10",
        "hpipm",
        dict.fromkeys(("res_g_max", "res_b_max", "res_d_max", "res_m_max"), 1e-10),
    ),
    ("piqp", "piqp", {}),
)


def run(N: int, samples: int, compile: bool, configs=CONFIGS) -> list[dict]:
    """One row per configuration (see the module docstring)."""
    from test_collocation import CRANE_GUESS, crane_ocp
    from test_rti import crane_residual

    from cranectl.transcription import MultipleShooting, RealTimeIteration

    method = MultipleShooting(N=N, substeps=4)
    scale = np.array([0.01, 0.01, 1e-3, 0.01, 0.01, 1e-3])
    perturbations = np.random.default_rng(0).standard_normal((samples, 6)) * scale
    rows, reference = [], None
    for label, solver, options in configs:
        rti = RealTimeIteration(
            crane_ocp(), method, crane_residual(), qp_solver=solver, qp_options=options,
            compile=compile,
        )  # fmt: skip
        rti.initialise(CRANE_GUESS)
        for _ in range(10):
            rti.step()
        x0 = rti.trajectory()[0][:, 0]
        prep, feed, iters, u0, ok = [], [], [], [], 0
        for dx in perturbations:
            prep.append(rti.prepare())
            step = rti.feedback(x0 + dx)
            feed.append(step.feedback_s)
            iters.append(step.qp_iterations)
            u0.append(step.u0)
            ok += step.success
        u0 = np.array(u0)
        reference = u0 if reference is None else reference
        rows.append({
            "label": label, "N": N, "prep": np.array(prep), "feed": np.array(feed),
            "iters": np.array(iters), "success": ok, "samples": samples,
            "du": float(np.max(np.abs(u0 - reference))),
        })  # fmt: skip
    return rows


def report(rows: list[dict]) -> str:
    """The rows as a Markdown table (times in ms)."""
    out = [
        "| N | QP solver | preparation med / p99 / max | feedback med / p99 / max "
        "| QP iter med / max | solved | max Δu0 vs first |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p, f = r["prep"] * 1e3, r["feed"] * 1e3
        out.append(
            f"| {r['N']} | {r['label']} "
            f"| {np.median(p):.2f} / {np.percentile(p, 99):.2f} / {p.max():.2f} "
            f"| {np.median(f):.2f} / {np.percentile(f, 99):.2f} / {f.max():.2f} "
            f"| {int(np.median(r['iters']))} / {r['iters'].max()} "
            f"| {r['success']}/{r['samples']} | {r['du']:.1e} |"
        )
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--N", type=int, nargs="+", default=[50, 100])
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--no-compile", action="store_true")
    args = parser.parse_args()
    rows = []
    for N in args.N:
        rows += run(N, args.samples, not args.no_compile)
    print(report(rows))


if __name__ == "__main__":
    main()
