"""Side by side: OCP build, build + cold solve, and the 30 s start-up, another tree vs this one.

``git worktree add /tmp/old_tree 6e8eae6`` (the last commit before the layered package),
then ``python -m benchmarks.ab_trees /tmp/old_tree [ROUNDS]``. Each side runs in its own
subprocess, alternating, so machine drift hits both equally; medians are printed, with
the iterations and cost of both (they must be equal for the comparison to mean anything).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parents[1])

#: One measurement, run with the tree to import first on sys.path.
CODE = r"""
import json, sys, time, warnings
sys.path.insert(0, sys.argv[1])
warnings.simplefilter("ignore")
import cranectl
from cranectl import Optimizer
from cranectl.problem import load_problem
p = load_problem(sys.argv[2] + "/problems/paper_startup.yaml")
t = time.perf_counter()
opt = Optimizer(bind(p), verbose=False)
build = time.perf_counter() - t
r = opt.solve()
total = time.perf_counter() - t - r.resimulation_time_s
t = time.perf_counter()
cranectl.simulate(p)
sim = time.perf_counter() - t
print(json.dumps({"build": build, "build_solve": total, "simulate_30s": sim,
                  "iters": r.solution.iterations, "cost": r.solution.cost}))
"""


def main(argv: list[str]) -> int:
    old_tree = argv[0]
    rounds = int(argv[1]) if len(argv) > 1 else 3
    out: dict[str, list[dict]] = {"old": [], "new": []}
    for _ in range(rounds):
        for side, path in (("old", old_tree), ("new", HERE)):
            cmd = [sys.executable, "-c", CODE, path, HERE]
            res = subprocess.run(cmd, capture_output=True, text=True, cwd="/tmp", check=True)
            out[side].append(json.loads(res.stdout.strip().splitlines()[-1]))
    for key in ("build", "build_solve", "simulate_30s"):
        old = statistics.median(r[key] for r in out["old"])
        new = statistics.median(r[key] for r in out["new"])
        print(f"{key:14s} old {old:.3f} s  new {new:.3f} s  new/old {new / old:.3f}")
    o, n = out["old"][0], out["new"][0]
    print(f"iterations {o['iters']} / {n['iters']}, cost {o['cost']!r} / {n['cost']!r}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
