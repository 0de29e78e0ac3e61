"""Wall time of the robust start-up's continuation, old tree against new:
``python -m benchmarks.robust_continuation [TREE ...] [--set KEY=VALUE ...]``.

For each ``TREE`` (a checkout's root, default this one; ``git worktree add /tmp/old
<commit>`` gives an older one) a fresh process solves ``problems/paper_startup_robust.yaml``'s
nominal OCP, builds the :class:`~cranectl.optimal.robust.RobustOptimizer` from that
solution and runs its continuation (:data:`~cranectl.optimal.robust.CONTINUATION`),
printing the build time, the continuation's wall time, the IPOPT time inside it (the sum of
the solves' ``solve_time_s``) and the rest, which is what the continuation spends outside
the NLP solver (statements rebuilt per step, in trees before issue #19). The trees run one
after another in the same invocation, so they see the same machine load; say ``uptime``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_CHILD = r"""
import json, sys, time, warnings
from pathlib import Path
from cranectl.problem import load_problem
from cranectl.optimal import Optimizer
from cranectl.optimal.robust import RobustOptimizer

warnings.simplefilter("ignore")
tree, overrides = Path(sys.argv[1]), sys.argv[2:]
problem = load_problem(tree / "problems" / "paper_startup_robust.yaml", overrides)
nominal = Optimizer(bind(problem), verbose=False).solve().solution
start = time.perf_counter()
robust = RobustOptimizer(bind(problem), nominal=nominal)
build = time.perf_counter() - start
solves = []
solve = robust.transcription.solve
def timed(*args, **kwargs):
    sol = solve(*args, **kwargs)
    solves.append(sol.solve_time_s)
    return sol
robust.transcription.solve = timed
start = time.perf_counter()
result = robust.solve()
wall = time.perf_counter() - start
print(json.dumps({"build_s": build, "continuation_s": wall, "ipopt_s": sum(solves),
                  "steps": robust.continuation,
                  "residual_sway_rad": result.metrics["residual_sway_rad"]}))
"""


def run(tree: Path, overrides: list[str]) -> dict:
    """One tree's figures, measured in a fresh process importing that tree's cranectl."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(tree), *overrides],
        cwd=tree, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    cut = args.index("--set") if "--set" in args else len(args)
    overrides = args[cut + 1 :]
    trees = [Path(a) for a in args[:cut]] or [ROOT]
    print(f"load: {os.getloadavg()[0]:.2f} {time.strftime('%H:%M:%S')}; overrides {overrides}")
    print("| tree | build [s] | continuation [s] | IPOPT in it [s] | rest [s] | steps |")
    print("|---|---|---|---|---|---|")
    for tree in trees:
        r = run(tree.resolve(), overrides)
        rest = r["continuation_s"] - r["ipopt_s"]
        steps = "; ".join(f"{s:g}: {st} {it}" for s, st, it in r["steps"])
        print(f"| {tree} | {r['build_s']:.1f} | {r['continuation_s']:.1f} | "
              f"{r['ipopt_s']:.1f} | {rest:.1f} | {steps} |")  # fmt: skip
        print(f"  residual sway {r['residual_sway_rad']:.3g} rad", file=sys.stderr)


if __name__ == "__main__":
    main()
