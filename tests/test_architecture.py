"""The package's layers: every import points down, and no module imports itself in a circle.

The layer order is the README's "Architecture" section. Imports are read with ``ast``
(module granularity, function-level imports included), so a lazy import inside a function
cannot hide an upward edge.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "cranectl"

#: Highest first: a module may import its own layer and any layer after it.
LAYERS = (
    "cli",
    "studies",
    "control",
    "optimal",
    "transcription",
    "analysis",
    "simulation",
    "problem",
    "model",
    "leaf",  # errors, io, compiled
)
LEAF_MODULES = {"errors", "io", "compiled"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "top"
    return "leaf" if parts[1] in LEAF_MODULES else parts[1]


def _imports(module: str, path: Path) -> set[str]:
    """cranectl modules that ``module`` imports (resolved to the longest existing name)."""
    tree = ast.parse(path.read_text())
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            # "from . import errors" names a module; "from .x import f" a name in x.
            targets = [
                f"{stem}.{a.name}" if f"{stem}.{a.name}" in MODULES else stem for a in node.names
            ]
        for name in targets:
            while name and name not in MODULES and "." in name:
                name = name.rsplit(".", 1)[0]
            if name in MODULES and name != module and name.startswith("cranectl"):
                found.add(name)
    return found


def _graph() -> dict[str, set[str]]:
    graph = {m: _imports(m, p) for m, p in MODULES.items()}
    # A package's __init__ re-exports its own modules; the public cranectl/__init__ is
    # the top of everything. Neither is a design dependency of the modules below.
    return {m: {t for t in ts if not m == t.rsplit(".", 1)[0]} for m, ts in graph.items()}


def test_every_module_belongs_to_a_layer():
    unknown = {m for m in MODULES if _layer(m) not in (*LAYERS, "top")}
    assert not unknown, f"modules outside the layers {LAYERS}: {sorted(unknown)}"


def test_no_import_points_up():
    rank = {name: k for k, name in enumerate(LAYERS)}
    upward = []
    for module, targets in _graph().items():
        if _layer(module) == "top":
            continue
        for target in targets:
            if _layer(target) == "top" or rank[_layer(target)] < rank[_layer(module)]:
                upward.append(f"{module} -> {target}")
    assert not upward, "imports pointing up the layers:\n" + "\n".join(sorted(upward))


def test_transcription_knows_no_crane():
    allowed = {"transcription", "leaf"}
    crane = [
        f"{m} -> {t}"
        for m, ts in _graph().items()
        if _layer(m) == "transcription"
        for t in ts
        if _layer(t) not in allowed
    ]
    assert not crane, crane


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt) :] + [nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module)


def test_the_checker_sees_an_upward_and_a_circular_import(tmp_path):
    """The checks above can fail: a model module importing a study is caught."""
    fake = {
        "cranectl.model.a": tmp_path / "a.py",
        "cranectl.studies.b": tmp_path / "b.py",
    }
    fake["cranectl.model.a"].write_text("from ..studies import b\n")
    fake["cranectl.studies.b"].write_text("from ..model import a\n")
    globals()["MODULES"] = fake
    try:
        graph = _graph()
        assert graph["cranectl.model.a"] == {"cranectl.studies.b"}
        assert graph["cranectl.studies.b"] == {"cranectl.model.a"}
        with pytest.raises(AssertionError, match="pointing up"):
            test_no_import_points_up()
        with pytest.raises(pytest.fail.Exception, match="import cycle"):
            test_no_import_cycle()
    finally:
        globals()["MODULES"] = _modules()


def test_modules_are_readable_in_one_sitting():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > 400}
    assert not long, f"modules over 400 lines: {long}"


def _body_lines(node: ast.FunctionDef) -> int:
    """Lines of a function without its docstring."""
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    return 0 if not body else body[-1].end_lineno - body[0].lineno + 1


def test_long_functions_say_why():
    """A function body over 60 lines carries a ``# Long:`` comment saying why."""
    unexplained = []
    for module, path in MODULES.items():
        text = path.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef) and _body_lines(node) > 60:
                head = lines[node.lineno - 1 : node.lineno + 25]
                if not any(line.strip().startswith("# Long:") for line in head):
                    unexplained.append(f"{module}.{node.name} ({_body_lines(node)} lines)")
    assert not unexplained, unexplained


#: Names under which the layers above the model hold a crane vector (a state, an input, a
#: model or OCP parameter vector, a disturbance, or a model Function's named output) or an
#: array laid out like one (scales, bounds, Jacobians). Outside ``model/`` these are read by
#: name (``model.state(x).phi_dot``, ``model.index("u")``), never by position.
CRANE_VECTORS = frozenset(
    "x X Y q qd qdd xdot Xdot Ydot ydot X_init x0 X0 xf x_grid x_colloc x_nodes f f0 fs f_s "
    "supply tau tau_rate sway sig p ps P d state refs Xg w u U z Z x_lb x_ub scale x_scale "
    "T_y dpos dvel slope pos xs x_hat z_hat X_ref Y0 Y_init f_end end_f qd_end rhs M "
    "to_model from_model state_scale defect_scale".split()
)
#: Layers whose vectors are not the crane's: the model owns the layout, and the
#: transcription is model-agnostic (its ``x`` is any OCP's).
_LAYOUT_OWNERS = {"model", "transcription"}


