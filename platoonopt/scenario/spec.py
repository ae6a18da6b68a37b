"""Scenarios: TOML definitions (``scenarios/*.toml``) and building them into SUMO input files.

A scenario file has ``name``, optional ``description``, a ``[params]`` table (the scenario's own
:class:`~platoonopt.params.RunParams` defaults), a road network and demand. The network is either a
generated ``[corridor]`` (see :mod:`platoonopt.scenario.corridor`) or ``[network] net_file = "x.net.xml"``
(relative to the scenario file) with ``[[junctions]]`` named by their edges. Demand is an O-D table
(``[demand] od_file``) or ``[[flows]]`` (``from``/``to`` edges or an explicit ``route``, ``vph``).
``scenarios/README.md`` documents every key. Mistakes raise :class:`ConfigError` naming the file and key.
:func:`build_scenario` (implemented in :mod:`platoonopt.scenario.build`) writes the SUMO files.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from platoonopt.errors import ConfigError
from platoonopt.params import RunParams
from platoonopt.resources import scenarios_dir
from platoonopt.scenario.built import BuiltScenario
from platoonopt.scenario.corridor import (
    Corridor,
    CorridorJunction,
    corridor_endpoints,
    corridor_junction_specs,
)
from platoonopt.scenario.demand import MAX_FLOW_VPH, read_od_table
from platoonopt.scenario.network import JunctionSpec
from platoonopt.scenario.toml_table import Table

_SHIPPED: tuple[str, ...] = ("single-junction", "i210")


@dataclass(frozen=True)
class NetFile:
    """An existing SUMO network; ``speed_limit_mps`` is the limit trucks' ``speedFactor`` refers to."""

    path: Path
    speed_limit_mps: float | None = None


@dataclass(frozen=True)
class FlowSpec:
    """One constant flow from ``[[flows]]``: ``route`` given, or found from ``from_edge`` to ``to_edge``."""

    vph: float
    from_edge: str = ""
    to_edge: str = ""
    route: tuple[str, ...] = ()


@dataclass(frozen=True)
class DemandSpec:
    """O-D table (origin/destination labels mapped to entry/exit edges) and/or explicit flows."""

    od_file: Path | None = None
    origins: Mapping[str, str] = field(default_factory=dict)
    destinations: Mapping[str, str] = field(default_factory=dict)
    flows: tuple[FlowSpec, ...] = ()


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario: parameters, road network, coordinated junctions and demand."""

    name: str
    params: RunParams
    network: Corridor | NetFile
    junctions: tuple[JunctionSpec, ...]
    demand: DemandSpec
    source: Path | None = None
    description: str = ""
    #: Threshold keys the scenario file sets to ``"auto"``; :func:`load_scenario` resolves them.
    auto_threshold_keys: tuple[str, ...] = ()

    @property
    def junction_ids(self) -> tuple[str, ...]:
        return tuple(j.junction_id for j in self.junctions)

    def with_overrides(self, overrides: Mapping[str, object] | None) -> Scenario:
        """A copy with ``--set``-style overrides applied to its parameters (validated).

        ``threshold_s`` or ``threshold_s.<J>`` set to ``"auto"`` become the closed-loop thresholds of
        :mod:`platoonopt.scenario.thresholds`, computed after every other override is applied.
        """
        if not overrides:
            return self
        from platoonopt.scenario.thresholds import resolve_auto, split_auto

        numeric, auto_keys = split_auto(overrides)
        out = replace(self, params=self.params.with_overrides(numeric, junction_ids=self.junction_ids))
        return resolve_auto(out, auto_keys) if auto_keys else out


def shipped_scenarios() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package."""
    return _SHIPPED


def load_scenario(name_or_path: str | Path, overrides: Mapping[str, object] | None = None) -> Scenario:
    """Load a shipped scenario by name (``"single-junction"``, ``"i210"``) or a ``.toml`` file."""
    if isinstance(name_or_path, str) and name_or_path in _SHIPPED:
        path = scenarios_dir() / f"{name_or_path}.toml"
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise ConfigError(
                "scenario",
                f"{str(name_or_path)!r} is neither a shipped scenario ({', '.join(_SHIPPED)}) nor a file",
            )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path.name, f"invalid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(path.name, f"cannot read: {exc}") from None
    scenario = _parse(data, path)
    pending = dict.fromkeys(scenario.auto_threshold_keys, "auto")
    return replace(scenario, auto_threshold_keys=()).with_overrides({**pending, **(overrides or {})})


# ---------------------------------------------------------------------------------------- parsing


