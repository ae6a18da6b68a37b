"""A junction's coordination zone as the MPC's pairing sees it.

From the measured states of the controlled vehicles inside one coordination zone (and the last
vehicle past the junction, the *anchor*, while planned members can still join it) this module builds
the pairing's inputs -- each vehicle's arrival table, route, committed link and FIFO rank -- and
solves the pairing (:mod:`platoonopt.controllers.pairing`), in detection order or, when that order
can no longer be kept, in any order. :func:`planning_decel_mps2` is the deceleration the plans use.

Planning deceleration. SUMO burns no fuel below its coasting deceleration, and ``setSpeed``-like
commands reach a commanded speed within one SUMO step, so a planned deceleration a is driven as
a·control_period/step. Gentle decelerations (90 % of the gentlest coasting threshold over
[v_min, V̂f], scaled by step/period) stay on the fuel polynomial, where the QP's surrogate holds;
with ``hard_braking`` (the default) the pairing prices the cheaper of the gentle and the hard
(up to decel, fuel cut) maneuver at every arrival time and the QP may brake at decel: gentle
braking alone leaves a follower little room to catch up, and the QP then often finds no profile
(measurements: ``docs/design/mpc.md``).

Cost model. Pairing, maneuver tables and the QP price ``context.fuel_model``, any
:class:`~platoonopt.consumption.CostModel`: the HBEFA fuel model, or in electric mode the electric
truck's battery energy, whose pairing also charges each member the join cost of the CACC closing
excursion (see ``join_gap_m`` for when members join there).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from platoonopt.controllers.arrivals import ArrivalTabulator, family_tables
from platoonopt.controllers.base import ControlContext, Observation, VehicleState
from platoonopt.controllers.maneuver import ArrivalTable, envelope
from platoonopt.controllers.pairing import (
    InfeasiblePairing,
    PairingResult,
    PairingSettings,
    PairingVehicle,
    solve_pairing,
)
from platoonopt.controllers.replan import PlanKey


@dataclass(frozen=True)
class Member:
    """One planned member of a platoon: its state, arrival table and the planned time to arrival."""

    vehicle_id: str
    predecessor_id: str | None
    state: VehicleState
    table: ArrivalTable
    duration_s: float
    late: bool  # it cannot reach its slot and joins late by chasing


@dataclass
class Passed:
    """The last controlled vehicle past a junction."""

    vehicle_id: str
    time_s: float
    route_edges: tuple[str, ...]


#: The anchor of a pairing: the last vehicle past the junction and the members ahead of it.
Anchor = tuple[Passed, int]


def zone_anchor(last: Passed | None, obs: Observation, window_s: float, limit: int) -> Anchor | None:
    """The last vehicle past a junction while it can still be joined, and the members ahead of it."""
    if last is None or obs.time_s - last.time_s > window_s:
        return None
    return last, members_ahead(last.vehicle_id, obs, limit)


def members_ahead(vehicle_id: str, obs: Observation, limit: int) -> int:
    """How many platoon members drive ahead of ``vehicle_id`` now, following the executor's links."""
    count, vid = 0, vehicle_id
    while count < limit:
        state = obs.vehicles.get(vid)
        if state is None or state.predecessor_id is None:
            break
        count, vid = count + 1, state.predecessor_id
    return count


def plan_key(zone: Sequence[VehicleState], anchor: Anchor | None, joined: Mapping[str, str]) -> PlanKey:
    """What the pairing of a zone reads besides the states: its vehicles, its anchor, their links."""
    return PlanKey(
        tuple(s.vehicle_id for s in zone),
        (anchor[0].vehicle_id, anchor[0].time_s, anchor[1]) if anchor is not None else None,
        tuple(joined.get(s.vehicle_id) for s in zone),
    )


def pairing_vehicles(
    zone: Sequence[VehicleState],
    anchor: Anchor | None,
    ctx: ControlContext,
    jid: str,
    now_s: float,
    tabulators: Sequence[ArrivalTabulator],
    routes: Mapping[str, tuple[str, ...]],
    detected: Mapping[str, float],
    joined: Mapping[str, str],
) -> tuple[list[PairingVehicle], dict[str, ArrivalTable]]:
    """The pairing's vehicles (the last one past the junction first, as anchor) and their tables."""
    dists = [max(s.dist_to_junction_m, 0.0) for s in zone]
    speeds = [min(max(s.speed_mps, 0.0), ctx.v_cap_mps) for s in zone]
    families = family_tables(tabulators, dists, speeds)
    tables = {s.vehicle_id: envelope(*(f[i] for f in families)) for i, s in enumerate(zone)}
    return ranked_vehicles(zone, anchor, ctx, jid, now_s, routes, detected, joined, tables), tables


def ranked_vehicles(
    zone: Sequence[VehicleState],
    anchor: Anchor | None,
    ctx: ControlContext,
    jid: str,
    now_s: float,
    routes: Mapping[str, tuple[str, ...]],
    detected: Mapping[str, float],
    joined: Mapping[str, str],
    tables: Mapping[str, ArrivalTable] | None = None,
) -> list[PairingVehicle]:
    """The pairing's vehicles: routes, links and FIFO ranks, with their arrival tables if given."""
    d1_m = ctx.junction(jid).d1_m
    vehicles = [
        PairingVehicle(
            s.vehicle_id,
            None if tables is None else tables[s.vehicle_id],
            routes.get(s.vehicle_id, ()),
            committed_to=joined.get(s.vehicle_id),
            order_s=detected.get(s.vehicle_id, now_s - (d1_m - s.dist_to_junction_m) / ctx.v0_mps),
        )
        for s in zone
    ]
    if anchor is not None:
        last, ahead = anchor
        vehicles.insert(0, PairingVehicle(last.vehicle_id, None, last.route_edges, last.time_s, ahead))
    return vehicles


def solve_zone(
    now_s: float, vehicles: Sequence[PairingVehicle], settings: PairingSettings
) -> PairingResult | None:
    """The optimal pairing in detection order, else in any order; ``None`` if neither exists."""
    try:
        return solve_pairing(now_s, vehicles, settings)
    except InfeasiblePairing:
        pass
    # the detection order can no longer be kept (e.g. vehicles overtook): order by arrival
    unordered = [dataclasses.replace(v, order_s=None) for v in vehicles]
    try:
        return solve_pairing(now_s, unordered, settings)
    except InfeasiblePairing:
        return None


def planning_decel_mps2(fuel_model: object, context: ControlContext, v_min_mps: float) -> float:
    """Largest planned deceleration that stays above SUMO's coasting cut once driven by ``setSpeed``."""
    decel = context.decel_mps2
    if getattr(fuel_model, "coasting_cut", False) and hasattr(fuel_model, "coasting_decel_mps2"):
        speeds = np.linspace(v_min_mps, context.v_cap_mps, 21)
        gentlest = float(np.min(np.abs(fuel_model.coasting_decel_mps2(speeds))))
        ratio = context.step_length_s / context.control_period_s
        decel = min(decel, 0.9 * gentlest * ratio)
    return decel
