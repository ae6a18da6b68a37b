"""Locate the SUMO installation that ships with the ``eclipse-sumo`` wheel.

No system SUMO is needed or used: the binaries (``sumo``, ``netconvert``, ``emissionsMap``, ...)
come from the wheel's ``bin`` folder. ``SUMO_HOME`` is set for child processes (and for libsumo,
which reads it for XML schema validation) when it is not already set.
"""

from __future__ import annotations

import os
import shutil
from functools import cache
from pathlib import Path


@cache
def sumo_home() -> Path:
    """The SUMO installation folder of the ``eclipse-sumo`` wheel."""
    import sumo  # the eclipse-sumo wheel's package

    home = Path(sumo.SUMO_HOME)
    os.environ.setdefault("SUMO_HOME", str(home))
    return home


def sumo_binary(name: str) -> Path:
    """Path of one SUMO executable (``"sumo"``, ``"netconvert"``, ``"emissionsMap"``, ...)."""
    candidate = sumo_home() / "bin" / name
    if candidate.is_file():
        return candidate
    found = shutil.which(name, path=str(sumo_home() / "bin"))
    if found is None:
        raise FileNotFoundError(f"SUMO tool {name!r} not found in {sumo_home() / 'bin'}")
    return Path(found)


def sumo_env() -> dict[str, str]:
    """Environment for SUMO child processes, with ``SUMO_HOME`` pointing at the wheel."""
    env = dict(os.environ)
    env["SUMO_HOME"] = str(sumo_home())
    return env