def _parse(data: dict[str, Any], path: Path) -> Scenario:
    top = Table(data, path, "")
    top.only("name", "description", "params", "corridor", "network", "junctions", "demand", "flows")
    name = top.identifier("name")
    description = top.get("description", str, "")
    if top.has("corridor") == top.has("network"):
        top.fail("corridor", "give exactly one of [corridor] (generated) or [network] (net_file)")
    if top.has("corridor"):
        if top.has("junctions"):
            top.fail(
                "junctions", "[[junctions]] go with [network] net_file; a corridor has corridor.junctions"
            )
        corridor = _parse_corridor(top.sub("corridor"))
        network: Corridor | NetFile = corridor
        junctions = corridor_junction_specs(corridor)
    else:
        net = top.sub("network")
        net.only("net_file", "speed_limit_mps")
        net_path = (path.parent / net.get("net_file", str)).resolve()
        if not net_path.is_file():
            net.fail("net_file", f"no such file: {net_path}")
        network = NetFile(net_path, net.speed("speed_limit_mps", None))
        junctions = _parse_junctions(top)
    params, auto = _parse_params(top, tuple(j.junction_id for j in junctions))
    demand = _parse_demand(top, path, network)
    return Scenario(name, params, network, junctions, demand, path.resolve(), description, auto)


def _parse_params(top: Table, junction_ids: tuple[str, ...]) -> tuple[RunParams, tuple[str, ...]]:
    """The ``[params]`` table, and the threshold keys it sets to ``"auto"`` (resolved later)."""
    from platoonopt.scenario.thresholds import split_auto

    if not top.has("params"):
        return RunParams(), ()
    table = top.sub("params")
    defaults = RunParams()
    names = {f.name for f in fields(RunParams)} - {"junction_thresholds_s", "junction_thresholds_s_by_size"}
    flat: dict[str, object] = {}
    for key in table.data:
        if key == "junction_thresholds_s":
            thresholds = table.sub(key)
            for jid in thresholds.data:
                flat[f"threshold_s.{jid}"] = thresholds.num(jid)
            continue
        if key == "junction_thresholds_s_by_size":
            tables = table.sub(key)
            for jid in tables.data:
                flat[f"threshold_s_by_size.{jid}"] = tables.get(jid, (list, str))
            continue
        base = key.split(".", 1)[0] if key.startswith(("threshold_s.", "threshold_s_by_size.")) else key
        if base not in names:
            known = f"{', '.join(sorted(names))}, junction_thresholds_s, junction_thresholds_s_by_size"
            table.fail(key, f"unknown parameter; known: {known}")
        if base == "threshold_s_by_size":
            flat[key] = table.get(key, (list, str))  # a list of seconds, or "auto"
        elif base == "threshold_s" and isinstance(table.data[key], str):
            flat[key] = table.get(key, str)  # "auto"; anything else fails below with the allowed range
        else:
            flat[key] = table.get(key, str) if isinstance(getattr(defaults, base), str) else table.num(key)
    numbers, auto = split_auto(flat)
    try:
        return defaults.with_overrides(numbers, junction_ids=junction_ids), auto
    except ConfigError as exc:
        raise ConfigError(table.field(exc.field), exc.message) from None


def _parse_corridor(t: Table) -> Corridor:
    t.only("speed_limit_mps", "start_lanes", "start_node", "exit_m", "exit_beyond_d2_m", "junctions")
    if t.has("exit_m") and t.has("exit_beyond_d2_m"):
        t.fail("exit_m", "give exit_m or exit_beyond_d2_m, not both")
    junctions = []
    for j in t.items("junctions"):
        j.only(
            "id",
            "node",
            "upstream_m",
            "main_lanes",
            "off_ramp_m",
            "off_ramp_lanes",
            "weave_m",
            "on_ramp_m",
            "on_ramp_lanes",
            "acceleration_lane_m",
        )
        junctions.append(
            CorridorJunction(
                junction_id=j.identifier("id", f"J{len(junctions) + 1}"),
                node=j.get("node", int, len(junctions) + 2),
                upstream_m=j.lengths("upstream_m"),
                on_ramp_m=j.lengths("on_ramp_m"),
                main_lanes=j.lanes("main_lanes", None),
                off_ramp_m=j.length("off_ramp_m", 0.0, lo=0.0),
                off_ramp_lanes=j.lanes("off_ramp_lanes", 1),
                weave_m=j.length("weave_m", 300.0),
                on_ramp_lanes=j.lanes("on_ramp_lanes", 1),
                acceleration_lane_m=j.length("acceleration_lane_m", 250.0),
            )
        )
    beyond = t.length("exit_beyond_d2_m", None)
    corridor = Corridor(
        junctions=tuple(junctions),
        speed_limit_mps=t.speed("speed_limit_mps", 29.06),
        start_lanes=t.lanes("start_lanes", 4),
        start_node=t.get("start_node", int, 1),
        exit_m=None if beyond is not None else t.length("exit_m", 1000.0),
        exit_beyond_d2_m=beyond,
    )
    corridor.validate(f"{t.path.name}: corridor.")
    return corridor


