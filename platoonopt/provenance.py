"""What produced a result: a fingerprint of this package's code and of the SUMO it simulates with.

Sweeps put it into every run id, so a sweep resumed after the code or SUMO changed computes its
runs again instead of reusing results of another version.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_SUMO_DISTRIBUTIONS = ("eclipse-sumo", "libsumo")


@functools.cache
def code_fingerprint() -> str:
    """16 hex digits over every Python source of the package and the SUMO wheels' versions."""
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    for name in _SUMO_DISTRIBUTIONS:
        try:
            version = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            version = "absent"
        digest.update(f"{name}={version}\0".encode())
    return digest.hexdigest()[:16]
