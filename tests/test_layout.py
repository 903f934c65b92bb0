"""The import graph runs one way: no module imports a package above its own (function-level
imports included), so the rules never depend on an agent and the agents never on the runner; and
no modules import one another in a circle, which would make what a module holds depend on which
of them is imported first."""

from __future__ import annotations

import ast
from collections import deque
from pathlib import Path

import pcrgn

PACKAGE = Path(pcrgn.__file__).parent

# Lowest first. A module may import its own package and any package of a lower rank.
RANKS = {
    "geometry": 0,
    "sim": 1,
    "viz": 2,
    "parallel": 2,
    "training": 2,
    "threads": 2,
    "weights_format": 2,
    "bench": 3,
    "search": 4,
    "perception": 5,
    "grasp": 6,
    "agents": 7,
    "runner": 8,
    "mrgnc": 9,
    "api": 10,
    "demo": 10,
    "cli": 11,
    "__init__": 12,
}


def _package(module: str) -> str:
    """'pcrgn.bench.episode' -> 'bench'; 'pcrgn' -> '__init__'."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path, root: str = "pcrgn") -> set[str]:
    """The modules of the package `root` that `path` imports, anywhere in it."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found.update(n for n in names if n.split(".")[0] == root)
    return found


def _module_package(path: Path) -> str:
    """pcrgn/bench/episode.py -> 'bench'; pcrgn/cli/run.py -> 'cli'; pcrgn/__init__.py -> '__init__'."""
    return path.relative_to(PACKAGE).with_suffix("").parts[0]


def test_every_package_has_a_rank():
    packages = {_module_package(p) for p in PACKAGE.rglob("*.py")}
    assert packages == set(RANKS), f"rank these packages in RANKS: {sorted(packages ^ set(RANKS))}"


def test_no_import_runs_back_up():
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        own = _module_package(path)
        for module in _imports(path):
            target = _package(module)
            if target != own and RANKS[target] >= RANKS[own]:
                upward.append(f"{path.relative_to(PACKAGE.parent)} imports {module}")
    assert not upward, "imports that run back up:\n" + "\n".join(upward)


def test_no_product_module_imports_a_study():
    """The studies sit beside the product (studies/), which must run without them."""
    found = [
        f"{path.relative_to(PACKAGE.parent)} imports {module}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for module in sorted(_imports(path, "studies"))
    ]
    assert not found, "product modules importing studies:\n" + "\n".join(found)


def test_the_checker_sees_function_level_imports(tmp_path):
    module = tmp_path / "m.py"
    module.write_text(
        "def f():\n    from pcrgn.agents import make_agent\n    import pcrgn.runner.run\n"
        "    from studies import lift_study\n    import studies.fc_agreement.fc_agreement\n"
    )
    assert _imports(module) == {"pcrgn.agents", "pcrgn.runner.run"}
    assert _imports(module, "studies") == {"studies", "studies.fc_agreement.fc_agreement"}


def _module_name(path: Path, root: Path) -> str:
    """pcrgn/bench/episode.py -> 'pcrgn.bench.episode'; pcrgn/sim/__init__.py -> 'pcrgn.sim'."""
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Each module of the package at `root` -> the package's modules it imports, anywhere in it:
    `from p import m` imports the module p.m where there is one, else p; relative imports resolved."""
    paths = {_module_name(path, root): path for path in root.rglob("*.py")}
    graph = {}
    for name, path in paths.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
                base = ".".join(anchor + ([node.module] if node.module else []))
                targets.update(f"{base}.{a.name}" if f"{base}.{a.name}" in paths else base for a in node.names)
        graph[name] = {target for target in targets if target in paths and target != name}
    return graph


def _shortest_cycle(graph: dict[str, set[str]], start: str) -> list[str] | None:
    """The shortest chain of imports from `start` back to it (start first and last), or None."""
    previous: dict[str, str] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for target in sorted(graph[node]):
            if target == start:
                chain = [node]
                while chain[-1] != start:
                    chain.append(previous[chain[-1]])
                return chain[::-1] + [start]
            if target not in previous:
                previous[target] = node
                queue.append(target)
    return None


def test_no_modules_import_one_another_in_a_circle():
    graph = _import_graph()
    cycles = {frozenset(chain): chain for name in sorted(graph) if (chain := _shortest_cycle(graph, name))}
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(chain) for chain in cycles.values())


def test_the_cycle_finder_sees_function_level_and_relative_imports(tmp_path):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("def f():\n    from pkg import b\n")
    (package / "b.py").write_text("from . import c\n")
    (package / "c.py").write_text("import pkg.a\nimport numpy\n")
    (package / "d.py").write_text("from pkg.a import f\n")
    graph = _import_graph(package)
    assert graph == {"pkg": set(), "pkg.a": {"pkg.b"}, "pkg.b": {"pkg.c"}, "pkg.c": {"pkg.a"}, "pkg.d": {"pkg.a"}}
    assert _shortest_cycle(graph, "pkg.b") == ["pkg.b", "pkg.c", "pkg.a", "pkg.b"]
    assert _shortest_cycle(graph, "pkg.d") is None  # it imports the circle but is not in it
