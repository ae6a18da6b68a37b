"""Run parameters shared by every scenario, validated against their ranges.

:class:`RunParams` is frozen; ``with_overrides({"d1_m": "1500", "threshold_s.J3": "10"})`` returns a
validated copy, which is what ``--set key=value`` uses everywhere. Per-junction thresholds are set
with keys ``threshold_s.<junction id>``; ``threshold_s`` alone is the default for all junctions.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from types import MappingProxyType

from platoonopt.errors import ConfigError, check_range
from platoonopt.fuel import is_known_class, known_classes_hint

MPH_TO_MPS = 0.44704

#: Drain time (s) after the demand window that comparisons use: long enough for the longest I-210
#: trip in free flow, and runs stop as soon as the network is empty.
DEFAULT_DRAIN_S = 1800.0

#: Powertrains of the controlled trucks: ``hbefa`` (diesel, fuel from ``cav_emission_class``) or
#: ``electric`` (SUMO's Energy model with ``models/electric_truck.toml``).
POWERTRAINS = ("hbefa", "electric")
DEFAULT_POWERTRAIN = "hbefa"


@dataclass(frozen=True)
class Bound:
    lo: float | None
    hi: float | None
    lo_open: bool = False
    hi_open: bool = False


#: Allowed range of each numeric parameter.
BOUNDS: Mapping[str, Bound] = MappingProxyType(
    {
        "duration_s": Bound(0, 3 * 3600 * 4, lo_open=True),
        "drain_s": Bound(0, 7200),
        "step_length_s": Bound(0.05, 2.0),
        "control_period_s": Bound(0.05, 60.0),
        "d1_m": Bound(0, 5000, lo_open=True),
        "d2_m": Bound(0, 50000, lo_open=True),
        "v0_mps": Bound(0, 60, lo_open=True),
        "v_cap_mps": Bound(0, 60, lo_open=True),
        "v_min_mps": Bound(0, 60, lo_open=True),
        "accel_mps2": Bound(0, 5, lo_open=True),
        "decel_mps2": Bound(0, 9, lo_open=True),
        "eta": Bound(0, 1, hi_open=True),
        "r1_m": Bound(0, 1000, lo_open=True),
        "r2_m": Bound(0, 200, lo_open=True),
        "cav_ratio": Bound(0, 1),
        "background_ratio": Bound(0, 1),
        "threshold_s": Bound(0, 3600),
        "platoon_gap_s": Bound(0, 10),
        "max_platoon_size": Bound(1, 50),
        "value_of_time_g_per_s": Bound(0, 100),
    }
)


@dataclass(frozen=True)
class RunParams:
    """Parameters of one simulation; every field carries its unit in its name.

    Attributes:
        duration_s: simulated time; demand is generated only inside it.
        drain_s: extra simulated time after ``duration_s`` in which nothing departs and the run goes on
            until every vehicle has left (or the time is up), so that policies are compared on the same
            completed trips rather than on what a fixed window happens to cut off.
        step_length_s: SUMO integration step.
        control_period_s: how often the controller is asked to decide (a multiple of the step).
        d1_m: coordination radius: detectors sit this far upstream of each junction.
        d2_m: cruising distance after each junction over which platooning saves fuel.
        v0_mps: cruise speed of the controlled trucks (their desired speed when uncoordinated).
        v_cap_mps: catch-up speed cap V̂f (paper: 40 mph); must exceed ``v0_mps``.
        v_min_mps: lowest speed a coordinated leader may be slowed to (optimizing controllers).
        accel_mps2: acceleration of a catching-up truck (also its vType ``accel``).
        decel_mps2: comfortable deceleration of the trucks (their vType ``decel``).
        eta: fraction of fuel a trailing platoon member saves while within ``r2_m`` of its predecessor.
        r1_m: gap below which a follower switches to the CACC follower type.
        r2_m: gap at and below which a follower counts as platooned (``r2_m <= r1_m``).
        cav_ratio: share of every O-D flow that is controlled trucks.
        background_ratio: share of every O-D flow that is uncontrolled passenger cars.
        threshold_s: headway threshold r at every junction without its own entry.
        junction_thresholds_s: per-junction thresholds, junction id -> seconds.
        threshold_s_by_size: thresholds by platoon position for the size-aware rule
            (``threshold-size``): entry k-1 is r(k), the threshold a CAV's headway must be below to
            join as the k-th trailing member; positions past the table use its last entry. Empty: the
            single ``threshold_s`` at every position. ``--set threshold_s_by_size=30,20,10``.
        junction_thresholds_s_by_size: per-junction tables of ``threshold_s_by_size``
            (``threshold_s_by_size.<junction id>``).
        platoon_gap_s: arrival-time spacing a follower keeps behind the vehicle it joins at the junction
            (2.5 s: a 16.5 m truck at V0 needs 1.2 s to clear the merge point, plus a CACC gap).
        max_platoon_size: largest platoon (leader included) a controller may form.
        cav_emission_class: SUMO HBEFA3 or HBEFA4 class of controlled trucks (``powertrain="hbefa"``).
        powertrain: ``"hbefa"`` (the trucks burn diesel by ``cav_emission_class``) or ``"electric"``
            (the trucks are battery-electric, ``Energy/unknown`` with the parameters of
            ``models/electric_truck.toml``, so SUMO itself computes how drag, and drafting, cost energy).
        background_emission_class: SUMO HBEFA3 or HBEFA4 class of background cars.
        value_of_time_g_per_s: what a second of a controlled truck's travel time is worth, in grams of
            fuel: controllers, the analytic thresholds and ``compare`` minimise fuel plus this times
            travel time (``time_cost_g``). 0, the default, is fuel alone.
    """

    duration_s: float = 1800.0
    drain_s: float = 0.0
    step_length_s: float = 0.5
    control_period_s: float = 1.0
    d1_m: float = 1000.0
    d2_m: float = 1000.0
    v0_mps: float = 30 * MPH_TO_MPS
    v_cap_mps: float = 40 * MPH_TO_MPS
    v_min_mps: float = 20 * MPH_TO_MPS
    accel_mps2: float = 0.5
    decel_mps2: float = 1.0
    eta: float = 0.1
    r1_m: float = 150.0
    r2_m: float = 20.0
    cav_ratio: float = 0.1
    background_ratio: float = 0.0
    threshold_s: float = 10.0
    junction_thresholds_s: Mapping[str, float] = field(default_factory=dict)
    platoon_gap_s: float = 2.5
    max_platoon_size: int = 10
    cav_emission_class: str = "HBEFA3/HDV_D_EU6"
    background_emission_class: str = "HBEFA3/PC_G_EU4"
    powertrain: str = DEFAULT_POWERTRAIN
    value_of_time_g_per_s: float = 0.0
    threshold_s_by_size: tuple[float, ...] = ()
    junction_thresholds_s_by_size: Mapping[str, tuple[float, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, bound in BOUNDS.items():
            value = check_range(
                name, getattr(self, name), bound.lo, bound.hi, lo_open=bound.lo_open, hi_open=bound.hi_open
            )
            if name == "max_platoon_size":
                if value != int(value):
                    raise ConfigError(name, f"expected an integer, got {getattr(self, name)!r}")
                value = int(value)
            object.__setattr__(self, name, value)
        thresholds = {}
        b = BOUNDS["threshold_s"]
        for jid, value in dict(self.junction_thresholds_s).items():
            thresholds[str(jid)] = check_range(f"threshold_s.{jid}", value, b.lo, b.hi)
        object.__setattr__(self, "junction_thresholds_s", MappingProxyType(thresholds))
        object.__setattr__(
            self, "threshold_s_by_size", size_table("threshold_s_by_size", self.threshold_s_by_size)
        )
        tables = {
            str(jid): size_table(f"threshold_s_by_size.{jid}", value)
            for jid, value in dict(self.junction_thresholds_s_by_size).items()
        }
        object.__setattr__(self, "junction_thresholds_s_by_size", MappingProxyType(tables))
        if self.v_cap_mps <= self.v0_mps:
            raise ConfigError("v_cap_mps", f"must exceed v0_mps ({self.v0_mps:g}), got {self.v_cap_mps:g}")
        if self.v_min_mps > self.v0_mps:
            raise ConfigError(
                "v_min_mps", f"must not exceed v0_mps ({self.v0_mps:g}), got {self.v_min_mps:g}"
            )
        if self.r2_m > self.r1_m:
            raise ConfigError("r2_m", f"must not exceed r1_m ({self.r1_m:g}), got {self.r2_m:g}")
        ratio = self.control_period_s / self.step_length_s
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                "control_period_s",
                f"must be a positive multiple of step_length_s ({self.step_length_s:g}), "
                f"got {self.control_period_s:g}",
            )
        for name in ("cav_emission_class", "background_emission_class"):
            value = getattr(self, name)
            if not is_known_class(value):
                raise ConfigError(
                    name, f"{value!r} is not a SUMO HBEFA3 or HBEFA4 class; {known_classes_hint()}"
                )
        if self.powertrain not in POWERTRAINS:
            raise ConfigError("powertrain", f"{self.powertrain!r} is not one of {', '.join(POWERTRAINS)}")

    def threshold_for(self, junction_id: str) -> float:
        """The headway threshold r (s) in force at ``junction_id``."""
        return self.junction_thresholds_s.get(junction_id, self.threshold_s)

    def threshold_size_for(self, junction_id: str) -> tuple[float, ...]:
        """The thresholds by platoon position (s) at ``junction_id`` (empty: the single threshold)."""
        return self.junction_thresholds_s_by_size.get(junction_id, self.threshold_s_by_size)

    def with_overrides(
        self, overrides: Mapping[str, object], junction_ids: tuple[str, ...] | None = None
    ) -> RunParams:
        """A validated copy with ``overrides`` applied; values may be strings (from ``--set``).

        ``junction_ids``, when given, restricts ``threshold_s.<id>`` keys to those junctions.
        """
        changes: dict[str, object] = {}
        thresholds = dict(self.junction_thresholds_s)
        tables = dict(self.junction_thresholds_s_by_size)
        per_junction = ("junction_thresholds_s", "junction_thresholds_s_by_size")
        known = {f.name: f for f in fields(self) if f.name not in per_junction}
        for key, raw in overrides.items():
            if key.startswith("threshold_s_by_size."):
                jid = key.split(".", 1)[1]
                if junction_ids is not None and jid not in junction_ids:
                    raise ConfigError(key, f"unknown junction {jid!r}; known: {', '.join(junction_ids)}")
                tables[jid] = size_table(key, raw)
                continue
            if key == "threshold_s_by_size":
                changes[key] = size_table(key, raw)
                continue
            if key.startswith("threshold_s."):
                jid = key.split(".", 1)[1]
                if junction_ids is not None and jid not in junction_ids:
                    raise ConfigError(key, f"unknown junction {jid!r}; known: {', '.join(junction_ids)}")
                b = BOUNDS["threshold_s"]
                thresholds[jid] = check_range(key, raw, b.lo, b.hi)
                continue
            if key not in known:
                names = sorted([*known, "threshold_s.<junction>", "threshold_s_by_size.<junction>"])
                raise ConfigError(key, f"unknown parameter; known: {', '.join(names)}")
            changes[key] = _coerce(key, raw, getattr(self, key))
        return dataclasses.replace(
            self, **changes, junction_thresholds_s=thresholds, junction_thresholds_s_by_size=tables
        )

    def as_dict(self) -> dict[str, object]:
        """Plain, JSON-ready mapping of every parameter (per-junction thresholds flattened).

        ``powertrain``, ``value_of_time_g_per_s`` and the tables by platoon position are left out
        while they are at their defaults (``"hbefa"``, 0, none): runs made before these fields
        existed keep their parameters and stored results. Tables are text, ``"30,20,10"`` (one value
        per table cell of a sweep), which ``with_overrides`` reads back exactly.
        """
        out: dict[str, object] = {}
        for f in fields(self):
            if f.name == "powertrain" and self.powertrain == DEFAULT_POWERTRAIN:
                continue
            if f.name == "value_of_time_g_per_s" and self.value_of_time_g_per_s == 0.0:
                continue
            if f.name == "threshold_s_by_size":
                if self.threshold_s_by_size:
                    out[f.name] = table_text(self.threshold_s_by_size)
                continue
            if f.name == "junction_thresholds_s_by_size":
                for jid, table in sorted(self.junction_thresholds_s_by_size.items()):
                    out[f"threshold_s_by_size.{jid}"] = table_text(table)
                continue
            if f.name == "junction_thresholds_s":
                for jid, value in sorted(self.junction_thresholds_s.items()):
                    out[f"threshold_s.{jid}"] = value
            else:
                out[f.name] = getattr(self, f.name)
        return out


def table_text(table: Sequence[float]) -> str:
    """A table of thresholds as ``with_overrides`` reads it: ``"30,20,12.5"`` (exact floats)."""
    return ",".join(repr(float(v)) for v in table)


def size_table(field_name: str, raw: object) -> tuple[float, ...]:
    """A table of thresholds by platoon position: a sequence of seconds, or a string of them
    separated by commas, semicolons or spaces (``"30,20,10"``); each within ``threshold_s``'s range,
    at most ``max_platoon_size``'s upper bound minus one entries."""
    if isinstance(raw, str):
        parts = [p for p in re.split(r"[,;\s]+", raw.strip().strip("[]()")) if p]
    elif isinstance(raw, Sequence):
        parts = list(raw)
    else:
        raise ConfigError(field_name, f"expected a list of thresholds (s), got {raw!r}")
    b, size = BOUNDS["threshold_s"], BOUNDS["max_platoon_size"]
    longest = int(size.hi or 0) - 1
    if len(parts) > longest:
        raise ConfigError(
            field_name, f"at most {longest} thresholds (one per trailing position), got {len(parts)}"
        )
    values = []
    for part in parts:
        try:
            value = float(part)
        except (TypeError, ValueError):
            raise ConfigError(
                field_name,
                f"expected thresholds (s) in [{b.lo:g}, {b.hi:g}] separated by commas, got {raw!r}",
            ) from None
        values.append(check_range(field_name, value, b.lo, b.hi))
    return tuple(values)


def _coerce(key: str, raw: object, current: object) -> object:
    if isinstance(current, str):
        return str(raw)
    if isinstance(current, int) and not isinstance(current, bool):
        try:
            value = float(raw)
        except (TypeError, ValueError):
            raise ConfigError(key, f"expected an integer, got {raw!r}") from None
        if not math.isfinite(value) or value != int(value):
            raise ConfigError(key, f"expected an integer, got {raw!r}")
        return int(value)
    try:
        return float(raw)
    except (TypeError, ValueError):
        raise ConfigError(key, f"expected a number, got {raw!r}") from None


def parse_set_options(items: list[str] | None, option: str = "--set") -> dict[str, str]:
    """Turn ``["d1_m=1500", "threshold_s.J3=10"]`` into a mapping; malformed items are errors
    naming ``option`` (the command-line option they came from)."""
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ConfigError(option, f"expected key=value, got {item!r}")
        out[key.strip()] = value.strip()
    return out
