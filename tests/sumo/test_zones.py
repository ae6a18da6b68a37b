"""Zone lookup on a real network: the per-tick tuple form agrees with the zone pieces it is built from."""

from __future__ import annotations

from pathlib import Path

from platoonopt.scenario.spec import build_scenario, load_scenario
from platoonopt.sumo.backend import open_sumo
from platoonopt.sumo.ledger import COORDINATION, CRUISE
from platoonopt.sumo.zones import Location, ZoneMap, ZonePiece


def _reference(pieces: tuple[ZonePiece, ...], pos_m: float) -> Location:
    """The lookup spelled out on the pieces: first piece of each kind that contains the position."""
    inside = [p for p in pieces if p.full or p.segment.start_m <= pos_m <= p.segment.end_m]
    coord = next((p for p in inside if p.zone == COORDINATION), None)
    cruise = next((p for p in inside if p.zone == CRUISE), None)
    return Location(
        junction_id=coord.junction_id if coord else None,
        branch=coord.branch if coord else None,
        dist_to_junction_m=max(coord.distance_m(pos_m), 0.0) if coord else None,
        cruise_junction_id=cruise.junction_id if cruise else None,
        dist_past_junction_m=max(cruise.distance_m(pos_m), 0.0) if cruise else None,
    )


def test_where_and_locate_agree_with_the_pieces_on_every_zone_edge(tmp_path: Path) -> None:
    scenario = load_scenario("i210", {"duration_s": 10.0, "background_ratio": 0.0})
    built = build_scenario(scenario, tmp_path / "build", seed=1)
    conn = open_sumo(built.sumocfg_file, ["--no-step-log", "true", "--no-warnings", "true"])
    try:
        zones = ZoneMap(built.junctions, conn.lane.getLength, conn.lane.getLinks, conn.edge.getLaneNumber)
        lengths = {edge: conn.lane.getLength(f"{edge}_0") for edge in zones.pieces_by_edge}
    finally:
        conn.close()
    assert zones.where("no-such-edge", 1.0) == (None,) * 5
    checked = both = 0
    for edge, pieces in zones.pieces_by_edge.items():
        ends = sorted(
            {0.0, lengths[edge], *(p.segment.start_m for p in pieces), *(p.segment.end_m for p in pieces)}
        )
        positions = {*ends, *(0.5 * (a + b) for a, b in zip(ends, ends[1:], strict=False))}
        for pos in sorted(positions):
            want = _reference(pieces, pos)
            assert zones.locate(edge, pos) == want, (edge, pos)
            assert zones.where(edge, pos) == tuple(vars(want).values()), (edge, pos)
            checked += 1
            both += want.junction_id is not None and want.cruise_junction_id is not None
    assert checked > 100 and both > 0  # overlapping zones (a cruising zone over the next junction's) too
