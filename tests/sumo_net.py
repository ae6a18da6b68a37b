"""A small hand-made merge network for executor tests, compiled with the wheel's netconvert.

Mainline ``main_in`` (1 lane) and on-ramp ``ramp_in`` (1 lane) meet at node M; the ramp continues as
the right lane of the two-lane ``main_out`` (an acceleration lane), which narrows to the one-lane
``main_end``. Zones and detectors come from :func:`platoonopt.network.resolve_junction`, the same
code that lays out shipped scenarios.
"""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from platoonopt.demand import BACKGROUND_TYPE_ID, CACC_TYPE_ID, CAV_TYPE_ID, vtypes_xml
from platoonopt.layout import BuiltScenario
from platoonopt.network import JunctionSpec, detectors_xml, read_network, resolve_junction
from platoonopt.params import RunParams
from platoonopt.sumo.binaries import sumo_binary, sumo_env

SPEED_LIMIT_MPS = 29.06
ROUTES = {"main": ("main_in", "main_out", "main_end"), "ramp": ("ramp_in", "main_out", "main_end")}


@dataclass(frozen=True)
class Vehicle:
    vehicle_id: str
    branch: str  # "main" or "ramp"
    depart_s: float
    type_id: str = CAV_TYPE_ID


def compile_merge_net(
    folder: Path, main_m: float = 2500.0, ramp_m: float = 2000.0, acc_m: float = 300.0, end_m: float = 2500.0
) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    v = SPEED_LIMIT_MPS
    nodes = f"""<nodes>
  <node id="A" x="0" y="0"/><node id="R" x="{main_m - ramp_m + 1.0}" y="-60"/>
  <node id="M" x="{main_m}" y="0"/><node id="B" x="{main_m + acc_m}" y="0"/>
  <node id="E" x="{main_m + acc_m + end_m}" y="0"/>
</nodes>"""
    edges = f"""<edges>
  <edge id="main_in" from="A" to="M" numLanes="1" speed="{v}" priority="3"/>
  <edge id="ramp_in" from="R" to="M" numLanes="1" speed="{v}" priority="1"/>
  <edge id="main_out" from="M" to="B" numLanes="2" speed="{v}" priority="3"/>
  <edge id="main_end" from="B" to="E" numLanes="1" speed="{v}" priority="3"/>
</edges>"""
    conns = """<connections>
  <connection from="main_in" to="main_out" fromLane="0" toLane="1"/>
  <connection from="ramp_in" to="main_out" fromLane="0" toLane="0"/>
  <connection from="main_out" to="main_end" fromLane="1" toLane="0"/>
</connections>"""
    (folder / "n.nod.xml").write_text(nodes)
    (folder / "n.edg.xml").write_text(edges)
    (folder / "n.con.xml").write_text(conns)
    net = folder / "merge.net.xml"
    subprocess.run(
        [
            str(sumo_binary("netconvert")),
            "-n",
            "n.nod.xml",
            "-e",
            "n.edg.xml",
            "-x",
            "n.con.xml",
            "-o",
            net.name,
            "--no-turnarounds",
            "true",
            "--offset.disable-normalization",
            "true",
            "--no-warnings",
            "true",
        ],
        cwd=folder,
        check=True,
        env=sumo_env(),
        capture_output=True,
    )
    return net


def merge_scenario(
    folder: Path,
    params: RunParams,
    vehicles: Sequence[Vehicle],
    *,
    flows: Sequence[tuple[str, str, float]] = (),
    net_kwargs: dict | None = None,
) -> BuiltScenario:
    """Write routes, detectors and a ``.sumocfg`` for ``vehicles`` (and ``flows``: branch, type, veh/h)."""
    folder.mkdir(parents=True, exist_ok=True)
    net_file = compile_merge_net(folder, **(net_kwargs or {}))
    net = read_network(net_file)
    layout, placements = resolve_junction(
        net,
        JunctionSpec("J1", "main_in", "ramp_in", "main_out"),
        params.d1_m,
        params.d2_m,
        params.threshold_s,
    )
    add = folder / "detectors.add.xml"
    add.write_text(detectors_xml(list(placements)))
    lines = ["<routes>", *vtypes_xml(params, SPEED_LIMIT_MPS)]
    for name, edges in ROUTES.items():
        lines.append(f'  <route id="r_{name}" edges="{" ".join(edges)}"/>')
    items = []
    for veh in vehicles:
        how = (
            'departLane="first" departSpeed="desired"'
            if veh.type_id == CAV_TYPE_ID
            else 'departLane="best" departSpeed="max"'
        )
        items.append(
            (
                veh.depart_s,
                f'  <vehicle id="{veh.vehicle_id}" type="{veh.type_id}" route="r_{veh.branch}" '
                f'depart="{veh.depart_s:.2f}" {how}/>',
            )
        )
    for k, (branch, type_id, vph) in enumerate(flows):
        how = (
            'departLane="first" departSpeed="desired"'
            if type_id == CAV_TYPE_ID
            else 'departLane="best" departSpeed="max"'
        )
        items.append(
            (
                0.0,
                f'  <flow id="f{k}_{branch}_{type_id}" type="{type_id}" route="r_{branch}" begin="0" '
                f'end="{params.duration_s:g}" period="exp({vph / 3600.0!r})" {how}/>',
            )
        )
    lines += [text for _, text in sorted(items, key=lambda it: it[0])]
    lines.append("</routes>")
    routes = folder / "merge.rou.xml"
    routes.write_text("\n".join(lines) + "\n")
    cfg = folder / "merge.sumocfg"
    cfg.write_text(f"""<configuration>
  <input><net-file value="{net_file.name}"/><route-files value="{routes.name}"/>
    <additional-files value="{add.name}"/></input>
  <time><begin value="0"/><end value="{params.duration_s:g}"/>
    <step-length value="{params.step_length_s:g}"/></time>
  <processing><collision.check-junctions value="true"/></processing>
</configuration>
""")
    return BuiltScenario(
        name="merge-test",
        directory=folder,
        net_file=net_file,
        route_file=routes,
        additional_file=add,
        sumocfg_file=cfg,
        junctions=(layout,),
        cav_type_id=CAV_TYPE_ID,
        cacc_type_id=CACC_TYPE_ID,
        background_type_ids=(BACKGROUND_TYPE_ID,),
        seed=0,
        duration_s=params.duration_s,
        step_length_s=params.step_length_s,
    )
