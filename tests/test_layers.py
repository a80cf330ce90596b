"""The package's layers as docs/architecture.md draws them: every import of src/quadgen/ (those
inside functions too) read from the source and held to the table there, no cycle among the
modules, and no module using another's private names."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "quadgen"


def allowed() -> dict[str, set[str]]:
    """The table of docs/architecture.md's "Layers": {module: the modules it may import}."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("## Layers", 1)[1].split("\n## ", 1)[0]
    table = {}
    for row in re.findall(r"^\| `(\w+)`[^|]* \|([^|]*)\|$", section, re.M):
        table[row[0]] = set(re.findall(r"`(\w+)`", row[1]))
    return table


def modules() -> dict[str, Path]:
    """Every module of the package by its dotted name."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def layer(module: str) -> str:
    """The row of the table a module belongs to: quadgen.control.lqr is in `control`."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "quadgen"


def imports(module: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The package's modules that `module` imports anywhere in its source."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([node.module] if node.module else []))
            # `from quadgen import runtime` imports the module quadgen.runtime
            found |= {f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names}
    return {name for name in found if name in known and name != module}


GRAPH = {module: imports(module, path, modules()) for module, path in modules().items()}


def test_every_module_of_the_package_has_its_row_and_every_row_a_module():
    table, layers = allowed(), {layer(module) for module in GRAPH}
    assert not layers - set(table), f"modules with no row in docs/architecture.md's Layers: {sorted(layers - set(table))}"
    assert not set(table) - layers, f"rows naming no module: {sorted(set(table) - layers)}"
    unknown = {name for imported in table.values() for name in imported} - set(table)
    assert not unknown, f"the table allows imports of no module: {sorted(unknown)}"


def test_every_import_is_one_the_table_allows():
    table = allowed()
    wrong = sorted(f"{module} imports {imported}" for module, targets in GRAPH.items() for imported in targets
                   if layer(imported) != layer(module) and layer(imported) not in table.get(layer(module), set()))
    assert not wrong, "imports docs/architecture.md's Layers does not allow:\n" + "\n".join(wrong)


def test_no_module_imports_round_a_cycle():
    """Tarjan's strongly connected components of the module graph: each a single module."""
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for successor in sorted(GRAPH[node]):
            if successor not in index:
                visit(successor)
                low[node] = min(low[node], low[successor])
            elif successor in on_stack:
                low[node] = min(low[node], index[successor])
        if low[node] == index[node]:
            component = []
            while not component or component[-1] != node:
                component.append(stack.pop())
                on_stack.discard(component[-1])
            if len(component) > 1:
                cycles.append(sorted(component))

    for node in sorted(GRAPH):
        if node not in index:
            visit(node)
    assert not cycles, f"import cycles: {cycles}"


def test_the_graph_holds_the_packages_real_imports():
    """The graph the tests read is the real one: the known imports are in it."""
    assert "quadgen.backends" in GRAPH["quadgen.params"]
    assert "quadgen.control.closed_loop" in GRAPH["quadgen.runtime"]  # a function-level import
    assert "quadgen.runtime" not in allowed()["control"]


def test_no_module_uses_another_modules_private_names():
    """A `_name` is imported from nowhere, and read as an attribute (`thing._name`) only in a
    module that defines it (self and cls aside)."""
    wrong = []
    for module, path in modules().items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        defined = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                defined.add(node.name)
            elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
                defined.add(node.attr)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                defined.add(node.id)
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.isidentifier():
                defined.add(node.value)  # setattr(self, "_array", ...)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("quadgen"):
                wrong += [f"{module}: imports {node.module}.{a.name}" for a in node.names if _private(a.name)]
            elif isinstance(node, ast.Attribute) and _private(node.attr) and node.attr not in defined:
                if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                    wrong.append(f"{module}:{node.lineno}: {ast.unparse(node)}")
    assert not wrong, "\n".join(wrong)


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")
