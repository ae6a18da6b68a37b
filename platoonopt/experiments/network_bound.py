"""The network clairvoyant bound: hindsight pairing across the cascade of junctions.

The per-junction bound (:mod:`platoonopt.experiments.bound`) pairs each junction's detections in
hindsight and credits a trailing member η·θ·min(shared, D2): every junction on its own, as if its
platoons ended D2 after it. The network bound values platoons as ``mpc-network`` does
(:mod:`platoonopt.controllers.mpc_network`): a member is credited over the road it shares with its
predecessor from the junction on, up to the cascade horizon
(:func:`~platoonopt.controllers.cascade.cascade_horizon_m`), and no metre twice:

- junctions are solved in corridor order (upstream first), each exactly
  (:func:`~platoonopt.controllers.pairing.solve_pairing`, cluster by cluster as the per-junction
  bound);
- a member paired at junction k behind a predecessor it shares s metres with is credited up to the
  corridor position pos(k) + s; at every later junction its following counts only beyond that
  position (``PairingVehicle.credited_m``), so a platoon that stays together through k+1, k+2 is
  credited once, and a member re-paired downstream earns only the road its first platoon did not
  cover.

What it is: the hindsight optimum of the network pairing model junction by junction, on the
uncoordinated run's detections (each junction's arrival times as in the ``none`` run, routes from
the demand). What it is not: a proven lower bound on the fuel of every network policy -- the
junctions are optimised in sequence, not jointly, and a vehicle's arrival at junction k+1 is taken
from the uncoordinated run, not shifted by its catch-up at k. It is the reference the network
controller is measured against, as the per-junction bound is the per-junction MPC's.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import pandas as pd

from platoonopt.controllers.base import JunctionInfo
from platoonopt.controllers.cascade import cascade_horizons_m, corridor_positions_m
from platoonopt.controllers.downstream import shared_after_junction_m
from platoonopt.controllers.mpc_network import network_settings
from platoonopt.experiments.bound import BoundResult, BoundSettings, junction_vehicles, solve_junction


def network_bound(
    detections: pd.DataFrame,
    junctions: Sequence[JunctionInfo],
    fuel_model: object,
    settings: BoundSettings,
    tables: dict | None = None,
) -> BoundResult:
    """Hindsight pairing over ``detections`` (as :func:`~.bound.clairvoyant_bound`, ``tables`` too)
    with platoons valued across the cascade and every platooned metre credited once."""
    positions = corridor_positions_m(junctions)
    horizons = cascade_horizons_m(junctions)
    credited: dict[str, float] = {}  # vehicle -> corridor position (m) its platooning is credited up to
    per_junction, members = [], []
    f1_total = f2_total = 0.0
    for info in sorted(junctions, key=lambda j: (positions[j.junction_id], j.junction_id)):
        jid, pos_m = info.junction_id, positions[info.junction_id]
        rows = detections[detections["junction_id"] == jid].sort_values(["time_s", "vehicle_id"])
        pairing = network_settings(settings.pairing(fuel_model, info), horizons[jid])
        vehicles = [
            (t, dataclasses.replace(v, credited_m=max(credited.get(v.vehicle_id, pos_m) - pos_m, 0.0)))
            for t, v in junction_vehicles(rows, info, fuel_model, settings, tables)
        ]
        routes = {v.vehicle_id: v.route_edges for _, v in vehicles}
        f1, f2, platoons = solve_junction(vehicles, pairing, settings)
        for platoon in platoons:
            for k, vid in enumerate(platoon.vehicle_ids):
                members.append((jid, platoon.vehicle_ids[0], vid, k, platoon.arrival_s[k]))
                if k > 0:
                    pred = platoon.vehicle_ids[k - 1]
                    shared_m = shared_after_junction_m(routes[pred], routes[vid], pairing)
                    credited[vid] = max(credited.get(vid, pos_m), pos_m + shared_m)
        formed = sum(len(platoon.vehicle_ids) > 1 for platoon in platoons)
        per_junction.append((jid, len(vehicles), formed, f1, f2))
        f1_total += f1
        f2_total += f2
    junction_df = pd.DataFrame(
        per_junction, columns=["junction_id", "vehicles", "platoons", "delta_f1_g", "delta_f2_g"]
    )
    platoon_df = pd.DataFrame(
        members, columns=["junction_id", "platoon_leader_id", "vehicle_id", "position", "arrival_s"]
    )
    return BoundResult(f1_total, f2_total, junction_df, platoon_df)
