"""Every import path the README and the examples use works, and the old module paths still import."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys

import pytest

import platoonopt
from tests.helpers import EXAMPLES, REPO

PUBLIC_PATHS = [
    ("platoonopt", "FuelModel"),
    ("platoonopt", "run"),
    ("platoonopt", "compare"),
    ("platoonopt", "sweep"),
    ("platoonopt", "load_scenario"),
    ("platoonopt.analysis", "optimal_threshold"),
    ("platoonopt.analysis", "delta_tc_g"),
    ("platoonopt.scenario", "load_scenario"),
    ("platoonopt.scenario", "build_scenario"),
    ("platoonopt.scenario", "BuiltScenario"),
    ("platoonopt.sweep", "sweep"),
    ("platoonopt.sweep", "plan_sweep"),
    ("platoonopt.compare", "compare"),
    ("platoonopt.compare", "ComparisonResult"),
    ("platoonopt.reproduce", "reproduce"),
    ("platoonopt.reproduce", "experiments"),
    ("platoonopt.envs", "CoordinationEnv"),
    ("platoonopt.envs", "CoordinationParallelEnv"),
]


@pytest.mark.parametrize(("module", "name"), PUBLIC_PATHS)
def test_public_import_path(module: str, name: str) -> None:
    assert getattr(importlib.import_module(module), name) is not None


@pytest.mark.parametrize(
    "package", ["platoonopt", "platoonopt.analysis", "platoonopt.scenario", "platoonopt.sweep"]
)
def test_every_name_a_package_exports_resolves(package: str) -> None:
    module = importlib.import_module(package)
    missing = [name for name in module.__all__ if getattr(module, name, None) is None]
    assert module.__all__ and not missing


def test_sweep_and_compare_are_callable_as_package_attributes() -> None:
    import platoonopt.compare

    import platoonopt.sweep

    assert callable(platoonopt.sweep) and callable(platoonopt.compare)
    assert callable(platoonopt.sweep.sweep) and callable(platoonopt.compare.compare)
    assert platoonopt.sweep.plan_sweep.__module__ == "platoonopt.sweep.plan"


@pytest.mark.parametrize("old", sorted(platoonopt.LEGACY_MODULES))
def test_legacy_module_path_is_the_moved_module(old: str) -> None:
    new = platoonopt.LEGACY_MODULES[old]
    assert importlib.import_module(old) is importlib.import_module(new)
    assert importlib.import_module(new).__spec__.name == new


def _imports(path) -> set[tuple[str, str]]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("platoonopt"):
            found |= {(node.module, a.name) for a in node.names}
    return found


def test_every_import_in_the_examples_and_readme_resolves() -> None:
    readme_code = "\n".join(
        block.split("```", 1)[0].split("\n", 1)[1]
        for block in (REPO / "README.md").read_text().split("```python")[1:]
    )
    names = set()
    for path in sorted(EXAMPLES.rglob("*.py")):
        names |= _imports(path)
    tree = ast.parse(readme_code)
    names |= {
        (n.module, a.name)
        for n in ast.walk(tree)
        if isinstance(n, ast.ImportFrom) and n.module and n.module.startswith("platoonopt")
        for a in n.names
    }
    assert names, "no platoonopt imports found in the examples and the README"
    for module, name in sorted(names):
        assert hasattr(importlib.import_module(module), name), f"from {module} import {name}"


def test_import_platoonopt_loads_neither_sumo_nor_the_solvers() -> None:
    code = (
        "import sys, platoonopt, platoonopt.analysis, platoonopt.scenario, platoonopt.sweep\n"
        "heavy = [m for m in ('libsumo', 'traci', 'cvxpy', 'casadi', 'osqp', 'pandas') if m in sys.modules]\n"
        "print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == ""
