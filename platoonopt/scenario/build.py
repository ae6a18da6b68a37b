"""Building a :class:`~platoonopt.scenario.Scenario` into the SUMO files ``sumo -c`` and the executor run.

Writes ``<name>.net.xml`` (compiled and cached for generated corridors, copied otherwise),
``<name>.rou.xml`` (vTypes, routes, seeded vehicles), ``<name>.add.xml`` (one induction loop per lane
D1 upstream on both approaches of every junction) and ``<name>.sumocfg``, and returns the
:class:`~platoonopt.scenario.built.BuiltScenario` with every junction's zones.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from platoonopt.errors import ConfigError
from platoonopt.files import temporary_name
from platoonopt.fuel import is_known_class, known_classes_hint
from platoonopt.params import RunParams
from platoonopt.scenario import corridor, demand, network
from platoonopt.scenario.built import BuiltScenario, JunctionLayout
from platoonopt.scenario.spec import Scenario
from platoonopt.scenario.sumo_xml import config_section, document, element, general


def demand_flows(scenario: Scenario, net: Any) -> tuple[demand.Flow, ...]:
    spec = scenario.demand
    name = _where(scenario)
    flows: list[demand.Flow] = []
    if spec.od_file is not None:
        table = demand.read_od_table(spec.od_file)
        if scenario.params.duration_s > table.span_s:
            raise ConfigError(
                "duration_s",
                f"{scenario.params.duration_s:g} s exceeds the O-D table's "
                f"{table.span_s:g} s ({spec.od_file.name})",
            )
        routes = {}
        for o, d in table.flows_vph:
            if o in spec.origins and d in spec.destinations:
                routes[(o, d)] = network.route_edges(
                    net, spec.origins[o], spec.destinations[d], f"{name}: demand O-D {o}-{d}"
                )
        flows.extend(demand.od_flows(table, routes))
    for k, f in enumerate(spec.flows):
        key = f"{name}: flows[{k}]"
        if f.route:
            route = network.check_route(net, f.route, key)
        else:
            route = network.route_edges(net, f.from_edge, f.to_edge, key)
        flows.append(demand.Flow(f"f{k}", route, (f.vph,)))
    return tuple(flows)


def speed_limit_mps(scenario: Scenario, net: Any) -> float:
    """The speed limit (m/s) the trucks' speed factor refers to: no truck drives faster (SUMO caps the
    desired speed of a commanded truck, speed factor 1, at the lane's limit)."""
    if isinstance(scenario.network, corridor.Corridor):
        return scenario.network.speed_limit_mps
    if scenario.network.speed_limit_mps is not None:
        return scenario.network.speed_limit_mps
    return max(net.getEdge(j.main_edge).getSpeed() for j in scenario.junctions)


def sumocfg_xml(stem: str, params: RunParams, seed: int, emissions_output: bool) -> str:
    """A configuration plain ``sumo -c`` runs; with ``emissions_output`` it also writes tripinfo
    with every vehicle's fuel (unfinished vehicles included) for cross-checks."""
    root = element("configuration")
    files = {
        "net-file": f"{stem}.net.xml",
        "route-files": f"{stem}.rou.xml",
        "additional-files": f"{stem}.add.xml",
    }
    config_section(root, "input", files)
    end = general(params.duration_s + params.drain_s)
    config_section(root, "time", {"begin": "0", "end": end, "step-length": general(params.step_length_s)})
    if emissions_output:
        tripinfo = {"tripinfo-output": f"{stem}.tripinfo.xml", "tripinfo-output.write-unfinished": True}
        config_section(root, "output", tripinfo)
        config_section(root, "emissions", {"device.emissions.probability": "1"})
    config_section(root, "random_number", {"seed": seed})
    return document(root)


#: SUMO reads ``--seed`` as a 32-bit signed integer.
MAX_SEED = 2**31 - 1


def build(
    scenario: Scenario, out_dir: str | Path, *, seed: int = 0, emissions_output: bool = False
) -> BuiltScenario:
    """Write net, routes, detectors and a ``.sumocfg`` for ``scenario`` into ``out_dir``.

    Everything is written to a temporary folder next to ``out_dir`` and moved into place at the end,
    so an error leaves no partial output (parent folders created for ``out_dir`` are removed again).
    Returns the files and every junction's layout.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ConfigError("seed", f"must be an integer in [0, {MAX_SEED}], got {seed!r}")
    _check_emission_classes(scenario.params)
    out = Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise ConfigError("out", f"{out} exists and is not a folder")
    created = [p for p in (out.parent, *out.parent.parents) if not p.exists()]
    tmp = _temporary_folder(out, created)
    ok = False
    try:
        layouts = _write_inputs(scenario, tmp, seed, emissions_output)
        _move_into(tmp, out)
        ok = True
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if not ok:
            _remove_empty(created)
    return _built(scenario, out, layouts, seed)


def _temporary_folder(out: Path, created: list[Path]) -> Path:
    """A new empty folder next to ``out`` (creating its parents) to write the files into first."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = temporary_name(out)
        tmp.mkdir()
        return tmp
    except OSError as exc:
        _remove_empty(created)
        raise ConfigError("out", f"cannot write into {out.parent}: {exc.strerror or exc}") from None


