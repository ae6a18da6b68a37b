"""Windowed re-pairing: on a detection, re-pair only the tail of a zone the new vehicles can affect.

A detection changes a zone's vehicles, which re-pairs the whole zone (tables, grid and DP for every
vehicle). The new vehicle comes last in the first-in-first-out order (its detection time is its
rank), so it can change the plans of the platoons right ahead of it; the window re-pairs only the
last ``platoons`` platoons of the plan in force plus the new vehicles, and keeps the plans of the
vehicles ahead (their tracks, when they still hold).

Boundary. The window starts at a platoon break of the plan in force: its first vehicle leads a
platoon (or drives alone). The last vehicle ahead of the window, the *boundary vehicle*, enters
the window's pairing as an anchor passing at its planned slot, with the members ahead of it in its
platoon, so a window vehicle may still join its platoon (up to ``max_platoon_size``) and no window
vehicle passes before it (the FIFO coupling). The boundary vehicle's slot must be one the plan
holds it to (a QP profile or a released vehicle on time; not a chaser, which passes after its slot).

The window gives up the optimum over the whole zone: a new vehicle could pay for re-timing a
platoon ahead of the window. :func:`window_vehicles` returns ``None`` (re-pair the whole zone)
when the window covers the zone, when a new vehicle is not last in the order, or when the boundary
does not hold; the caller also re-pairs the whole zone when the window has no feasible plan.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence

from platoonopt.controllers.pairing import PairingVehicle
from platoonopt.controllers.replan import Track


def window_vehicles(
    vehicles: Sequence[PairingVehicle],
    tracks: Mapping[str, Track],
    new_ids: Collection[str],
    platoons: int,
) -> tuple[list[PairingVehicle], tuple[str, ...]] | None:
    """The window's pairing vehicles (the boundary vehicle first, as anchor) and the fixed vehicles.

    ``vehicles``: the zone's pairing vehicles (the anchor, if any, and every vehicle with its
    ``order_s``); ``tracks``: the plan in force of the vehicles that are not new; ``new_ids``: the
    vehicles not in that plan; ``platoons``: how many of the plan's last platoons the window
    re-pairs. ``None``: re-pair the whole zone.
    """
    if platoons <= 0 or not new_ids:
        return None
    anchors = [v for v in vehicles if v.passed_at_s is not None]
    movers = [v for v in vehicles if v.passed_at_s is None]
    if any(v.order_s is None for v in movers):
        return None
    movers.sort(key=lambda v: (v.order_s, v.vehicle_id))
    old = [v for v in movers if v.vehicle_id not in new_ids]
    if not old or any(v.vehicle_id in new_ids for v in movers[: len(old)]):
        return None  # no plan ahead, or a new vehicle is not behind every planned one
    if any(v.vehicle_id not in tracks for v in old):
        return None
    # block starts of the plan in force: a vehicle that does not follow the one before it leads
    ahead_id = anchors[0].vehicle_id if anchors else None
    starts = []
    for i, v in enumerate(old):
        pred = tracks[v.vehicle_id].predecessor_id
        if pred is None or pred != (old[i - 1].vehicle_id if i else ahead_id):
            starts.append(i)  # (the first vehicle may instead complete the anchor's platoon)
    if platoons > len(starts) or starts[-platoons] == 0:
        return None  # the window covers the zone
    first = starts[-platoons]
    boundary = old[first - 1]
    track = tracks[boundary.vehicle_id]
    if track.kind not in ("profile", "cruise"):
        return None
    # members ahead of the boundary vehicle in its platoon
    earlier = [s for s in starts if s < first]
    if earlier:
        ahead = first - 1 - earlier[-1]
    else:  # its block completes the anchor's platoon
        ahead = anchors[0].members_ahead + first
    anchor = PairingVehicle(
        boundary.vehicle_id,
        None,
        boundary.route_edges,
        track.arrival_s,
        ahead,
        credited_m=boundary.credited_m,
    )
    fixed = tuple(v.vehicle_id for v in old[:first])
    return [anchor, *old[first:], *(v for v in movers if v.vehicle_id in new_ids)], fixed
