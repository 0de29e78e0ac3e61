"""``python -m benchmarks.solvers``: output evaluation, the IDAS floor, and the backends.

1. ``Simulator.run`` of the paper's 30 s direct-on-line start-up (12001 outputs) against its
   integration alone, with the outputs on CasADi's virtual machine and compiled (cached),
   side by side in each round; and IDAS compiled against its floor (its right-hand-side and
   Jacobian calls times their compiled per-call cost).
2. Every solver backend on the same OCP: the container crane of Augustin & Maurer
   (collocation N = 50 and multiple shooting N = 50, RK4 4 substeps), cold, warm (same
   problem), and the real-time iteration (one SQP step, from a neighbouring target).
3. ``--crane N``: the paper's start-up with IPOPT and Fatrop on the collocation NLP.
"""

from __future__ import annotations

import argparse
import sys
import time

import casadi as ca
import numpy as np

from cranectl.problem import bind

from .common import fmt_time, machine, median, paper_problem, table


def outputs_rounds(repeats: int = 7, rtol: float = 3e-9) -> str:
    """Run incl. outputs / integration, VM and compiled outputs, and the IDAS floor."""
    from cranectl.model import build_model
    from cranectl.problem import parameter_vector
    from cranectl.problem.setup import initial_state, rated_frequencies
    from cranectl.simulation import Simulator, SupplyProgram, output_grid

    problem = paper_problem()
    model, p = build_model(problem.model), parameter_vector(problem)
    grid, x0 = output_grid(problem, None), initial_state(problem)
    supply = SupplyProgram.constant(rated_frequencies(problem), len(grid) - 1)
    sims = {
        "outputs on the VM": Simulator(model, grid, "idas", rtol, rtol * 1e-2),
        "outputs compiled": Simulator(model, grid, "idas", rtol, rtol * 1e-2, compile_outputs=True),
        "all compiled": Simulator(model, grid, "idas", rtol, rtol * 1e-2, compile=True),
    }
    runs = {k: ([], []) for k in sims}
    stats = {}
    for _ in range(repeats):
        for name, sim in sims.items():
            start = time.perf_counter()
            tr = sim.run(x0, p, supply)
            runs[name][0].append(time.perf_counter() - start)
            runs[name][1].append(tr.stats["wall_time_s"])
            stats[name] = tr.stats
    rows = []
    for name, (full, integ) in runs.items():
        ratio = np.array(full) / np.array(integ)
        rows.append([name, fmt_time(median(full)), fmt_time(median(integ)),
                     f"{median(ratio):.2f}", f"{ratio.min():.2f}–{ratio.max():.2f}"])  # fmt: skip
    text = table(
        ["IDAS rtol 3e-9", "run incl. outputs", "integrate", "ratio (median)", "min–max"],
        rows,
        "Simulator.run / integration, same rounds (goal ≤ 1.3)",
    )
    # The floor: the compiled rhs and Jacobian of the integrated ODE, per call.
    X = ca.SX.sym("X", 14)
    ode = ca.vertcat(model.f(X[:12], X[12:], p), 0, 0)
    jit = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"]}}
    rhs = ca.Function("rhs", [X], [ode], jit)
    jac = ca.Function("ode_jac", [X], [ca.jacobian(ode, X)], jit)
    tr = sims["all compiled"].run(x0, p, supply)
    Xs = np.vstack([tr[n] for n in model.state_names] + [tr["f1"], tr["f2"]])
    per = [_per_call(f, Xs, repeats) for f in (rhs, jac)]
    st = stats["all compiled"]
    n_rhs, n_jac = int(st.get("nfevals", 0)), int(st.get("n_call_jacF", 0))
    floor = n_rhs * per[0] + n_jac * per[1]
    idas = median(runs["all compiled"][1])
    return text + (
        f"\n\nIDAS floor (all compiled): {n_rhs} rhs calls × {1e6 * per[0]:.2f} µs + {n_jac} "
        f"Jacobian calls × {1e6 * per[1]:.2f} µs = {fmt_time(floor)}; IDAS {fmt_time(idas)}: "
        f"ratio {idas / floor:.2f} (goal ≤ 1.5)."
    )


