"""The clairvoyant bound: the optimal pairing over a whole run's detections, computed in hindsight.

Online policies decide as vehicles are detected; this one knows every detection of the run at once.
For each junction it pairs all detected CAVs optimally (:func:`platoonopt.controllers.pairing.solve_pairing`)
from their state at detection (distance D1 to the junction, detected speed), so its ΔF1 + ΔF2 is the
least any policy can achieve *within the pairing model*: vehicles act only once detected, the merge
is first come first served, a platoon passes the junction as a train at ``platoon_gap_s`` spacing,
speeds stay in [v_min, V̂f], ΔF1 is priced by the three-phase maneuvers (the cheaper of gentle
decelerations, which stay on SUMO's fuel polynomial, and hard ones at ``decel_mps2``, which reach
further) and ΔF2 is -η·θ·(shared distance, capped at D2).

``fuel_bound_g = uncoordinated total fuel + min(ΔF1 + ΔF2)``: a lower bound on the total fuel of the
run under any coordination the model describes. It is not a bound on everything SUMO can produce:
profiles outside the maneuver family (e.g. gliding below the coasting cut), η credited beyond D2
by the executor's ledger, or traffic interactions can put a simulated policy below it; compare
reports the distance to it either way.

Late joins (``late_join_s``, as in the MPC): a trailing member may pass up to that long after its
slot and chase its predecessor after the junction, priced by the same model the MPC plans with, so
the bound is the hindsight optimum of the MPC's own model.

Independent clusters: sorted by detection, the vehicles split wherever the next earliest arrival
lies beyond every earlier latest arrival plus (max_platoon_size − 1)·gap + late_join_s; no platoon and no FIFO
constraint spans such a split, so solving clusters separately is exact and keeps the grids small.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from platoonopt.controllers.base import JunctionInfo
from platoonopt.controllers.maneuver import ArrivalTable, ManeuverLimits, arrival_table, envelope
from platoonopt.controllers.pairing import PairingSettings, PairingVehicle, PlannedPlatoon, solve_pairing
from platoonopt.errors import check_range
from platoonopt.params import BOUNDS


@dataclass(frozen=True)
class BoundResult:
    """The hindsight-optimal ΔF1/ΔF2 (g) overall and per junction, and the platoons achieving it."""

    delta_f1_g: float
    delta_f2_g: float
    junctions: pd.DataFrame
    platoons: pd.DataFrame

    @property
    def delta_g(self) -> float:
        return self.delta_f1_g + self.delta_f2_g

    def fuel_bound_g(self, uncoordinated_fuel_g: float) -> float:
        """Lower bound on total fuel (g) given the uncoordinated run's total fuel (g)."""
        return float(uncoordinated_fuel_g) + self.delta_g


def detections_from_events(events: pd.DataFrame) -> pd.DataFrame:
    """The detection rows of a run's event log: vehicle_id, junction_id, branch, time_s, speed_mps."""
    rows = events[events["kind"] == "detection"]
    out = pd.DataFrame(
        {
            "vehicle_id": rows["vehicle_id"].astype(str).to_numpy(),
            "junction_id": rows["junction_id"].astype(str).to_numpy(),
            "branch": rows["branch"].astype(str).to_numpy(),
            "time_s": rows["time_s"].astype(float).to_numpy(),
            "speed_mps": rows["value"].astype(float).to_numpy(),
        }
    )
    if "route_edges" in rows:
        out["route_edges"] = [tuple(r) for r in rows["route_edges"]]
    return out.drop_duplicates(["vehicle_id", "junction_id"], keep="first").reset_index(drop=True)


