"""The layout of the Python package amfmu: its imports form no cycle (each module's imports of
the package's own modules, at module level and inside functions, read with ast), and no source
file is over about 500 lines (MAX_LINES) without saying why in its docstring's first line."""
import ast
from pathlib import Path

import amfmu

PACKAGE = Path(amfmu.__file__).resolve().parent
MAX_LINES = 520


def _modules() -> dict[str, Path]:
    """Dotted module name (amfmu.x, amfmu.sweep.y; a package by its own name) -> its file."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        rel = p.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = p
    return out


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute name of `from <level dots><name> import ...` inside `module`."""
    base = module.split(".") if is_package else module.split(".")[:-1]
    if level > 1:
        base = base[:len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def imports(modules: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the package's modules it imports (anywhere in its source)."""
    graph = {}
    for mod, path in modules.items():
        is_package = path.name == "__init__.py"
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom):
                if node.level == 0:
                    if not (node.module or "").startswith("amfmu"):
                        continue
                    target = node.module
                else:
                    target = _resolve(mod, is_package, node.level, node.module)
                # `from . import x` and `from .pkg import x`: x is a module when there is one
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    deps.add(sub if sub in modules else target)
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.split(".")[0] == "amfmu"}
        # a package's own __init__ is what importing any of its modules runs first: not an edge
        graph[mod] = {d for d in deps if d in modules and d != mod and not mod.startswith(d + ".")}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                return stack[stack.index(d):] + [d]
            if d not in state:
                found = visit(d)
                if found:
                    return found
        stack.pop()
        state[m] = "done"
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def test_the_import_graph_is_acyclic():
    modules = _modules()
    graph = imports(modules)
    assert "amfmu.cli" in graph and graph["amfmu.cli"], "the walk found no imports"
    cycle = _cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_walk_sees_a_cycle():
    """The check itself: a cycle through a function-level import is found."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
    assert _resolve("amfmu.sweep.cli", False, 2, "native") == "amfmu.native"
    assert _resolve("amfmu.sweep", True, 1, "spec") == "amfmu.sweep.spec"


def test_no_source_file_is_long_without_a_reason():
    long = {}
    for mod, path in _modules().items():
        n = len(path.read_text().splitlines())
        if n > MAX_LINES:
            doc = ast.get_docstring(ast.parse(path.read_text())) or ""
            first = doc.splitlines()[0] if doc else ""
            if "long:" not in first.lower():
                long[mod] = n
    assert not long, f"over {MAX_LINES} lines without 'long: <why>' in the docstring's first line: {long}"