def _per_call(fun: ca.Function, X: np.ndarray, repeats: int) -> float:
    mapped = fun.map(X.shape[1])
    mapped(X)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        mapped(X)
        times.append(time.perf_counter() - start)
    return median(times) / X.shape[1]


def backend_rounds(repeats: int = 5) -> str:
    """Container crane: every backend cold, warm and (SQP) one RTI step, same rounds."""
    sys.path.insert(0, "tests")
    from test_collocation import CRANE_GUESS, crane_ocp

    from cranectl.transcription import Collocation, MultipleShooting, Transcription

    cases = [
        ("collocation", Collocation(N=50), "ipopt"),
        ("collocation", Collocation(N=50), "fatrop"),
        ("multiple_shooting", MultipleShooting(N=50, substeps=4), "ipopt"),
        ("multiple_shooting", MultipleShooting(N=50, substeps=4), "fatrop"),
        ("multiple_shooting", MultipleShooting(N=50, substeps=4), "sqp"),
    ]
    ocp = crane_ocp(parametric_target=True)
    built = {}
    for name, method, solver in cases:
        start = time.perf_counter()
        tr = Transcription(ocp, method, verbose=False, solver=solver)
        built[(name, solver)] = (tr, time.perf_counter() - start)
    times: dict = {k: {"cold": [], "warm": [], "rti": []} for k in built}
    results = {}
    for _ in range(repeats):
        for key, (tr, _) in built.items():
            cold = tr.solve(p=[10.0], guess=CRANE_GUESS)
            near = tr.solve(p=[9.5], warm_start=cold)
            times[key]["cold"].append(cold.solve_time_s)
            times[key]["warm"].append(near.solve_time_s)
            if key[1] == "sqp":
                step = tr.rti_step([10.0], near)
                times[key]["rti"].append(step.solve_time_s)
            results[key] = (cold, near)
    ref = {k[0]: results[k][0].cost for k in results if k[1] == "ipopt"}
    rows = []
    for key, t in times.items():
        cold, near = results[key]
        rows.append([
            f"{key[0]}, {key[1]}", fmt_time(built[key][1]), fmt_time(median(t["cold"])),
            cold.iterations, fmt_time(median(t["warm"])), near.iterations,
            fmt_time(median(t["rti"])) if t["rti"] else "-",
            f"{abs(cold.cost / ref[key[0]] - 1):.1e}", cold.status,
        ])  # fmt: skip
    return table(
        ["transcription, backend", "build", "cold", "it", "warm (x1 = 9.5)", "it",
         "RTI step", "|Δcost| / IPOPT", "status"],
        rows,
        "Container crane, N = 50 (x1(t_f) = 10; warm: the target moved to 9.5)",
    )  # fmt: skip


def crane_rounds(N: int, solvers: tuple[str, ...]) -> str:
    """The paper's start-up on the collocation NLP with each backend (one solve each)."""
    from cranectl.optimal import Optimizer

    rows = []
    for solver in solvers:
        problem = paper_problem(f"optimal.collocation.intervals={N}", f"optimal.solver={solver}")
        start = time.perf_counter()
        opt = Optimizer(bind(problem), verbose=False)
        build = time.perf_counter() - start
        res = opt.solve()
        m = res.metrics
        rows.append([solver, fmt_time(build), fmt_time(res.solve_time_s),
                     res.solution.iterations, f"{res.solution.cost:.8g}",
                     f"{m['residual_sway_rad']:.2e}",
                     f"{m['peak_elastic_torque_slew_Nm']:.6g}"])  # fmt: skip
    return table(
        ["backend", "build", "cold solve", "it", "cost", "residual sway", "peak M_el1 [N m]"],
        rows,
        f"Paper start-up, collocation Radau 3, N = {N}, VM",
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.solvers", description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--crane", type=int, metavar="N", help="also the paper's start-up at N")
    ap.add_argument("--skip-sim", action="store_true", help="no output-evaluation rounds")
    args = ap.parse_args(argv)
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores (shared); date: {info['date']}\n")
    if not args.skip_sim:
        print(outputs_rounds(args.repeats) + "\n", flush=True)
    print(backend_rounds(args.repeats) + "\n", flush=True)
    if args.crane:
        print(crane_rounds(args.crane, ("ipopt", "fatrop")), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