@dataclass(frozen=True)
class BoundSettings:
    """The pairing model the bound solves: speeds, maneuver limits and platoon rules.

    Args:
        v0_mps: the trucks' free speed V0, also assumed where a detection has no speed.
        v_cap_mps: the catch-up cap V̂f.
        v_min_mps: the lowest speed a vehicle may be slowed to.
        accel_mps2: acceleration of the maneuvers.
        decel_mps2: deceleration of the hard maneuvers (below SUMO's coasting cut).
        gentle_decel_mps2: deceleration of the gentle maneuvers (on the fuel polynomial).
        eta: fraction of its fuel a trailing platoon member saves.
        platoon_gap_s: arrival spacing of consecutive members at the junction.
        max_platoon_size: largest platoon, leader included.
        grid_step_s: time resolution of meeting times in the pairing.
        late_join_s: largest lag behind its slot at which a member may join by chasing (0: off).
        chase_beyond_platoon: let a late member chase past the end of the shared road.
    """

    v0_mps: float
    v_cap_mps: float
    v_min_mps: float
    accel_mps2: float
    decel_mps2: float
    gentle_decel_mps2: float
    eta: float
    platoon_gap_s: float
    max_platoon_size: int
    grid_step_s: float = 0.1
    late_join_s: float = 0.0
    chase_beyond_platoon: bool = False

    def __post_init__(self) -> None:
        shared = ("v0_mps", "v_cap_mps", "v_min_mps", "accel_mps2", "decel_mps2", "eta", "platoon_gap_s")
        for name in (*shared, "max_platoon_size"):
            bound = BOUNDS[name]
            check_range(
                name, getattr(self, name), bound.lo, bound.hi, lo_open=bound.lo_open, hi_open=bound.hi_open
            )
        decel = BOUNDS["decel_mps2"]
        check_range("gentle_decel_mps2", self.gentle_decel_mps2, decel.lo, decel.hi, lo_open=decel.lo_open)
        check_range("grid_step_s", self.grid_step_s, 0.01, 5.0)
        check_range("late_join_s", self.late_join_s, 0.0, 600.0)

    def maneuvers(self) -> tuple[ManeuverLimits, ManeuverLimits]:
        """The gentle and the hard maneuver limits."""
        gentle_decel = min(self.gentle_decel_mps2, self.decel_mps2)
        return (
            ManeuverLimits(self.v_min_mps, self.v_cap_mps, self.accel_mps2, gentle_decel, self.v0_mps),
            ManeuverLimits(self.v_min_mps, self.v_cap_mps, self.accel_mps2, self.decel_mps2, self.v0_mps),
        )

    def pairing(self, fuel_model: object, info: JunctionInfo) -> PairingSettings:
        """The pairing settings of one junction (the fields the bound shares with the pairing)."""
        shared = ("max_platoon_size", "eta", "v0_mps", "v_cap_mps", "grid_step_s", "late_join_s")
        return PairingSettings.for_junction(
            fuel_model,
            info.d2_m,
            info.downstream_m,
            gap_s=self.platoon_gap_s,
            chase_beyond_platoon=self.chase_beyond_platoon,
            **{name: getattr(self, name) for name in shared},
        )


def clairvoyant_bound(
    detections: pd.DataFrame,
    junctions: Sequence[JunctionInfo],
    fuel_model: object,
    settings: BoundSettings,
    tables: dict | None = None,
) -> BoundResult:
    """Optimal pairing in hindsight over ``detections`` (columns as :func:`detections_from_events`;
    ``speed_mps`` and ``route_edges`` optional: V0 and "shares all of D2" when absent).

    ``settings.late_join_s`` lets a trailing member join up to that long after its slot by chasing,
    priced as in the MPC's pairing (:func:`platoonopt.controllers.downstream.late_member_cost_g`),
    also past the end of the shared road with ``chase_beyond_platoon``. ``tables`` (a dict) keeps
    each vehicle's arrival tables for the next bound of the same detections (:func:`junction_vehicles`).
    """
    per_junction, members = [], []
    f1_total = f2_total = 0.0
    for info in junctions:
        rows = detections[detections["junction_id"] == info.junction_id].sort_values(["time_s", "vehicle_id"])
        vehicles = junction_vehicles(rows, info, fuel_model, settings, tables)
        f1, f2, platoons = solve_junction(vehicles, settings.pairing(fuel_model, info), settings)
        formed = sum(len(platoon.vehicle_ids) > 1 for platoon in platoons)
        per_junction.append((info.junction_id, len(vehicles), formed, f1, f2))
        f1_total += f1
        f2_total += f2
        for platoon in platoons:
            for k, vid in enumerate(platoon.vehicle_ids):
                members.append((info.junction_id, platoon.vehicle_ids[0], vid, k, platoon.arrival_s[k]))
    junction_df = pd.DataFrame(
        per_junction, columns=["junction_id", "vehicles", "platoons", "delta_f1_g", "delta_f2_g"]
    )
    platoon_df = pd.DataFrame(
        members, columns=["junction_id", "platoon_leader_id", "vehicle_id", "position", "arrival_s"]
    )
    return BoundResult(f1_total, f2_total, junction_df, platoon_df)


