"""Edge -> zone lookup for the coordination and cruising zones of every junction.

A :class:`ZoneMap` turns the :class:`~platoonopt.scenario.built.JunctionLayout` segments into *pieces* grouped
by edge, so that the executor can locate a single vehicle (edge, lane position) in every zone it is
in: for the controllers' vehicle states, and for vehicles inserted inside a zone.

Internal (junction-crossing) lanes belong to the zone around them: those between two edges of one
zone, and the lanes crossing the junction itself from either approach onto the merge edge, which
start the cruising zone (distance past the junction counts from the end of the approach edge, as in
the layout's ``offset_m``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from platoonopt.scenario.built import JunctionLayout, ZoneSegment
from platoonopt.sumo.ledger import COORDINATION, CRUISE, zone_index

LinksOf = Callable[[str], Sequence[tuple]]  # lane.getLinks(lane_id)


@dataclass(frozen=True)
class ZonePiece:
    """One segment of one zone: ``zone`` is COORDINATION or CRUISE; ``full`` if it covers its whole edge."""

    zone: int
    junction_index: int
    junction_id: str
    branch: str | None
    segment: ZoneSegment
    full: bool
    zone_length_m: float  # length of the whole zone this piece belongs to (of its branch)

    @property
    def z(self) -> int:
        """Index of the piece's zone among all zones (:func:`~platoonopt.sumo.ledger.zone_index`)."""
        return zone_index(self.zone, self.junction_index)

    def distance_m(self, pos_m: float) -> float:
        """Distance to the junction (coordination) or past it (cruise) at lane position ``pos_m``."""
        seg = self.segment
        if self.zone == COORDINATION:
            return seg.offset_m - (pos_m - seg.start_m)
        return seg.offset_m + (pos_m - seg.start_m)


@dataclass(frozen=True)
class Location:
    """Where one vehicle is relative to the zones (``None``: not in such a zone)."""

    junction_id: str | None = None
    branch: str | None = None
    dist_to_junction_m: float | None = None
    cruise_junction_id: str | None = None
    dist_past_junction_m: float | None = None