#: Names of layout sizes: an index computed from them (``X[: model.nx]``, ``Y[nx : nx + 2]``)
#: is a position as much as an integer literal is.
_SIZES = frozenset("nx nu n_p nd ny nq _NX n_full".split())


def _is_integer_index(node: ast.AST) -> bool:
    """A position: an integer literal, a list of them, an expression of literals and layout
    sizes (``nx``, ``model.n_p``), or a slice whose given bounds are all positions."""
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        node = node.operand
    if isinstance(node, ast.Constant):
        return isinstance(node.value, int) and not isinstance(node.value, bool)
    if isinstance(node, (ast.List, ast.Tuple)):
        return bool(node.elts) and all(_is_integer_index(e) for e in node.elts)
    if isinstance(node, ast.Slice):
        bounds = [b for b in (node.lower, node.upper) if b is not None]
        return bool(bounds) and all(_is_integer_index(b) for b in bounds)
    return _is_size(node)


def _is_size(node: ast.AST) -> bool:
    """An expression of layout sizes and integer literals, with at least one size in it."""
    if isinstance(node, ast.Name):
        return node.id in _SIZES
    if isinstance(node, ast.Attribute):
        return node.attr in _SIZES
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub, ast.Mult)):
        sides = (node.left, node.right)
        literal = [isinstance(n, ast.Constant) and isinstance(n.value, int) for n in sides]
        known = all(lit or _is_size(n) for lit, n in zip(literal, sides, strict=True))
        return known and not all(literal)
    return False


def _vector_name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Call):
        return _vector_name(node.func)
    return None


def crane_subscripts(source: str) -> list[str]:
    """``line: expression`` of every integer subscript of a crane vector in ``source``.

    The first index is the vector's own axis (``X[12:14, 0]`` counts, ``X[:, -1]`` does
    not: a time index).
    """
    hits = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Subscript) or _vector_name(node.value) not in CRANE_VECTORS:
            continue
        index = node.slice.elts[0] if isinstance(node.slice, ast.Tuple) else node.slice
        if _is_integer_index(index):
            hits.append(f"{node.lineno}: {ast.unparse(node)}")
    return hits


def crane_subscripts_in(package: Path) -> dict[str, list[str]]:
    """:func:`crane_subscripts` of every module of ``package`` outside the layout owners."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package)
        if len(rel.parts) > 1 and rel.parts[0] not in _LAYOUT_OWNERS:
            hits = crane_subscripts(path.read_text())
            if hits:
                out[str(rel)] = hits
    return out


def test_no_integer_subscript_of_a_crane_vector():
    """Outside ``model/`` and ``transcription/`` a crane vector is read by name, not by
    position (issues #19, #25): no integer literal, index list or slice from layout sizes."""
    found = crane_subscripts_in(PACKAGE)
    assert not found, (
        "crane vectors indexed by position (use model.state(x).name, model.index(name), "
        "model.split(X), a Names layout):\n" + "\n".join(f"{m}: {h}" for m, h in found.items())
    )


def test_the_subscript_check_sees_a_planted_index():
    planted = "def f(model, x, sol):\n    a = x[6] + sol.x_grid[12:14, 0]\n    return a\n"
    assert crane_subscripts(planted) == ["2: x[6]", "2: sol.x_grid[12:14, 0]"]
    named = "def f(model, x, X, k):\n    return model.state(x).phi_dot + X[:, -1] + x[k]\n"
    assert crane_subscripts(named) == []
    sizes = "def f(m, X, x0, nx):\n    return X[: m.nx], X[nx : nx + 2], x0[[0, 1, 4]], X[k:]\n"
    assert crane_subscripts(sizes) == ["2: X[:m.nx]", "2: X[nx:nx + 2]", "2: x0[[0, 1, 4]]"]


def test_the_subscript_check_walks_every_layer_but_the_owners(tmp_path):
    """A planted index in optimal/ is found; the same line in model/ (the owner) is not."""
    for layer in ("optimal", "model", "transcription"):
        (tmp_path / layer).mkdir()
        (tmp_path / layer / "planted.py").write_text("def f(X):\n    return X[12:14]\n")
    assert crane_subscripts_in(tmp_path) == {"optimal/planted.py": ["2: X[12:14]"]}


def ocp_constructions(package: Path) -> list[str]:
    """``module:line`` of every call of the transcription's ``OCP(...)`` outside it."""
    found = []
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package)
        if rel.parts[0] == "transcription":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and _vector_name(node.func) == "OCP":
                found.append(f"{rel}:{node.lineno}")
    return found


def test_the_crane_ocp_is_constructed_in_one_place():
    """One statement (issue #25): the open loop on either model, the IPOPT MPC and the
    real-time MPC are roles of :func:`cranectl.optimal.statement.crane_statement`."""
    found = ocp_constructions(PACKAGE)
    assert len(found) == 1 and found[0].startswith("optimal/statement.py:"), found


def test_the_construction_check_sees_a_planted_ocp(tmp_path):
    for layer in ("control", "transcription"):
        (tmp_path / layer).mkdir()
        (tmp_path / layer / "m.py").write_text("def f(F):\n    return OCP(dynamics=F, T=1)\n")
    assert ocp_constructions(tmp_path) == ["control/m.py:2"]
