"""The import graph runs one way: no module imports a package above its own (function-level
imports included), so the rules never depend on an agent and the agents never on the runner."""

from __future__ import annotations

import ast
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
    "weights": 2,
    "bench": 3,
    "search": 4,
    "perception": 5,
    "grasp": 6,
    "agents": 7,
    "runner": 8,
    "mrgnc": 9,
    "api": 10,
    "demo": 10,
    "cli_errors": 10,
    "cli": 11,
    "__init__": 12,
}


def _package(module: str) -> str:
    """'pcrgn.bench.episode' -> 'bench'; 'pcrgn' -> '__init__'."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found.update(n for n in names if n == "pcrgn" or n.startswith("pcrgn."))
    return found


def _module_package(path: Path) -> str:
    """pcrgn/bench/episode.py -> 'bench'; pcrgn/cli.py -> 'cli'; pcrgn/__init__.py -> '__init__'."""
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


def test_the_checker_sees_function_level_imports(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from pcrgn.agents import make_agent\n    import pcrgn.runner.run\n")
    assert _imports(module) == {"pcrgn.agents", "pcrgn.runner.run"}