class ZoneMap:
    """Zone pieces of all junctions, grouped by edge.

    ``lane_length_m(lane)`` gives a lane's length, ``links_of(lane)`` SUMO's ``lane.getLinks`` and
    ``lane_count(edge)`` an edge's number of lanes (used to find the internal lanes between zone edges).
    """

    def __init__(
        self,
        junctions: Sequence[JunctionLayout],
        lane_length_m: Callable[[str], float],
        links_of: LinksOf,
        lane_count: Callable[[str], int],
    ) -> None:
        def edge_length(edge: str) -> float:
            return lane_length_m(f"{edge}_0")

        def internal(a: str, b: str) -> list[list[tuple[str, float]]]:
            return _internal_chains(a, b, links_of, lane_count, lane_length_m)

        pieces: list[ZonePiece] = []
        self.junctions = tuple(junctions)
        self.cruise_length_m: list[float] = []
        for j, layout in enumerate(junctions):
            jid = layout.junction_id
            last = layout.cruise_zone[-1] if layout.cruise_zone else None
            cruise_len = last.offset_m + (last.end_m - last.start_m) if last else 0.0
            self.cruise_length_m.append(cruise_len)
            for branch, segments in layout.coordination_zone.items():
                coord_len = segments[0].offset_m
                for seg in segments:
                    pieces.append(self._piece(COORDINATION, j, jid, branch, seg, edge_length, coord_len))
                for a, b in zip(segments, segments[1:], strict=False):
                    for chain in internal(a.edge_id, b.edge_id):
                        remaining = b.offset_m + sum(length for _, length in chain)
                        for lane_id, length in chain:
                            seg = ZoneSegment(_edge_of(lane_id), 0.0, length, remaining)
                            pieces.append(ZonePiece(COORDINATION, j, jid, branch, seg, True, coord_len))
                            remaining -= length
            cruise_links = [
                (approach, layout.merge_edge, 0.0)
                for approach in dict.fromkeys(layout.approach_edges.values())
            ]
            for a, b in zip(layout.cruise_zone, layout.cruise_zone[1:], strict=False):
                if a.end_m >= edge_length(a.edge_id) - 1e-6:
                    cruise_links.append((a.edge_id, b.edge_id, a.offset_m + (a.end_m - a.start_m)))
            for a_edge, b_edge, base in cruise_links:
                for chain in internal(a_edge, b_edge):
                    travelled = base
                    for lane_id, length in chain:
                        seg = ZoneSegment(_edge_of(lane_id), 0.0, length, travelled)
                        pieces.append(ZonePiece(CRUISE, j, jid, None, seg, True, cruise_len))
                        travelled += length
            for seg in layout.cruise_zone:
                pieces.append(self._piece(CRUISE, j, jid, None, seg, edge_length, cruise_len))
        by_edge: dict[str, list[ZonePiece]] = {}
        for piece in pieces:
            same = by_edge.setdefault(piece.segment.edge_id, [])
            if not any(p.zone == piece.zone and p.junction_index == piece.junction_index for p in same):
                same.append(piece)
        # cruise pieces first: a vehicle in both kinds of zone ends up booked to the coordination zone
        self.pieces_by_edge: dict[str, tuple[ZonePiece, ...]] = {
            e: tuple(sorted(ps, key=lambda p: -p.zone)) for e, ps in by_edge.items()
        }

        self._by_zone_edge: dict[tuple[int, str], ZonePiece] = {
            (p.z, e): p for e, ps in self.pieces_by_edge.items() for p in ps
        }
        # per edge: (full, start_m, end_m, coordination?, junction id, branch, offset_m) of each piece
        self._spans: dict[str, tuple[tuple, ...]] = {
            e: tuple(
                (p.full, p.segment.start_m, p.segment.end_m, p.zone == COORDINATION)
                + (p.junction_id, p.branch, p.segment.offset_m)
                for p in ps
            )
            for e, ps in self.pieces_by_edge.items()
            if ps
        }

    @staticmethod
    def _piece(
        zone: int,
        j: int,
        jid: str,
        branch: str | None,
        seg: ZoneSegment,
        edge_length_m: Callable[[str], float],
        zone_length_m: float,
    ) -> ZonePiece:
        full = seg.start_m <= 1e-6 and seg.end_m >= edge_length_m(seg.edge_id) - 1e-6
        return ZonePiece(zone, j, jid, branch, seg, full, zone_length_m)

    def zones_at(self, edge_id: str, pos_m: float) -> list[int]:
        """Indices of every zone containing lane position ``pos_m`` of ``edge_id``."""
        return [
            p.z
            for p in self.pieces_by_edge.get(edge_id, ())
            if p.full or p.segment.start_m <= pos_m <= p.segment.end_m
        ]

    def locate(self, edge_id: str, pos_m: float) -> Location:
        """The zones a vehicle at ``pos_m`` on ``edge_id`` is in (first junction of each kind wins)."""
        return Location(*self.where(edge_id, pos_m))

    def where(
        self, edge_id: str, pos_m: float
    ) -> tuple[str | None, str | None, float | None, str | None, float | None]:
        """:meth:`locate` as a plain tuple, in :class:`Location`'s field order (for the per-tick reads)."""
        pieces = self._spans.get(edge_id)
        if pieces is None:
            return _NOWHERE
        coord: tuple | None = None
        cruise: tuple | None = None
        for span in pieces:
            if span[0] or span[1] <= pos_m <= span[2]:
                if span[3]:
                    if coord is None:
                        coord = span
                elif cruise is None:
                    cruise = span
        # ZonePiece.distance_m, inlined
        if coord is None:
            jid = branch = to_m = None
        else:
            jid, branch, to_m = coord[4], coord[5], max(coord[6] - (pos_m - coord[1]), 0.0)
        if cruise is None:
            return jid, branch, to_m, None, None
        return jid, branch, to_m, cruise[4], max(cruise[6] + (pos_m - cruise[1]), 0.0)


#: :meth:`ZoneMap.where` off every zone
_NOWHERE: tuple[None, None, None, None, None] = (None, None, None, None, None)


def _edge_of(lane_id: str) -> str:
    return lane_id.rsplit("_", 1)[0]


def _internal_chains(
    from_edge: str,
    to_edge: str,
    links_of: LinksOf,
    lane_count: Callable[[str], int],
    lane_length_m: Callable[[str], float],
) -> list[list[tuple[str, float]]]:
    """Chains of internal lanes (id, length) crossing from ``from_edge`` onto ``to_edge``.

    A link's ``via`` lane may itself continue through further internal lanes (internal junctions);
    each chain lists them in driving order.
    """
    chains: list[list[tuple[str, float]]] = []
    for k in range(lane_count(from_edge)):
        for link in links_of(f"{from_edge}_{k}"):
            to_lane, via = link[0], link[4]
            if _edge_of(to_lane) != to_edge or not via:
                continue
            chain: list[tuple[str, float]] = []
            lane = via
            while lane and lane.startswith(":") and len(chain) < 8:
                chain.append((lane, lane_length_m(lane)))
                nxt = [lk[4] for lk in links_of(lane) if lk[0] == to_lane]
                lane = nxt[0] if nxt else ""
            chains.append(chain)
    return chains
