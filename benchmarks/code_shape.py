"""The code's shape, for before/after notes: ``python -m benchmarks.code_shape [PACKAGE]``.

Prints the module count and sizes, the largest functions, the ``bind(`` call sites, and the
integer subscripts of crane vectors outside ``model/`` (the walker of
``tests/test_architecture.py``). ``PACKAGE`` defaults to this tree's ``cranectl``; give an
older checkout's (``git worktree add /tmp/old <commit>``) to compare.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _walker():
    spec = importlib.util.spec_from_file_location("arch", ROOT / "tests" / "test_architecture.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.crane_subscripts_in


def shape(package: Path) -> dict:
    """Module sizes, function sizes and ``bind(`` calls of ``package``."""
    modules, functions, binds = {}, [], []
    for path in sorted(package.rglob("*.py")):
        rel = str(path.relative_to(package))
        text = path.read_text()
        modules[rel] = len(text.splitlines())
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                functions.append((node.end_lineno - node.lineno + 1, f"{rel}:{node.name}"))
            if isinstance(node, ast.Call):
                name = getattr(node.func, "id", getattr(node.func, "attr", None))
                if name == "bind":
                    binds.append(f"{rel}:{node.lineno}")
    return {"modules": modules, "functions": sorted(functions, reverse=True), "binds": binds}


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    package = Path(args[0]) if args else ROOT / "cranectl"
    s = shape(package)
    sizes = sorted(s["modules"].values())
    largest = sorted(s["modules"].items(), key=lambda kv: -kv[1])[:5]
    print(
        f"modules: {len(sizes)}, lines: {sum(sizes)}, median {sizes[len(sizes) // 2]}, "
        f"largest: {', '.join(f'{m} {n}' for m, n in largest)}"
    )
    print("largest functions: " + ", ".join(f"{name} {n}" for n, name in s["functions"][:8]))
    files = sorted({b.split(":")[0] for b in s["binds"]})
    print(f"bind( call sites: {len(s['binds'])} in {len(files)} modules: {', '.join(s['binds'])}")
    hits = _walker()(package)
    total = sum(len(h) for h in hits.values())
    per = ", ".join(f"{m} {len(h)}" for m, h in sorted(hits.items(), key=lambda kv: -len(kv[1])))
    print(f"integer subscripts of crane vectors outside model/: {total} ({per})")


if __name__ == "__main__":
    main()
