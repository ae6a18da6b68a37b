"""A TOML table of a scenario file being read: typed getters that name ``file: key`` on error.

:class:`Table` wraps one table of a parsed scenario file (:mod:`platoonopt.scenario.spec`). Every
getter checks the value's type and range and raises :class:`~platoonopt.errors.ConfigError` naming
the file and the dotted key (``i210.toml: corridor.junctions[2].ramp_length_m``); :meth:`Table.only`
rejects unknown keys with the allowed ones.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from platoonopt.errors import ConfigError, describe_range

#: Allowed ranges of the numeric keys of network and demand tables (params use RunParams' ranges).
MAX_LANES = 20
MAX_LENGTH_M = 100_000.0
MAX_SPEED_LIMIT_MPS = 60.0
#: Scenario names become the stem of the SUMO file names, junction ids part of SUMO ids.
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


class Table:
    """A TOML table being read: typed getters that name ``file: key`` on error, unknown-key check."""

    def __init__(self, data: Any, path: Path, key: str) -> None:
        self.path, self.key = path, key
        if not isinstance(data, dict):
            self.fail("", f"expected a table, got {type(data).__name__}")
        self.data: dict[str, Any] = data

    def field(self, name: str) -> str:
        full = f"{self.key}.{name}" if self.key and name else (self.key or name)
        return f"{self.path.name}: {full}"

    def fail(self, name: str, message: str) -> None:
        raise ConfigError(self.field(name), message)

    def identifier(self, name: str, default: Any = ...) -> str:
        """A name that becomes part of file names or SUMO ids: see :data:`_NAME`."""
        value = self.get(name, str, default)
        if not _NAME.fullmatch(value):
            self.fail(
                name, f"{value!r} must be letters, digits, '_', '-' or '.' (not first), no spaces or slashes"
            )
        return value

    def only(self, *allowed: str) -> None:
        for name in self.data:
            if name not in allowed:
                self.fail(name, f"unknown key; allowed: {', '.join(allowed)}")

    def has(self, name: str) -> bool:
        return name in self.data

    def get(
        self,
        name: str,
        kind: type | tuple[type, ...],
        default: Any = ...,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
    ) -> Any:
        """The value of ``name`` of type ``kind``; numbers also finite and within [lo, hi]."""
        if name not in self.data:
            if default is ...:
                self.fail(name, "missing")
            return default
        value = self.data[name]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if isinstance(value, bool) and bool not in kinds or not isinstance(value, kinds):
            self.fail(name, f"expected {' or '.join(k.__name__ for k in kinds)}, got {value!r}")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            out = not math.isfinite(value) or (lo is not None and (value < lo or (lo_open and value == lo)))
            if out or (hi is not None and value > hi):
                self.fail(name, f"{value!r} is outside the allowed range {describe_range(lo, hi, lo_open)}")
        return value

    def num(
        self,
        name: str,
        default: Any = ...,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
    ) -> Any:
        value = self.get(name, (int, float), default, lo=lo, hi=hi, lo_open=lo_open)
        return float(value) if isinstance(value, int) else value

    def length(self, name: str, default: Any = ..., *, lo: float = 1.0) -> Any:
        """A length in metres, within [``lo``, :data:`MAX_LENGTH_M`]."""
        return self.num(name, default, lo=lo, hi=MAX_LENGTH_M)

    def speed(self, name: str, default: Any = ...) -> Any:
        """A speed limit in m/s, within (0, :data:`MAX_SPEED_LIMIT_MPS`]."""
        return self.num(name, default, lo=0.0, hi=MAX_SPEED_LIMIT_MPS, lo_open=True)

    def lanes(self, name: str, default: Any = ...) -> Any:
        """A lane count within [1, :data:`MAX_LANES`]."""
        return self.get(name, int, default, lo=1, hi=MAX_LANES)

    def lengths(self, name: str, default: Any = ...) -> tuple[float, ...]:
        value = self.data.get(name, default)
        if value is ...:
            self.fail(name, "missing")
        items = value if isinstance(value, list) else [value]
        ok = items and all(
            not isinstance(v, bool) and isinstance(v, (int, float)) and 0 < v <= MAX_LENGTH_M for v in items
        )
        if not ok:
            allowed = describe_range(0.0, MAX_LENGTH_M, True)
            self.fail(name, f"expected a length in {allowed} (m) or a list of them, got {value!r}")
        return tuple(float(v) for v in items)

    def sub(self, name: str) -> Table:
        return Table(self.data[name], self.path, f"{self.key}.{name}" if self.key else name)

    def items(self, name: str) -> list[Table]:
        value = self.data.get(name, [])
        if not isinstance(value, list):
            self.fail(name, "expected an array of tables ([[...]])")
        prefix = f"{self.key}." if self.key else ""
        return [Table(v, self.path, f"{prefix}{name}[{i}]") for i, v in enumerate(value)]
