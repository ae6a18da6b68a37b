"""Locate the data shipped with the package (``models/``, ``scenarios/``, ``examples/custom-network``).

In a source checkout or an editable install the folders sit at the repository top level; a built
wheel carries them as ``platoonopt/_data/{models,scenarios,examples}``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    installed = _PACKAGE_DIR / "_data" / name
    if installed.is_dir():
        return installed
    # A source checkout: only trust the sibling folder when it belongs to this project, not to
    # whatever else shares the parent directory (site-packages, say).
    checkout = _PACKAGE_DIR.parent
    if (checkout / "pyproject.toml").is_file() and (checkout / name).is_dir():
        return checkout / name
    raise FileNotFoundError(f"platoonopt data folder {name!r} not found next to {_PACKAGE_DIR}")


def models_dir() -> Path:
    """Folder of shipped model data (fuel coefficient tables, vehicle types, η assumptions)."""
    return _data_dir("models")


def scenarios_dir() -> Path:
    """Folder of shipped scenario definitions and their O-D tables."""
    return _data_dir("scenarios")


def examples_dir() -> Path:
    """Folder of shipped examples (a wheel carries ``custom-network``, which ``validate`` runs)."""
    return _data_dir("examples")