def _write_inputs(scenario: Scenario, tmp: Path, seed: int, emissions_output: bool) -> list[JunctionLayout]:
    """Write the net, routes, detectors and ``.sumocfg`` into ``tmp``; returns the junction layouts."""
    params = scenario.params
    stem = scenario.name
    net = _write_network(scenario, tmp / f"{stem}.net.xml")
    layouts, placements = _junction_layouts(scenario, net)
    departures, routes = demand.generate_departures(demand_flows(scenario, net), params, seed)
    (tmp / f"{stem}.rou.xml").write_text(
        demand.routes_xml(
            departures,
            routes,
            params,
            speed_limit_mps(scenario, net),
            {rid: network.rightmost_through_lane(net, edges) for rid, edges in routes.items()},
        )
    )
    (tmp / f"{stem}.add.xml").write_text(network.detectors_xml(placements))
    (tmp / f"{stem}.sumocfg").write_text(sumocfg_xml(stem, params, seed, emissions_output))
    return layouts


def _write_network(scenario: Scenario, net_tmp: Path) -> Any:
    """Put the scenario's compiled network at ``net_tmp``; returns it as a ``sumolib`` network."""
    if isinstance(scenario.network, corridor.Corridor):
        plain = corridor.corridor_plain_xml(scenario.network, scenario.params.d2_m)
        shutil.copyfile(network.compile_network(plain), net_tmp)
        return network.read_network(net_tmp, "network")
    net = network.read_network(scenario.network.path, f"{_where(scenario)}: network.net_file")
    shutil.copyfile(scenario.network.path, net_tmp)
    return net


def _junction_layouts(
    scenario: Scenario, net: Any
) -> tuple[list[JunctionLayout], list[network.DetectorPlacement]]:
    """Every junction's layout (zones and detectors) and all detector placements, in junction order."""
    params = scenario.params
    layouts: list[JunctionLayout] = []
    placements: list[network.DetectorPlacement] = []
    for k, spec in enumerate(scenario.junctions):
        prefix = f"{_where(scenario)}: junctions[{k}] ({spec.junction_id})."
        layout, dets = network.resolve_junction(
            net, spec, params.d1_m, params.d2_m, params.threshold_for(spec.junction_id), prefix
        )
        layouts.append(layout)
        placements.extend(dets)
    return layouts, placements


def _built(scenario: Scenario, out: Path, layouts: list[JunctionLayout], seed: int) -> BuiltScenario:
    stem = scenario.name
    params = scenario.params
    return BuiltScenario(
        name=scenario.name,
        directory=out,
        net_file=out / f"{stem}.net.xml",
        route_file=out / f"{stem}.rou.xml",
        additional_file=out / f"{stem}.add.xml",
        sumocfg_file=out / f"{stem}.sumocfg",
        junctions=tuple(layouts),
        cav_type_id=demand.CAV_TYPE_ID,
        cacc_type_id=demand.CACC_TYPE_ID,
        background_type_ids=(demand.BACKGROUND_TYPE_ID,),
        seed=seed,
        duration_s=params.duration_s + params.drain_s,
        step_length_s=params.step_length_s,
    )


def _where(scenario: Scenario) -> str:
    """How error messages name the scenario: its file name, or its name when built in code."""
    return scenario.source.name if scenario.source else scenario.name


def _check_emission_classes(params: RunParams) -> None:
    """Both vType classes must be SUMO HBEFA3 or HBEFA4 classes (SUMO matches the name after the
    family without regard to case, and silently computes zero emissions for an unknown one)."""
    for name in ("cav_emission_class", "background_emission_class"):
        value = getattr(params, name)
        if not is_known_class(value):
            raise ConfigError(name, f"{value!r} is not a SUMO HBEFA3 or HBEFA4 class; {known_classes_hint()}")


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders this build created (deepest first), as far as they are still empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return


def _move_into(tmp: Path, out: Path) -> None:
    """Move the finished files from ``tmp`` into ``out`` (renaming the folder when ``out`` is new)."""
    if not out.exists():
        tmp.rename(out)
        return
    if not out.is_dir():
        raise ConfigError("out", f"{out} exists and is not a folder")
    for item in sorted(tmp.iterdir()):
        item.replace(out / item.name)
