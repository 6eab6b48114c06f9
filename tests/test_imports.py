"""One-way imports: the module graph of flutter_gym has no cycle (imports inside functions
count), and only heavy optional dependencies are imported inside functions."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tests.helpers import PACKAGE

#: Top-level packages that may be imported inside a function: optional extras (train, dask,
#: fatigue, video) and matplotlib, whose import costs about a second and which the physics,
#: the envs and the CLI's parser never need.
LAZY_ALLOWED = frozenset(
    {
        "torch",
        "stable_baselines3",
        "sb3_contrib",
        "rl_zoo3",
        "optuna",
        "rliable",
        "yaml",
        "tensorboard",
        "dask",
        "distributed",
        "rainflow",
        "moviepy",
        "matplotlib",
    }
)
#: Files not yet held to the lazy-import rule.
LAZY_EXEMPT: frozenset[str] = frozenset()


def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> list[tuple[ast.stmt, list[str], bool]]:
    """Every import statement of a module: (node, imported module names, inside a function)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    in_function: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            in_function.update(id(sub) for sub in ast.walk(node) if sub is not node)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            # ``from pkg import mod`` imports the module pkg.mod; ``from mod import name`` the module mod
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
        else:
            continue
        out.append((node, targets, id(node) in in_function))
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the flutter_gym modules it imports (anywhere in the file)."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        for _, targets, _ in _imports(name, path, modules):
            graph[name].update(t for t in targets if t in modules and t != name)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a list of nodes (first == last), or None (iterative DFS)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for root in sorted(graph):
        if root in state:
            continue
        path, stack = [root], [iter(sorted(graph[root]))]
        state[root] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, ()))))
    return None


def test_find_cycle_finds_a_cycle_and_only_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"x": {"x"}}) == ["x", "x"]


def test_the_graph_sees_imports_inside_functions():
    graph = import_graph()
    assert len(graph) > 60
    # the CLI imports every command module, and the evaluation its building blocks
    assert {"flutter_gym.cli.simulate", "flutter_gym.cli.evaluate"} <= graph["flutter_gym.cli"]
    assert "flutter_gym.evaluation.episodes" in graph["flutter_gym.evaluation.harness"]


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_only_heavy_optional_dependencies_are_imported_inside_functions():
    modules = _modules()
    bad = []
    for name, path in modules.items():
        if path.relative_to(PACKAGE).as_posix() in LAZY_EXEMPT:
            continue
        for node, targets, in_function in _imports(name, path, modules):
            if in_function and not all(t.split(".")[0] in LAZY_ALLOWED for t in targets):
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}: {ast.unparse(node)}")
    assert not bad, "imports inside functions (move them to the top):\n" + "\n".join(bad)


@pytest.mark.parametrize("module", ["flutter_gym", "flutter_gym.envs", "flutter_gym.analysis"])
def test_the_core_does_not_import_the_cli_or_the_training_stack(module):
    """The physics, the envs and the analysis reach neither the CLI nor evaluation/ (one way)."""
    graph = import_graph()
    seen, todo = set(), [module]
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(graph.get(m, ()))
    assert not {m for m in seen if m.startswith(("flutter_gym.cli", "flutter_gym.evaluation"))}
