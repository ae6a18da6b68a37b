"""Packaging: the built wheel carries the code and the shipped data, installs anywhere, and the
command line, README and CI agree on how to install and test.

The wheel is built with the declared backend (hatchling, part of the dev extra) without network
access, installed with ``pip --target`` into a temporary folder, and exercised from a subprocess whose
working directory is outside the repository, so nothing can be picked up from the source tree.
"""

from __future__ import annotations

import email.parser
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement

import platoonopt
from platoonopt.cli import SUBCOMMANDS, build_parser
from tests.helpers import REPO

PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
DATA_FOLDERS = ("models", "scenarios", "examples/custom-network")

#: Path components that must never be packaged (caches, virtual environments, build output).
JUNK_PARTS = frozenset(
    {
        "__pycache__",
        ".pytest_cache",
        ".hypothesis",
        ".ruff_cache",
        ".mypy_cache",
        ".git",
        ".venv",
        ".ci-venv",
        ".cache",
        "build",
        "dist",
        "out",
        ".ipynb_checkpoints",
    }
)
JUNK_SUFFIXES = (".pyc", ".pyo", ".tmp", "~", ".orig", ".rej", ".swp")


def _junk(names: list[str]) -> list[str]:
    return [n for n in names if JUNK_PARTS.intersection(Path(n).parts) or n.endswith(JUNK_SUFFIXES)]


def _run(cmd: list[str], *, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False, timeout=300)
    assert proc.returncode == 0, f"{shlex.join(cmd)}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc


def _build_wheel(source: Path, out_dir: Path) -> Path:
    """Build a wheel of ``source`` through pip's PEP 517 front end, offline, with the installed backend."""
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "--disable-pip-version-check",
            "-q",
            "-w",
            str(out_dir),
            str(source),
        ],
        cwd=out_dir.parent,
    )
    (wheel,) = out_dir.glob("platoonopt-*.whl")
    return wheel


def _shipped_files() -> dict[str, bytes]:
    """Every data file in the repository's ``models/``, ``scenarios/`` and ``examples/custom-network/`` (which
    ``platoonopt validate`` runs), keyed by its path there."""
    out = {}
    for folder in DATA_FOLDERS:
        for path in sorted((REPO / folder).rglob("*")):
            if path.is_file() and not _junk([path.relative_to(REPO).as_posix()]):
                out[path.relative_to(REPO).as_posix()] = path.read_bytes()
    return out


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _build_wheel(REPO, tmp_path_factory.mktemp("wheel") / "dist")


@pytest.fixture(scope="module")
def installed_site(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    site = tmp_path_factory.mktemp("installed") / "site"
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "--disable-pip-version-check",
            "-q",
            "--target",
            str(site),
            str(wheel),
        ],
        cwd=site.parent,
    )
    return site


