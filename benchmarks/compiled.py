"""Compiled interval functions (``Optimizer(compile=True)``) against CasADi's VM.

Per grid size N: the first compiled build, into an empty cache directory, generates and
compiles the C code; every later build loads the cached library. Each repeat then builds
and solves cold once with the virtual machine and once compiled (cached), in turn, so
their ratio is measured side by side, and re-solves warm for the two changed cranes of
:mod:`benchmarks.optimal_control`. Break-even: the compile time over the time one
compiled build + cold solve saves.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field

from cranectl.optimal import Optimizer
from cranectl.problem import bind

from .common import fmt_ratio, fmt_time, median, per_call_ms, table
from .optimal_control import WARM_CASES, problem_for


@dataclass
class CompiledResult:
    N: int
    first_build: float = float("nan")
    vm_total: list[float] = field(default_factory=list)
    build: list[float] = field(default_factory=list)
    cold: list[float] = field(default_factory=list)
    iterations: int = -1
    ratios: list[float] = field(default_factory=list)  # VM / compiled, same repeat
    warm: dict[str, list[float]] = field(default_factory=dict)
    warm_iterations: dict[str, int] = field(default_factory=dict)
    hess_ms: tuple[float, float] = (float("nan"), float("nan"))  # VM, compiled
    failures: list[str] = field(default_factory=list)


def run(Ns=(25, 50, 100, 200, 400), *, repeats: int = 3, log=print) -> dict[int, CompiledResult]:
    results: dict[int, CompiledResult] = {}
    previous = os.environ.get("CRANECTL_CACHE")
    with tempfile.TemporaryDirectory(prefix="cranectl-bench-cache-") as cache:
        os.environ["CRANECTL_CACHE"] = cache  # empty: the first build compiles
        try:
            for N in Ns:
                results[N] = _grid(N, repeats, log)
        finally:
            if previous is None:
                os.environ.pop("CRANECTL_CACHE", None)
            else:
                os.environ["CRANECTL_CACHE"] = previous
    return results


def _grid(N: int, repeats: int, log) -> CompiledResult:
    r = CompiledResult(N)
    problem = problem_for(N)
    first = Optimizer(bind(problem), verbose=False, compile=True)
    r.first_build = first.build_time_s
    log(f"  N={N:4d} compiled: first build (compiles) {fmt_time(r.first_build)}")
    for rep in range(repeats):
        try:
            vm = Optimizer(bind(problem), verbose=False)
            vm_res = vm.solve()
            opt = Optimizer(bind(problem), verbose=False, compile=True)
            res = opt.solve()
        except Exception as exc:  # noqa: BLE001 - a failed solve is a result too
            r.failures.append(f"{exc}"[:200])
            continue
        r.vm_total.append(vm.build_time_s + vm_res.solve_time_s)
        r.build.append(opt.build_time_s)
        r.cold.append(res.solve_time_s)
        r.ratios.append(r.vm_total[-1] / (opt.build_time_s + res.solve_time_s))
        r.iterations = res.solution.iterations
        r.hess_ms = tuple(
            per_call_ms(o.transcription.solver.stats(), "nlp_hess_l") for o in (vm, opt)
        )
        log(
            f"  N={N:4d} rep {rep + 1}: VM {fmt_time(r.vm_total[-1])}, compiled build "
            f"{fmt_time(opt.build_time_s)} + cold {fmt_time(res.solve_time_s)}"
        )
        for key, override in WARM_CASES.items():
            try:
                w = opt.solve(problem_for(N, override), warm_start=res.solution)
            except Exception as exc:  # noqa: BLE001
                r.failures.append(f"warm {key}: {exc}"[:200])
                continue
            r.warm.setdefault(key, []).append(w.solve_time_s)
            r.warm_iterations[key] = w.solution.iterations
    return r


def report(results: dict[int, CompiledResult]) -> str:
    rows = []
    for N, r in results.items():
        if not r.cold:
            rows.append([N, fmt_time(r.first_build), *["-"] * 8, "; ".join(r.failures)])
            continue
        total = median(r.build) + median(r.cold)
        saved = median(r.vm_total) - total
        breakeven = f"{r.first_build / saved:.0f} solves" if saved > 0 else "never"
        warm = [
            f"{fmt_time(median(r.warm[k]))} ({r.warm_iterations[k]} it)" if k in r.warm else "-"
            for k in WARM_CASES
        ]
        rows.append(
            [
                N,
                fmt_time(r.first_build),
                fmt_time(median(r.build)),
                f"{fmt_time(median(r.cold))} ({r.iterations} it)",
                fmt_time(total),
                fmt_time(median(r.vm_total)),
                f"{fmt_ratio(median(r.ratios))} ({fmt_ratio(min(r.ratios))}–"
                f"{fmt_ratio(max(r.ratios))})",
                f"{r.hess_ms[0]:.1f} → {r.hess_ms[1]:.1f} ms",
                *warm,
                breakeven,
            ]
        )
    return table(
        [
            "N",
            "first build (compiles)",
            "cached build",
            "cold solve",
            "build + cold",
            "VM build + cold",
            "VM / compiled (same round)",
            "Hessian per call",
            *[f"warm {k}" for k in WARM_CASES],
            "break-even",
        ],
        rows,
        "Compiled interval functions and derivatives (`Optimizer(compile=True)`, gcc -O1, "
        "cached on disk) against CasADi's virtual machine; "
        "goals at N = 100: build + cold ≤ 2 s, warm ≤ 0.3 s",
    )