def _parse_junctions(top: Table) -> tuple[JunctionSpec, ...]:
    specs = []
    for k, j in enumerate(top.items("junctions")):
        j.only("id", "main_edge", "ramp_edge", "merge_edge")
        specs.append(
            JunctionSpec(
                j.identifier("id", f"J{k + 1}"),
                j.get("main_edge", str),
                j.get("ramp_edge", str),
                j.get("merge_edge", str),
            )
        )
    if not specs:
        top.fail("junctions", "a [network] scenario needs at least one [[junctions]] entry")
    if len({s.junction_id for s in specs}) != len(specs):
        top.fail("junctions", "junction ids must be unique")
    return tuple(specs)


def _corridor_od_edges(c: Corridor, labels: set[str], where: str) -> tuple[dict[str, str], dict[str, str]]:
    """Entry and exit edge of each O-D node of a corridor.

    Node ``n`` enters at the on-ramp of the junction at node ``n`` (the mainline start when ``n`` lies
    before the first junction) and leaves at that junction's off-ramp (the mainline end when ``n``
    lies after the last junction). Other nodes have no entry/exit, and their flows are left out: a
    single-junction corridor at node 2 keeps the flows that pass node 2 on the mainline and those
    entering there.
    """
    first, last = c.junctions[0].node, c.junctions[-1].node
    start, end = corridor_endpoints(c)
    by_node = {j.node: j.edge_ids() for j in c.junctions}
    origins, destinations = {}, {}
    for label in sorted(labels):
        try:
            n = int(label)
        except ValueError:
            raise ConfigError(where, f"O-D node {label!r} is not a node number of the corridor") from None
        if n in by_node:
            origins[label] = by_node[n]["on"][0]
            if by_node[n]["off"]:
                destinations[label] = by_node[n]["off"]
        elif c.start_node <= n < first:
            origins[label] = start
        elif n > last:
            destinations[label] = end
    return origins, destinations


def _parse_demand(top: Table, path: Path, network: Corridor | NetFile) -> DemandSpec:
    flows = []
    for f in top.items("flows"):
        f.only("from", "to", "route", "vph")
        vph = f.num("vph", lo=0.0, hi=MAX_FLOW_VPH)
        if f.has("route"):
            route = f.get("route", list)
            if not route or not all(isinstance(e, str) for e in route) or f.has("from") or f.has("to"):
                f.fail("route", "expected a list of edge ids (and no from/to)")
            flows.append(FlowSpec(vph, route=tuple(route)))
        else:
            flows.append(FlowSpec(vph, f.get("from", str), f.get("to", str)))
    if not top.has("demand"):
        if not flows:
            top.fail("demand", "missing: give [demand] od_file or [[flows]]")
        return DemandSpec(flows=tuple(flows))
    d = top.sub("demand")
    d.only("od_file", "origins", "destinations")
    od_file = (path.parent / d.get("od_file", str)).resolve()
    if not od_file.is_file():
        d.fail("od_file", f"no such file: {od_file}")
    if isinstance(network, Corridor):
        if d.has("origins") or d.has("destinations"):
            d.fail("origins", "a corridor maps O-D nodes to its ramps itself")
        labels = {n for pair in read_od_table(od_file).flows_vph for n in pair}
        origins, destinations = _corridor_od_edges(network, labels, d.field("od_file"))
    else:
        maps = []
        for key in ("origins", "destinations"):
            m = d.sub(key) if d.has(key) else d.fail(key, "missing: map O-D labels to edge ids")
            maps.append({str(k): m.get(k, str) for k in m.data})
        origins, destinations = maps
    return DemandSpec(od_file, MappingProxyType(origins), MappingProxyType(destinations), tuple(flows))


def build_scenario(
    scenario: Scenario, out_dir: str | Path, *, seed: int = 0, emissions_output: bool = False
) -> BuiltScenario:
    """Write net, routes, detectors and a ``.sumocfg`` for ``scenario`` into ``out_dir``.

    ``seed`` drives the departures and SUMO's own random numbers. With ``emissions_output`` the
    configuration also writes a tripinfo file with every vehicle's fuel (for cross-checks). Files go
    to a temporary folder next to ``out_dir`` and are moved into place at the end, so an error leaves
    no partial output. Returns the files and every junction's layout.
    """
    from platoonopt.scenario.build import build

    return build(scenario, out_dir, seed=seed, emissions_output=emissions_output)
