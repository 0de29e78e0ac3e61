"""The start-up OCP (``problems/paper_startup.yaml``): build and solve, cold and warm, vs N.

Per grid size N (degree 3, Radau) and repeat: build an :class:`cranectl.optimal.Optimizer`
(``build_time_s``), solve cold (``solve_time_s``: IPOPT's wall time; the IDAS
re-simulation of the optimal commands is reported apart), then re-solve warm from that
solution, without rebuilding, for a heavier load (``crane.m=2500``) and for a longer rope
(``initial.u0=22``). The first warm solve builds the warm-start ``nlpsol`` once (IPOPT
options are fixed per instance): that one-off cost is reported apart too.

When rockit is installed, the cold cranectl solve and a cold rockit solve of the same
problem (:mod:`benchmarks.peer`) alternate in every repeat for the grids in ``peer_N``,
so their ratio is measured side by side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cranectl.optimal import Optimizer
from cranectl.problem import bind

from . import peer
from .common import fmt_ratio, fmt_time, loglog_slope, median, paper_problem, spread, table

WARM_CASES = {"m=2500": "crane.m=2500", "u0=22": "initial.u0=22"}


@dataclass
class GridResult:
    N: int
    build: list[float] = field(default_factory=list)
    cold: list[float] = field(default_factory=list)
    resim: list[float] = field(default_factory=list)
    iterations: int = -1
    cost: float = float("nan")
    warm_build: list[float] = field(default_factory=list)
    warm: dict[str, list[float]] = field(default_factory=dict)
    warm_iterations: dict[str, int] = field(default_factory=dict)
    warm_cold_iterations: dict[str, int] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    solution: object = None  # last cold OCPResult

    @property
    def to_solution(self) -> list[float]:
        return [b + c for b, c in zip(self.build, self.cold, strict=False)]


@dataclass
class PeerResult:
    N: int
    cranectl_total: list[float] = field(default_factory=list)
    rockit_build: list[float] = field(default_factory=list)
    rockit_solve: list[float] = field(default_factory=list)
    rockit_total: list[float] = field(default_factory=list)
    ratios: list[float] = field(default_factory=list)  # rockit / cranectl, same repeat
    rockit_iterations: int = -1
    rockit_cost: float = float("nan")
    cost_rel_diff: float = float("nan")
    state_diff: float = float("nan")  # max |Δx| / x_scale on the grid
    control_diff: float = float("nan")  # max |Δw| / u_scale
    variant: str = "expand=True, detect_simple_bounds=True"
    error: str = ""


@dataclass
class OCPBenchmark:
    grids: dict[int, GridResult]
    peers: dict[int, PeerResult]
    exponent: float
    peer_note: str = ""


def problem_for(N: int, *extra: str):
    return paper_problem(
        f"optimal.collocation.intervals={N}", "optimal.collocation.degree=3", *extra
    )


def compare(cranectl_sol, rockit_res, x_scale, u_scale) -> tuple[float, float, float]:
    """(relative cost difference, max scaled state difference, max scaled control diff)."""
    dc = abs(rockit_res.cost - cranectl_sol.cost) / max(abs(cranectl_sol.cost), 1e-12)
    sx = np.asarray(x_scale, float)[:, None]
    su = np.asarray(u_scale, float)[:, None]
    dx = float(np.max(np.abs(rockit_res.x_grid - cranectl_sol.x_grid) / sx))
    du = float(np.max(np.abs(rockit_res.u - cranectl_sol.u) / su))
    return float(dc), dx, du


def run(
    Ns=(25, 50, 100, 200, 400),
    *,
    repeats: int = 3,
    peer_N=(25,),
    peer_repeats: int | None = None,
    warm: bool = True,
    cold_of_warm_cases: bool = True,
    log=print,
) -> OCPBenchmark:
    grids: dict[int, GridResult] = {}
    peers: dict[int, PeerResult] = {}
    have_rockit = peer.available()
    note = "" if have_rockit else "rockit not installed (pip install rockit-meco): peer skipped"
    for N in Ns:
        g = grids[N] = GridResult(N)
        problem = problem_for(N)
        warm_problems = {k: problem_for(N, v) for k, v in WARM_CASES.items()}
        do_peer = have_rockit and N in peer_N
        pr = peers.setdefault(N, PeerResult(N)) if do_peer else None
        n_peer = repeats if peer_repeats is None else peer_repeats
        for rep in range(repeats):
            opt = Optimizer(bind(problem), verbose=False)
            try:
                res = opt.solve()
            except Exception as exc:  # noqa: BLE001 - a failed solve is a result too
                g.failures.append(f"cold: {exc}"[:200])
                continue
            g.build.append(opt.build_time_s)
            g.cold.append(res.solve_time_s)
            g.resim.append(res.resimulation_time_s)
            g.iterations, g.cost, g.solution = res.solution.iterations, res.solution.cost, res
            log(
                f"  N={N:4d} rep {rep + 1}: build {fmt_time(opt.build_time_s)}, cold "
                f"{fmt_time(res.solve_time_s)} ({res.solution.iterations} it)"
            )
            if warm:
                for key, p2 in warm_problems.items():
                    try:
                        w = opt.solve(p2, warm_start=res.solution)
                    except Exception as exc:  # noqa: BLE001
                        g.failures.append(f"warm {key}: {exc}"[:200])
                        continue
                    g.warm.setdefault(key, []).append(w.solve_time_s)
                    g.warm_iterations[key] = w.solution.iterations
                g.warm_build.append(getattr(opt.transcription, "warm_build_time_s", np.nan))
            if pr is not None and rep < n_peer:
                _peer_round(pr, problem, opt, res, log)
        if warm and cold_of_warm_cases and g.solution is not None and repeats:
            # Iterations of a cold solve of each changed problem, for the warm-start gain.
            for key, p2 in warm_problems.items():
                try:
                    c = Optimizer(bind(p2), verbose=False).solve()
                    g.warm_cold_iterations[key] = c.solution.iterations
                except Exception as exc:  # noqa: BLE001
                    g.failures.append(f"cold {key}: {exc}"[:200])
    ns = [N for N in Ns if grids[N].to_solution]
    exponent = loglog_slope(ns, [median(grids[N].to_solution) for N in ns])
    return OCPBenchmark(grids, peers, exponent, note)


def _peer_round(pr: PeerResult, problem, opt, res, log) -> None:
    pr.cranectl_total.append(opt.build_time_s + res.solve_time_s)
    try:
        rk = peer.solve_with_rockit(problem)
    except Exception as exc:  # noqa: BLE001 - report, do not crash the benchmark
        pr.error = f"{type(exc).__name__}: {exc}"[:300]
        log(f"  rockit failed: {pr.error}")
        return
    pr.rockit_build.append(rk.build_time_s)
    pr.rockit_solve.append(rk.solve_time_s)
    pr.rockit_total.append(rk.total_time_s)
    pr.ratios.append(rk.total_time_s / pr.cranectl_total[-1])
    pr.rockit_iterations, pr.rockit_cost = rk.iterations, rk.cost
    o = opt.crane_ocp.ocp
    pr.cost_rel_diff, pr.state_diff, pr.control_diff = compare(
        res.solution, rk, o.x_scale, o.u_scale
    )
    if not rk.success:
        pr.error = "rockit/IPOPT did not report success"
    log(
        f"  N={pr.N:4d} rockit: build {fmt_time(rk.build_time_s)}, solve "
        f"{fmt_time(rk.solve_time_s)} ({rk.iterations} it), Δcost {pr.cost_rel_diff:.1e}"
    )


def report(b: OCPBenchmark) -> str:
    rows = []
    for N, g in b.grids.items():
        rows.append(
            [
                N,
                fmt_time(median(g.build)),
                fmt_time(median(g.cold)),
                spread(g.cold),
                g.iterations,
                f"{g.cost:.6g}",
                fmt_time(median(g.to_solution)),
                fmt_time(median(g.resim)),
                len(g.cold),
            ]
        )
    out = [
        table(
            [
                "N",
                "build",
                "cold solve",
                "cold min–max",
                "iter",
                "cost",
                "build + cold",
                "re-simulation",
                "repeats",
            ],
            rows,
            "OCP start-up, degree 3 Radau: build and cold solve (medians; cranectl's "
            "default of 2 threads for the interval derivatives, IPOPT/MUMPS on one)",
        )
    ]
    out.append(
        f"Growth exponent of (build + cold solve) vs N, least squares on log-log over "
        f"N = {', '.join(str(n) for n, g in b.grids.items() if g.to_solution)}: "
        f"**{b.exponent:.2f}**"
    )
    wrows = []
    for N, g in b.grids.items():
        if not g.warm:
            continue
        cells = [N, fmt_time(median(g.warm_build))]
        for key in WARM_CASES:
            t = g.warm.get(key, [])
            it = g.warm_iterations.get(key, "-")
            cit = g.warm_cold_iterations.get(key, "-")
            cells += [fmt_time(median(t)), f"{it} (cold {cit})"]
            cells.append(fmt_ratio(median(g.cold) / median(t)) if t else "-")
        wrows.append(cells)
    if wrows:
        heads = ["N", "warm nlpsol build (once)"]
        for key in WARM_CASES:
            heads += [f"warm {key}", "iter", "cold/warm"]
        out.append(
            table(heads, wrows, "Warm re-solves (no rebuild) from the nominal cold solution")
        )
    prow = []
    for N, p in b.peers.items():
        if not p.rockit_total:
            prow.append([N, "-", "-", "-", "-", "-", "-", "-", p.error or "no run"])
            continue
        g = b.grids[N]
        prow.append(
            [
                N,
                f"{fmt_time(median(g.build))} + {fmt_time(median(g.cold))}",
                f"{fmt_time(median(p.rockit_build))} + {fmt_time(median(p.rockit_solve))}",
                fmt_time(median(p.cranectl_total)),
                fmt_time(median(p.rockit_total)),
                f"{fmt_ratio(median(p.ratios))} ({fmt_ratio(min(p.ratios))}–"
                f"{fmt_ratio(max(p.ratios))}, {len(p.ratios)} rounds)",
                f"{g.iterations} / {p.rockit_iterations}",
                f"{p.cost_rel_diff:.1e} / {p.state_diff:.1e} / {p.control_diff:.1e}",
                p.error or "",
            ]
        )
    if prow:
        out.append(
            table(
                [
                    "N",
                    "cranectl build + solve",
                    "rockit build + solve",
                    "cranectl to solution",
                    "rockit to solution",
                    "rockit / cranectl (same round)",
                    "iter c / r",
                    "Δcost rel / Δx / Δw",
                    "note",
                ],
                prow,
                "Peer, same problem, cold (goal: cranectl ≥ 2× faster to a solution); "
                "rockit DirectCollocation(M=1, degree=3, radau), "
                + next(iter(b.peers.values())).variant
                + "; both with the same IPOPT options (MUMPS with AMD ordering); rockit's "
                "functions on one thread, cranectl's interval derivatives on 2",
            )
        )
    if b.peer_note:
        out.append(b.peer_note)
    fails = [f"N={N}: {f}" for N, g in b.grids.items() for f in g.failures]
    if fails:
        out.append("Failures:\n" + "\n".join(fails))
    return "\n\n".join(out)
