"""The house's rules (docs/developing.md "The house"), checked on the source tree: data flows one way, no import
cycle, no room over 700 lines."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "tripod_opt"
# lowest first: a module may import from its own layer and the layers before it (cluster.py: the Dask client that
# the execution's Monte Carlo and the studies share; testing.py: problem factories for tests and benchmarks)
LAYERS = ("config", "model", "motion", "analysis", "ocp", "checks", "cluster", "execution", "outputs",
          "experiment", "study", "testing", "configdoc", "cli")
MAX_LINES = 700


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Every package module each module imports, at its top or inside a function."""
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("tripod_opt"):
                found |= {node.module, *(f"{node.module}.{a.name}" for a in node.names)}
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names if a.name.startswith("tripod_opt")}
        graph[name] = {m for m in found if m in modules and m != name}
    return graph


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "tripod_opt"


def test_no_module_imports_from_a_layer_above_its_own():
    graph = _imports(_modules())
    upward = [f"{a} imports {b}" for a, targets in graph.items() for b in targets
              if _layer(b) != "tripod_opt" and LAYERS.index(_layer(b)) > LAYERS.index(_layer(a))]
    assert not upward, upward


def test_there_is_no_import_cycle():
    graph, state, cycles = _imports(_modules()), {}, []

    def visit(module: str, stack: list[str]) -> None:
        state[module] = "open"
        stack.append(module)
        for other in sorted(graph[module]):
            if state.get(other) == "open":
                cycles.append(" → ".join(stack[stack.index(other):] + [other]))
            elif other not in state:
                visit(other, stack)
        stack.pop()
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [])
    assert not cycles, cycles


def test_no_module_is_over_700_lines():
    long = {name: n for name, path in _modules().items() if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not long, long
