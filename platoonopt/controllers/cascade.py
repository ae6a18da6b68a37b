"""The junctions of a corridor as one cascade: their order along the road and how far platoons reach.

Each :class:`~platoonopt.controllers.base.JunctionInfo` maps the mainline edges after its merge to
their distance from it (``downstream_m``). A junction lies downstream of another when its own edges
appear in the other's map, at a constant offset; that offset is the distance between the two merges.
From the offsets follow the corridor position of every junction and the *cascade horizon* of a
junction: how far after it platooning can still be counted, up to the end of the last downstream
junction's cruising zone (its D2), where the corridor's accounting ends.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from platoonopt.controllers.base import JunctionInfo


def junction_offset_m(upstream: JunctionInfo, downstream: JunctionInfo) -> float | None:
    """Distance (m) from ``upstream``'s merge to ``downstream``'s; ``None`` if it is not downstream.

    Measured on the first edge of ``downstream``'s map that ``upstream``'s map also holds.
    """
    if upstream.junction_id == downstream.junction_id:
        return 0.0
    for edge, dist_m in sorted(downstream.downstream_m.items(), key=lambda item: item[1]):
        if edge in upstream.downstream_m:
            offset = float(upstream.downstream_m[edge] - dist_m)
            return offset if offset > 0 else None
    return None


def corridor_positions_m(junctions: Sequence[JunctionInfo]) -> dict[str, float]:
    """Junction id -> position (m) along the corridor, 0 at the junction with the most downstream of it.

    A junction not downstream of that one (a separate corridor) is placed at 0 as well; positions are
    used only to compare junctions of one cascade.
    """
    if not junctions:
        return {}
    reach = {
        j.junction_id: sum(junction_offset_m(j, other) is not None for other in junctions) for j in junctions
    }
    root = max(junctions, key=lambda j: (reach[j.junction_id], j.junction_id == junctions[0].junction_id))
    out = {}
    for j in junctions:
        offset = junction_offset_m(root, j)
        out[j.junction_id] = offset if offset is not None else 0.0
    return out


def cascade_horizon_m(info: JunctionInfo, junctions: Sequence[JunctionInfo]) -> float:
    """How far (m) after ``info``'s merge platooning counts: to the end of the cruising zone of the
    last junction downstream of it (its own D2 when none is)."""
    ends = [info.d2_m]
    for other in junctions:
        offset = junction_offset_m(info, other)
        if offset is not None and offset > 0:
            ends.append(offset + other.d2_m)
    return max(ends)


def cascade_horizons_m(junctions: Sequence[JunctionInfo]) -> Mapping[str, float]:
    """Junction id -> :func:`cascade_horizon_m`."""
    return {j.junction_id: cascade_horizon_m(j, junctions) for j in junctions}
