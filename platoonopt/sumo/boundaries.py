"""Induction loops on every zone boundary, so zone fuel is booked at SUMO's own crossing times.

The executor adds these loops (an extra additional file next to SUMO's outputs; loops do not change
the traffic) and reads them each step with ``inductionloop.getVehicleData``, whose entry times SUMO
interpolates within the step. A loop has one or more *roles* ``(zone, +1 | -1)``: crossing it enters
or leaves that zone (:func:`platoonopt.sumo.ledger.zone_index`). Crossing an entry loop while already
inside (or an exit loop while outside) means nothing, which lets loops sit where zone and non-zone
traffic share a lane.

Boundaries of a junction's coordination zone: its D1 detectors (entry; a loop of this file on each
detector's lane and position stands in for the scenario's own loop, whose aggregation period is a
day, so that its reads stay short; the closed loop reads the scenario's loop itself if they differ),
the end of both approach edges (exit: the junction), and the start of every other road leaving a
zone edge (exit, e.g. an off-ramp) or entering one (entry). Of its cruising zone: the end of both
approach edges (entry), the D2 end (exit; nothing where the zone runs to the end of the network),
and side roads as above (an on-ramp joining inside D2 enters it, an off-ramp leaves it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from platoonopt.scenario.built import JunctionLayout
from platoonopt.scenario.sumo_xml import child, document, element, induction_loop
from platoonopt.sumo.ledger import COORDINATION, CRUISE, zone_index

#: Distance (m) of a loop from the edge end or start it marks.
EDGE_MARGIN_M = 0.0

#: Aggregation period (s) of the boundary loops (they write no file). SUMO scans the vehicles a loop
#: has seen in its current and previous period on every ``getVehicleData`` and
#: ``getLastStepVehicleNumber``; both periods are scanned, so the last step's vehicles are the same
#: for any period of at least one step, and a short one keeps the scans short in long runs.
LOOP_PERIOD_S = 60.0


@dataclass
class BoundaryLoop:
    loop_id: str
    lane_id: str
    pos_m: float
    roles: list[tuple[int, int]] = field(default_factory=list)  # (zone, +1 enter | -1 leave)
    passage: tuple[int, str] | None = None  # (junction index, branch) for an approach-end loop
    existing: bool = False  # one of the scenario's own detectors
    detector: str | None = None  # the scenario's D1 detector this loop stands in for (same spot)


def boundary_loops(net: Any, junctions: Sequence[JunctionLayout]) -> list[BoundaryLoop]:
    """Loops (with their roles) on every zone boundary; ``net`` is a sumolib network."""
    loops: dict[tuple[str, float], BoundaryLoop] = {}

    def add(lane: Any, pos: float, role: tuple[int, int], passage: tuple[int, str] | None = None) -> None:
        pos = round(min(max(pos, EDGE_MARGIN_M), lane.getLength() - EDGE_MARGIN_M), 3)
        key = (lane.getID(), pos)
        loop = loops.get(key)
        if loop is None:
            loop = loops[key] = BoundaryLoop(f"zb_{len(loops)}", lane.getID(), pos)
        if role not in loop.roles:
            loop.roles.append(role)
        if passage is not None:
            loop.passage = passage

    def edge_start(edge: Any, role: tuple[int, int]) -> None:
        for lane in edge.getLanes():
            add(lane, EDGE_MARGIN_M, role)

    def real(edges: Any) -> list[Any]:
        return [e for e in edges if e.getFunction() != "internal"]

    out: list[BoundaryLoop] = []
    for j, layout in enumerate(junctions):
        zc, zd = zone_index(COORDINATION, j), zone_index(CRUISE, j)
        approaches = set(layout.approach_edges.values())
        coord_edges = {s.edge_id for segs in layout.coordination_zone.values() for s in segs}
        for branch, segs in layout.coordination_zone.items():
            out.extend(
                _detector_loops(net.getEdge(segs[0].edge_id), segs[0].start_m, layout.detectors[branch], zc)
            )
            for seg in segs:
                edge = net.getEdge(seg.edge_id)
                if seg.edge_id in approaches:
                    for lane in edge.getLanes():
                        add(lane, lane.getLength() - EDGE_MARGIN_M, (zc, -1), passage=(j, branch))
                        add(lane, lane.getLength() - EDGE_MARGIN_M, (zd, +1))
                else:
                    for nxt in real(edge.getOutgoing()):
                        if nxt.getID() not in coord_edges:
                            edge_start(nxt, (zc, -1))
                if seg is not segs[0]:
                    for prev in real(edge.getIncoming()):
                        if prev.getID() not in coord_edges:
                            edge_start(edge, (zc, +1))
        cruise = layout.cruise_zone
        cruise_edges = {s.edge_id for s in cruise}
        for k, seg in enumerate(cruise):
            edge = net.getEdge(seg.edge_id)
            last = k == len(cruise) - 1
            if last and seg.end_m < edge.getLength() - 1e-6:
                for lane in edge.getLanes():
                    add(lane, seg.end_m, (zd, -1))
            else:
                for nxt in real(edge.getOutgoing()):
                    if nxt.getID() not in cruise_edges:
                        edge_start(nxt, (zd, -1))
            if k > 0:
                for prev in real(edge.getIncoming()):
                    if prev.getID() not in cruise_edges and prev.getID() not in approaches:
                        edge_start(edge, (zd, +1))
    return out + list(loops.values())


def _detector_loops(edge: Any, start_m: float, detectors: Sequence[str], zone: int) -> list[BoundaryLoop]:
    """Entry loops of a coordination zone starting at ``start_m`` on ``edge``: one per lane, standing in
    for the scenario's detectors (one per lane, in lane order, at the zone start or the lane end)."""
    lanes = edge.getLanes()
    if len(lanes) != len(detectors):
        return [BoundaryLoop(d, "", start_m, [(zone, +1)], existing=True) for d in detectors]
    return [
        BoundaryLoop(f"zb_{d}", lane.getID(), min(start_m, lane.getLength()), [(zone, +1)], detector=d)
        for d, lane in zip(detectors, lanes, strict=True)
    ]


def loops_xml(loops: Sequence[BoundaryLoop]) -> str:
    """Additional file with the new loops (the scenario's own detectors are already loaded)."""
    root = element("additional")
    for lp in loops:
        if not lp.existing:
            child(root, "inductionLoop", induction_loop(lp.loop_id, lp.lane_id, lp.pos_m, LOOP_PERIOD_S))
    return document(root)


def write_loops(net_file: Path, junctions: Sequence[JunctionLayout], out_file: Path) -> list[BoundaryLoop]:
    """Compute the boundary loops of ``junctions`` in ``net_file`` and write them to ``out_file``."""
    from platoonopt.scenario.network import read_network

    loops = boundary_loops(read_network(net_file), junctions)
    out_file.write_text(loops_xml(loops), encoding="utf-8")
    return loops
