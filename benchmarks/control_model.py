"""``python -m benchmarks.control_model [--N 100] [--repeats 3] [--no-compile]``.

The paper's start-up OCP solved side by side in one run on the full model (collocation,
Radau 3, the reference) and on the control model (multiple shooting, RK4 steps from its
largest |λ|), each on CasADi's virtual machine and with compiled derivatives
(:mod:`cranectl.compiled`; the first run for a grid compiles, later runs load the cached
libraries). Per repeat every contender solves cold once, then warm (from its own cold
solution) for the load +10 % (``crane.m=2200``); the contenders alternate so a busy
machine slows all alike. Reported: IPOPT's wall time (``solve_time_s``), iterations, the
full-model IDAS re-simulation's metrics of each optimum (the published numbers, whichever
model was solved), and the ratio of each solve time to the full-model collocation's (in
the same derivative mode, and on the virtual machine: ``cranectl optimize``'s default).
The contenders are IPOPT on both models and the Gauss-Newton SQP with HPIPM
(``optimal.solver: sqp``, :mod:`cranectl.transcription.gauss_newton`) on the control model.
``cranectl optimize`` defaults: the full model's collocation on the virtual machine, the
control model's shooting by the SQP compiled (cached): the ratio the issue asks for is the
compiled SQP row's "full VM/this".
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from cranectl.optimal import Optimizer
from cranectl.problem import bind

from .common import fmt_ratio, fmt_time, machine, median, paper_problem, spread, table

CONTENDERS = {
    "full model, collocation": ("optimal.model=full", "optimal.transcription=collocation"),
    "control model, multiple shooting": (
        "optimal.model=control",
        "optimal.transcription=multiple_shooting",
        "optimal.solver=ipopt",
    ),
    "control model, multiple shooting, Gauss-Newton SQP": (
        "optimal.model=control",
        "optimal.transcription=multiple_shooting",
        "optimal.solver=sqp",  # the default there
    ),
}
WARM = "crane.m=2200"


def run(N: int = 100, repeats: int = 3, compile_modes=(False, True), log=print) -> list[dict]:
    """Every contender × derivative mode: times per repeat and the re-simulated metrics."""
    rows = []
    for compile in compile_modes:
        for name, sets in CONTENDERS.items():
            if "optimal.solver=sqp" in sets:  # the SQP compiles unless told not to
                sets = (*sets, f"optimal.solver_options.compile={str(compile).lower()}")
            problem = paper_problem(f"optimal.collocation.intervals={N}", *sets)
            opt = Optimizer(bind(problem), verbose=False, compile=compile)
            rows.append({"name": name, "compile": compile, "opt": opt, "cold": [], "warm": [],
                         "build": opt.build_time_s, "warm_problem": paper_problem(
                             f"optimal.collocation.intervals={N}", *sets, WARM)})  # fmt: skip
    for rep in range(repeats):
        for row in rows:
            res = row["opt"].solve()
            row["cold"].append(res.solve_time_s)
            row["result"] = res
            warm = row["opt"].solve(row["warm_problem"], warm_start=res.solution)
            row["warm"].append(warm.solve_time_s)
            row["warm_iterations"] = warm.solution.iterations
            log(f"  rep {rep + 1} {row['name']} ({_mode(row)}): cold {fmt_time(res.solve_time_s)}"
                f", warm {fmt_time(warm.solve_time_s)}")  # fmt: skip
    return rows


def _mode(row) -> str:
    return "compiled" if row["compile"] else "VM"


def report(rows: list[dict], N: int) -> str:
    ref = {c: median(r["cold"]) for r in rows for c in [r["compile"]]
           if r["name"].startswith("full")}  # fmt: skip
    ref_vm = ref.get(False, float("nan"))
    out = []
    for r in rows:
        res, cold = r["result"], median(r["cold"])
        m, s = res.metrics, res.solver_summary()
        out.append([
            r["name"], _mode(r), fmt_time(r["build"]),
            f"{fmt_time(cold)} ({spread(r['cold'])})", str(res.solution.iterations),
            f"{fmt_time(median(r['warm']))} ({r['warm_iterations']})",
            fmt_ratio(ref.get(r["compile"], float("nan")) / cold), fmt_ratio(ref_vm / cold),
            f"{1e3 * m['residual_sway_rad']:.4f}", f"{1e-3 * m['peak_elastic_torque_slew_Nm']:.2f}",
            s.get("polish", "-").split(":")[0],
        ])  # fmt: skip
    headers = ["OCP", "derivatives", "build", "cold solve (spread)", "it",
               f"warm {WARM} (it)", "full/this, same mode", "full VM/this",
               "resim. residual sway [mrad]", "resim. peak M_el1 [kN·m]", "polish"]  # fmt: skip
    text = table(headers, out, f"Start-up OCP, N = {N}, side by side in one run")
    control = next(r for r in rows if r["name"].startswith("control"))
    sqp = [r for r in rows if "SQP" in r["name"]]
    for r in sqp:
        st = r["result"].solution.stats
        text += (
            f"\n\nSQP ({_mode(r)}) per iteration: step |Δw|∞ "
            + ", ".join(f"{v:.1e}" for v in st["step"])
            + "; merit "
            + ", ".join(f"{v:.6g}" for v in st["merit"])
            + f"; linearisation {fmt_time(st['t_wall_linearise'])}, QPs {fmt_time(st['t_wall_qp'])}"
        )
    a = _agreement(control["result"])
    return text + (
        f"\n\ncontrol model vs full model on the control optimum's references (IDAS both): "
        f"max |Δnu_r| {1e3 * a.deviation['nu_r']:.3f} mrad, |Δnu_t| "
        f"{1e3 * a.deviation['nu_t']:.3f} mrad, |ΔM_el1| {1e-3 * a.deviation['M_el1']:.2f} kN·m;"
        f" largest |λ| {a.largest_eigenvalue:.2f} 1/s"
    )


def _agreement(result):
    """:func:`cranectl.studies.control_check.compare_models` on an optimum's references."""
    from cranectl.problem import bind
    from cranectl.simulation import SupplyProgram
    from cranectl.studies.control_check import compare_models

    tr = result.trajectory
    refs = np.vstack([tr["f1_ref"], tr["f2_ref"]])
    program = SupplyProgram(refs[:, 0].copy(), np.diff(refs, axis=1) / np.diff(tr.t))
    setup = bind(paper_problem("optimal.model=control"))
    return compare_models(setup, program, tr.t, "optimal start-up")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.control_model", description=__doc__)
    ap.add_argument("--N", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-compile", action="store_true", help="virtual machine only")
    args = ap.parse_args(argv)
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores; load {os.getloadavg()[0]:.2f}; "
          f"{info['date']}")  # fmt: skip
    modes = (False,) if args.no_compile else (False, True)
    rows = run(args.N, args.repeats, modes)
    print(report(rows, args.N))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