# ---------------------------------------------------------------------------------------- the wheel
def test_wheel_holds_only_the_package_and_its_data(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    version = PYPROJECT["project"]["version"]
    tops = {n.split("/", 1)[0] for n in names}
    assert tops == {"platoonopt", f"platoonopt-{version}.dist-info"}
    assert _junk(names) == []
    assert not [n for n in names if Path(n).parts[0] == "tests" or "/tests/" in n]
    # every module of the source package is in the wheel
    sources = {
        p.relative_to(REPO).as_posix()
        for p in (REPO / "platoonopt").rglob("*.py")
        if "__pycache__" not in p.parts
    }
    assert sources - set(names) == set()


def test_wheel_carries_every_shipped_data_file_unchanged(wheel: Path) -> None:
    shipped = _shipped_files()
    assert "models/hbefa3_fuel.csv" in shipped
    assert {"scenarios/single-junction.toml", "scenarios/i210.toml"} <= set(shipped)
    with zipfile.ZipFile(wheel) as zf:
        packed = {
            n.removeprefix("platoonopt/_data/"): zf.read(n)
            for n in zf.namelist()
            if n.startswith("platoonopt/_data/")
        }
    assert set(packed) == set(shipped)
    for name, content in shipped.items():
        assert packed[name] == content, name


def test_wheel_metadata(wheel: Path) -> None:
    project = PYPROJECT["project"]
    with zipfile.ZipFile(wheel) as zf:
        info = f"platoonopt-{project['version']}.dist-info"
        meta = email.parser.Parser().parsestr(zf.read(f"{info}/METADATA").decode())
        entry_points = zf.read(f"{info}/entry_points.txt").decode()
    assert meta["Name"] == "platoonopt"
    assert meta["Version"] == project["version"] == platoonopt.__version__
    assert meta["Requires-Python"] == project["requires-python"] == ">=3.11"
    assert re.search(r"^\[console_scripts\]\s*^platoonopt = platoonopt\.cli:main$", entry_points, re.M)
    declared = {str(Requirement(r)) for r in project["dependencies"]}
    declared |= {
        str(Requirement(f'{r}; extra == "{extra}"'))
        for extra, reqs in project["optional-dependencies"].items()
        for r in reqs
    }
    assert {str(Requirement(r)) for r in meta.get_all("Requires-Dist")} == declared
    assert meta.get_all("Provides-Extra") == ["dev", "envs", "rl"]


def test_sumo_packages_pinned_to_one_release() -> None:
    pins = {Requirement(r).name: Requirement(r).specifier for r in PYPROJECT["project"]["dependencies"]}
    sumo = [str(pins[name]) for name in ("eclipse-sumo", "libsumo", "sumolib", "traci")]
    assert len(set(sumo)) == 1 and sumo[0].startswith("=="), sumo


def test_installed_wheel_finds_its_own_data(installed_site: Path, tmp_path: Path) -> None:
    """From outside the repository, the installed package resolves data inside ``platoonopt/_data``."""
    probe = """
import json, platoonopt, platoonopt.fuel as fuel
from platoonopt.resources import models_dir, scenarios_dir
from platoonopt.scenario.spec import load_scenario, shipped_scenarios
model = platoonopt.FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
names = shipped_scenarios()
loaded = [load_scenario(name).name for name in names]
print(json.dumps({
    "package": platoonopt.__file__, "fuel": fuel.__file__,
    "models": str(models_dir()), "scenarios": str(scenarios_dir()),
    "table": str(models_dir() / fuel.TABLE_FILE), "table_exists": (models_dir() / fuel.TABLE_FILE).is_file(),
    "coefficients": list(model.coefficients_g_h), "emission_class": model.emission_class,
    "fitted_on_the_spot": fuel._fitted.cache_info().currsize,
    "shipped_scenarios": list(names), "loaded": loaded,
    "scenario_files": sorted(p.name for p in scenarios_dir().iterdir()),
}))
"""
    env = {**os.environ, "PYTHONPATH": str(installed_site)}
    out = json.loads(_run([sys.executable, "-c", probe], cwd=tmp_path, env=env).stdout)
    site = installed_site.resolve()
    assert Path(out["package"]).resolve() == site / "platoonopt" / "__init__.py"
    assert Path(out["fuel"]).resolve() == site / "platoonopt" / "fuel.py"
    assert Path(out["models"]).resolve() == site / "platoonopt" / "_data" / "models"
    assert Path(out["scenarios"]).resolve() == site / "platoonopt" / "_data" / "scenarios"
    assert out["table_exists"]
    # the coefficients are the repository table's row, read from the installed copy (no emissionsMap fit)
    from platoonopt.fuel import read_table

    expected = read_table(REPO / "models" / "hbefa3_fuel.csv")["HBEFA3/HDV_D_EU6"]
    assert out["emission_class"] == "HBEFA3/HDV_D_EU6"
    assert out["coefficients"] == list(expected.coefficients_g_h)
    assert out["fitted_on_the_spot"] == 0
    assert out["loaded"] == out["shipped_scenarios"] and out["shipped_scenarios"]
    repo_scenarios = sorted(Path(n).name for n in _shipped_files() if n.startswith("scenarios/"))
    assert out["scenario_files"] == repo_scenarios
    assert {f"{name}.toml" for name in out["shipped_scenarios"]} <= set(repo_scenarios)


# ---------------------------------------------------------------------------------------- the sdist
def _checkout_with_a_user_venv(dest: Path) -> Path:
    """A copy of the repository's files with a virtualenv named ``venv/`` inside, as a user makes
    one: absolute symlinks to the interpreter, a site-packages folder."""
    junk = shutil.ignore_patterns(
        ".git", ".venv", ".ci-venv", "__pycache__", ".*_cache", ".hypothesis", "venv"
    )
    shutil.copytree(REPO, dest, ignore=junk)
    (dest / "venv" / "bin").mkdir(parents=True)
    (dest / "venv" / "bin" / "python").symlink_to(Path(sys.executable).resolve())
    (dest / "venv" / "lib" / "python3.11" / "site-packages").mkdir(parents=True)
    (dest / "venv" / "lib" / "python3.11" / "site-packages" / "six.py").write_text("x = 1\n")
    (dest / "venv" / "pyvenv.cfg").write_text("home = /usr/bin\n")
    return dest


def test_sdist_is_clean_and_rebuilds_the_same_wheel(wheel: Path, tmp_path: Path) -> None:
    """The sdist holds sources, data and tests but no caches and no virtualenv of the checkout (whatever
    its name), and a wheel built from it equals ours."""
    checkout = _checkout_with_a_user_venv(tmp_path / "checkout")
    backend = "import sys, hatchling.build; print(hatchling.build.build_sdist(sys.argv[1]))"
    sdist = tmp_path / _run([sys.executable, "-c", backend, str(tmp_path)], cwd=checkout).stdout.strip()
    version = PYPROJECT["project"]["version"]
    root = f"platoonopt-{version}"
    with tarfile.open(sdist) as tf:
        names = [m.name for m in tf.getmembers() if m.isfile()]
        tf.extractall(tmp_path / "unpacked", filter="data")
    assert {n.split("/", 1)[0] for n in names} == {root}
    rel = [n.split("/", 1)[1] for n in names]
    assert _junk(rel) == []
    assert not [n for n in rel if n.startswith("venv/")]
    assert {"pyproject.toml", "README.md", "LICENSE", "PKG-INFO", "platoonopt/__init__.py"} <= set(rel)
    assert set(_shipped_files()) <= set(rel)
    meta = email.parser.Parser().parsestr((tmp_path / "unpacked" / root / "PKG-INFO").read_text())
    assert meta["Requires-Python"] == ">=3.11"
    rebuilt = _build_wheel(tmp_path / "unpacked" / root, tmp_path / "rebuilt")
    assert sorted(zipfile.ZipFile(rebuilt).namelist()) == sorted(zipfile.ZipFile(wheel).namelist())


# ---------------------------------------------------------------------------------------- command line
def _listed_subcommands(help_text: str) -> list[str]:
    """Subcommand names in argparse's help: the lines indented under the ``COMMAND`` heading."""
    section = help_text.split("\n  COMMAND\n", 1)[1].split("\n\n", 1)[0]
    return re.findall(r"^    ([a-z][\w-]*)", section, re.M)


@pytest.mark.parametrize("entry", ["module", "console-script"])
def test_help_lists_every_subcommand(entry: str, tmp_path: Path) -> None:
    if entry == "module":
        cmd = [sys.executable, "-m", "platoonopt", "--help"]
    else:
        script = Path(sys.executable).parent / "platoonopt"
        assert script.is_file(), f"console script missing: {script}"
        cmd = [str(script), "--help"]
    out = _run(cmd, cwd=tmp_path).stdout
    assert out.startswith("usage: platoonopt ")
    listed = _listed_subcommands(out)
    missing = [name for name in SUBCOMMANDS if name not in listed]
    assert not missing, f"subcommands missing from --help: {missing}"
    assert listed == list(SUBCOMMANDS)


# ---------------------------------------------------------------------------------------- README and CI
def _readme_commands() -> list[str]:
    """The commands of the README's first fenced block (comments dropped, continuations joined)."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = re.search(r"^```[^\n]*\n(.*?)^```", text, re.S | re.M)
    assert block, "README has no fenced block"
    joined = block.group(1).replace("\\\n", " ")
    lines = (line.strip() for line in joined.splitlines())
    return [line for line in lines if line and not line.startswith("#")]


def _steps(command: str) -> list[list[str]]:
    return [shlex.split(part) for part in command.split("&&")]


def _ci_steps() -> list[list[str]]:
    lines = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    return [shlex.split(line) for line in lines if line.strip() and not line.lstrip().startswith("#")]


def _pip_install_targets(step: list[str]) -> list[str]:
    """The requirement arguments of a ``pip install`` step (``-e`` kept, other options dropped)."""
    args = step[step.index("install") + 1 :]
    return [a for a in args if a == "-e" or not a.startswith("-")]


def test_readme_opens_with_install_and_test_commands() -> None:
    commands = _readme_commands()
    assert len(commands) >= 2
    main_job, tests = (_steps(c) for c in commands[:2])
    assert any("pip" in s and "install" in s for s in main_job)
    assert [s[0] for s in main_job].count("platoonopt") == 1
    # the second installs the dev extra and runs the same test command as .ci/run
    ci = _ci_steps()
    readme_test = [s for s in tests if s[:3] == ["python", "-m", "pytest"]]
    ci_test = [s for s in ci if s[:3] == ["python", "-m", "pytest"]]
    assert len(readme_test) == 1 and ci_test == readme_test, (readme_test, ci_test)
    readme_install = [_pip_install_targets(s) for s in tests if "pip" in s and "install" in s]
    ci_install = [_pip_install_targets(s) for s in ci if "pip" in s and "install" in s and "-e" in s]
    assert readme_install == ci_install == [["-e", ".[dev]"]]
    assert any(s[1:3] == ["-m", "venv"] for s in tests) and any(s[1:3] == ["-m", "venv"] for s in ci)


def test_readme_main_job_is_a_valid_command_line(capsys: pytest.CaptureFixture[str]) -> None:
    """The README's first command runs a ``platoonopt`` subcommand with options the CLI accepts."""
    (cli,) = [s for s in _steps(_readme_commands()[0]) if s[0] == "platoonopt"]
    try:
        args = build_parser().parse_args(cli[1:])
    except SystemExit as exc:
        pytest.fail(f"`{shlex.join(cli)}` rejected (exit {exc.code}): {capsys.readouterr().err.strip()}")
    assert args.command == cli[1] and callable(args.func)