def junction_vehicles(
    rows: pd.DataFrame,
    info: JunctionInfo,
    fuel_model: object,
    settings: BoundSettings,
    tables: dict | None = None,
) -> list[tuple[float, PairingVehicle]]:
    """(detection time, pairing vehicle) of each detection at one junction, in detection order.

    A vehicle's arrival tables depend only on D1, its speed, the maneuver limits and the cost model:
    with ``tables`` (a dict the caller keeps, e.g. for both bounds of one seed) they are computed
    once per set of those and shared (their arrays read-only)."""
    gentle, hard = settings.maneuvers()
    vehicles = []
    for row in rows.itertuples(index=False):
        speed = float(getattr(row, "speed_mps", settings.v0_mps))
        speed = settings.v0_mps if not np.isfinite(speed) else min(max(speed, 0.0), settings.v_cap_mps)
        table = _vehicle_table(info.d1_m, speed, gentle, hard, fuel_model, tables)
        route = tuple(getattr(row, "route_edges", ()) or ())
        vehicles.append((float(row.time_s), PairingVehicle(str(row.vehicle_id), table, route)))
    return vehicles


def _vehicle_table(
    d1_m: float,
    speed_mps: float,
    gentle: ManeuverLimits,
    hard: ManeuverLimits,
    fuel_model: object,
    memo: dict | None = None,
) -> ArrivalTable:
    """The envelope of a vehicle's gentle and hard arrival tables, kept in ``memo`` when given (its
    arrays then read-only, as they are shared)."""
    key: tuple | None = (float(d1_m), float(speed_mps), gentle, hard, fuel_model)
    table = None
    if memo is not None:
        try:
            table = memo.get(key)
        except TypeError:  # a cost model that cannot be hashed: no memo
            key = None
    if table is None:
        table = envelope(
            arrival_table(d1_m, speed_mps, gentle, fuel_model),
            arrival_table(d1_m, speed_mps, hard, fuel_model),
        )
        if memo is not None and key is not None:
            for values in (table.duration_s, table.fuel_g, table.cruise_speed_mps):
                values.setflags(write=False)
            memo[key] = table
    return table


def solve_junction(
    vehicles: list[tuple[float, PairingVehicle]], pairing: PairingSettings, settings: BoundSettings
) -> tuple[float, float, list[PlannedPlatoon]]:
    """ΔF1, ΔF2 (g) and the planned platoons (single vehicles too) of one junction, cluster by cluster."""
    f1 = f2 = 0.0
    platoons: list[PlannedPlatoon] = []
    span_s = (settings.max_platoon_size - 1) * settings.platoon_gap_s + pairing.late_join_s
    for cluster in _clusters(vehicles, span_s):
        now = cluster[0][0]
        shifted = [
            dataclasses.replace(v, table=_shift(v.table, t - now), order_s=t) for t, v in cluster
        ]  # every table measured from the cluster's first detection
        result = solve_pairing(now, shifted, pairing)
        f1 += result.delta_f1_g
        f2 += result.delta_f2_g
        platoons += result.platoons
    return f1, f2, platoons


def _shift(table: ArrivalTable, offset_s: float) -> ArrivalTable:
    """The same table with durations counted from ``offset_s`` earlier."""
    return ArrivalTable(
        table.duration_s + offset_s,
        table.fuel_g,
        table.cruise_speed_mps,
        table.baseline_duration_s + offset_s,
        table.baseline_fuel_g,
    )


def _clusters(
    vehicles: list[tuple[float, PairingVehicle]], span_s: float
) -> list[list[tuple[float, PairingVehicle]]]:
    out: list[list[tuple[float, PairingVehicle]]] = []
    reach = -np.inf
    for t, v in vehicles:
        if not out or t + v.table.earliest_s > reach + span_s:
            out.append([])
        out[-1].append((t, v))
        reach = max(reach, t + v.table.latest_s)
    return out
