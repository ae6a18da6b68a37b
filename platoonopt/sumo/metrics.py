"""Turn a finished :class:`~platoonopt.sumo.loop.ClosedLoop` into result tables and a summary.

Per-vehicle trip facts that the loop does not read every step (distance driven, travel time) come
from SUMO's own tripinfo output of the run (``--tripinfo-output`` with unfinished trips written at the
end). Collisions, teleports and emergency braking (counted from SUMO's warnings, which SUMO issues
whenever a vehicle brakes harder than its ``decel`` to avoid a collision beyond the warning threshold,
``--emergencydecel.warning-threshold``) become event rows, and are counted in the summary both in
total and where they involve a commanded or platooned vehicle (:mod:`platoonopt.sumo.incidents`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from platoonopt.sumo.incidents import INCIDENT_KINDS
from platoonopt.sumo.ledger import COORDINATION, CRUISE, ZONE_NAMES
from platoonopt.sumo.loop import ClosedLoop

#: Summary key of each incident kind's count.
INCIDENT_COUNTS = {"collision": "collisions", "teleport": "teleports", "emergency_brake": "emergency_brakes"}


def read_tripinfo(path: Path) -> dict[str, tuple[float, float, float]]:
    """``id -> (duration_s, route_length_m, arrival_s)`` from a tripinfo file (arrival -1: unfinished)."""
    out: dict[str, tuple[float, float, float]] = {}
    if not path.exists():
        return out
    for _event, elem in ET.iterparse(path):
        if elem.tag == "tripinfo":
            out[elem.get("id", "")] = (
                float(elem.get("duration", "nan")),
                float(elem.get("routeLength", "nan")),
                float(elem.get("arrival", "-1")),
            )
            elem.clear()
    return out


def book_incidents(loop: ClosedLoop, log_file: Path) -> dict[str, int]:
    """Add the run's incidents (with the emergency brakes of SUMO's warning log ``log_file``) to its
    event log; returns the emergency brakes and, per incident kind, those involving control."""
    brakes = loop.incidents.read_warnings(log_file)
    rows = loop.incidents.rows(loop.events.rows)
    loop.events.rows.extend(row for row, _controlled in rows)
    counts = {"emergency_brakes": brakes}
    for kind in INCIDENT_KINDS:
        counts[f"{INCIDENT_COUNTS[kind]}_controlled"] = sum(1 for row, c in rows if c and row[1] == kind)
    return counts


def vehicles_frame(loop: ClosedLoop, trips: Mapping[str, tuple[float, float, float]]) -> pd.DataFrame:
    ledger = loop.ledger
    n = ledger.n_vehicles
    raw, eff = ledger.vehicle_fuel_g()
    ids = list(ledger.ids)
    cav_types = loop.cav_types
    members = loop.platoons.members_summary()
    platoon_id = [members[v].last_platoon_id if v in members else None for v in ids]
    role = [
        members[v].last_role.value if v in members and members[v].last_platoon_id is not None else None
        for v in ids
    ]
    platooned_m = [members[v].platooned_m if v in members else 0.0 for v in ids]
    depart = np.asarray(loop.depart_s, dtype=float)
    arrival = np.array([loop.arrival_s.get(i, math.nan) for i in range(n)], dtype=float)
    finished = ~np.isnan(arrival)
    end = loop.time_s
    travel = np.where(finished, arrival - depart, end - depart)
    distance = np.array([trips.get(v, (math.nan, math.nan, -1.0))[1] for v in ids], dtype=float)
    df = pd.DataFrame(
        {
            "vehicle_id": pd.array(ids, dtype="string"),
            "type_id": pd.array(loop.type_ids, dtype="string"),
            "is_cav": np.array([t in cav_types for t in loop.type_ids], dtype=bool),
            "depart_s": depart,
            "arrival_s": arrival,
            "finished": finished,
            "travel_time_s": travel,
            "distance_m": distance,
            "fuel_g": eff.sum(axis=1),
            "fuel_raw_g": raw.sum(axis=1),
        }
    )
    for k, zone in enumerate(ZONE_NAMES):
        df[f"fuel_{zone}_g"] = eff[:, k]
    for k, zone in enumerate(ZONE_NAMES):
        df[f"fuel_{zone}_raw_g"] = raw[:, k]
    df["platoon_id"] = pd.array(platoon_id, dtype="Int64")
    df["platoon_role"] = pd.array(role, dtype="string")
    df["platooned_m"] = np.asarray(platooned_m, dtype=float)
    if loop.electric:
        df["energy_wh"] = ledger.vehicle_energy_wh()
    return df


def platoons_frame(loop: ClosedLoop) -> pd.DataFrame:
    members = loop.platoons.members_summary()
    rows = []
    for p in loop.platoons.platoons:
        rows.append(
            {
                "platoon_id": p.platoon_id,
                "junction_id": p.junction_id,
                "leader_id": p.members[0] if p.members else None,
                "split_from": p.split_from,
                "created_s": p.created_s,
                "formed_s": p.formed_s,
                "ended_s": p.ended_s,
                "formed": p.formed_s is not None,
                "size": p.size,
                "max_members": p.max_members,
                # summed in id order: a set's order depends on the process's hash seed
                "platooned_m": float(
                    sum(members[v].platooned_m for v in sorted(p.ever_platooned) if v in members)
                ),
            }
        )
    df = pd.DataFrame(
        rows,
        columns=[
            "platoon_id",
            "junction_id",
            "leader_id",
            "split_from",
            "created_s",
            "formed_s",
            "ended_s",
            "formed",
            "size",
            "max_members",
            "platooned_m",
        ],
    )
    df["platoon_id"] = df["platoon_id"].astype("int64")
    df["split_from"] = df["split_from"].astype("Int64")
    for col in ("created_s", "formed_s", "ended_s", "platooned_m"):
        df[col] = df[col].astype(float)
    df["formed"] = df["formed"].astype(bool)
    df["size"] = df["size"].astype("int64")
    df["max_members"] = df["max_members"].astype("int64")
    for col in ("junction_id", "leader_id"):
        df[col] = df[col].astype("string")
    return df


def junctions_frame(loop: ClosedLoop, platoons: pd.DataFrame) -> pd.DataFrame:
    ledger = loop.ledger
    params = loop.params
    roots = platoons[platoons["split_from"].isna() & platoons["formed"]]
    rows = []
    for j, layout in enumerate(loop.junctions):
        jid = layout.junction_id
        rows.append(
            {
                "junction_id": jid,
                "threshold_s": params.threshold_for(jid),
                "d1_m": layout.d1_m,
                "d2_m": layout.d2_m,
                "detections_main": int(loop.detections_per_junction[j, 0]),
                "detections_ramp": int(loop.detections_per_junction[j, 1]),
                "passages": int(loop.passages_per_junction[j]),
                "platoons_formed": int((roots["junction_id"] == jid).sum()),
                "fuel_d1_g": float(ledger.junction_effective_g(COORDINATION)[j]),
                "fuel_d2_g": float(ledger.junction_effective_g(CRUISE)[j]),
                "fuel_d1_raw_g": float(ledger.junction_raw_g(COORDINATION)[j]),
                "fuel_d2_raw_g": float(ledger.junction_raw_g(CRUISE)[j]),
                "delta_f1_g": math.nan,  # filled in against a baseline run
                "delta_f2_g": math.nan,
            }
        )
    df = pd.DataFrame(rows)
    df["junction_id"] = df["junction_id"].astype("string")
    return df


def summary(
    loop: ClosedLoop,
    vehicles: pd.DataFrame,
    platoons: pd.DataFrame,
    incidents: Mapping[str, int],
    wall_time_s: float,
) -> dict[str, Any]:
    roots = platoons[platoons["split_from"].isna() & platoons["formed"]]
    formed = platoons[platoons["formed"]]
    cav = vehicles[vehicles["is_cav"]]
    done = vehicles[vehicles["finished"]]
    events = loop.events
    out = {
        "total_fuel_g": float(vehicles["fuel_g"].sum()),
        "total_fuel_raw_g": float(vehicles["fuel_raw_g"].sum()),
        "fuel_d1_g": float(vehicles["fuel_d1_g"].sum()),
        "fuel_d2_g": float(vehicles["fuel_d2_g"].sum()),
        "fuel_elsewhere_g": float(vehicles["fuel_elsewhere_g"].sum()),
        "cav_fuel_g": float(cav["fuel_g"].sum()),
        "delta_f1_g": None,
        "delta_f2_g": None,
        "delta_total_g": None,
        "platoons_formed": int(len(roots)),
        "platoon_size_mean": float(formed["size"].mean()) if len(formed) else 0.0,
        "platoon_size_max": int(formed["size"].max()) if len(formed) else 0,
        "platooned_km": float(vehicles["platooned_m"].sum() / 1000.0),
        "joins": events.count("join"),
        "cacc_switches": int(loop.platoons.cacc_switches),
        "speed_commands": events.count("speed_command"),
        "detections": int(loop.detections_per_junction.sum()),
        "mean_travel_time_s": float(done["travel_time_s"].mean()) if len(done) else None,
        "mean_cav_travel_time_s": float(done[done["is_cav"]]["travel_time_s"].mean())
        if done["is_cav"].any()
        else None,
        "collisions": int(loop.collisions),
        "teleports": int(loop.teleports),
        "emergency_brakes": int(incidents["emergency_brakes"]),
        **{k: int(v) for k, v in incidents.items() if k.endswith("_controlled")},
        "vehicles": int(len(vehicles)),
        "cavs": int(len(cav)),
        "finished_vehicles": int(len(done)),
        "sim_time_s": float(loop.time_s),
        "steps": int(loop.steps),
        "wall_time_s": float(wall_time_s),
        "controller_wall_s": float(loop.controller_wall_s),
    }
    # travel time of the controlled trucks (unfinished trips up to the end of the run), and what it
    # costs at the run's value of time: the cost a controller minimises is total_fuel_g + time_cost_g
    out["cav_travel_time_s"] = float(cav["travel_time_s"].sum())
    out["time_cost_g"] = float(loop.params.value_of_time_g_per_s * out["cav_travel_time_s"])
    out["total_cost_g"] = out["total_fuel_g"] + out["time_cost_g"]
    if loop.electric:  # battery energy beside fuel (which the electric trucks do not burn)
        out["total_energy_wh"] = float(vehicles["energy_wh"].sum())
        out["cav_energy_wh"] = float(cav["energy_wh"].sum())
        drafting = loop.platoons.drafting
        out["drafting_switches"] = int(drafting.switches) if drafting is not None else 0
    return out
