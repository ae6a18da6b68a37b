"""The pairing's priced rows against their definitions, to the bit: the envelope of maneuver families
and build_grid's member, lead and late rows (computed on window slices and all at once)."""

from __future__ import annotations

import numpy as np

from platoonopt.controllers.arrivals import ArrivalTabulator, family_tables
from platoonopt.controllers.downstream import late_member_cost_g, shared_after_junction_m
from platoonopt.controllers.maneuver import ArrivalTable, ManeuverLimits, envelope
from platoonopt.controllers.pairing import PairingSettings, PairingVehicle, build_grid
from platoonopt.fuel import FuelModel

V0, V_CAP, V_MIN = 13.4112, 17.8816, 8.9408
FUEL = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
DOWNSTREAM = {"m0": 0.0, "m1": 300.0, "m2": 2000.0}
ROUTES = [("a", "m0", "m1", "m2"), ("a", "m0", "off1"), ("b", "m0", "m1", "off2"), ("off0",)]


def _zone_tables(n: int, seed: int) -> list[ArrivalTable]:
    tabs = [ArrivalTabulator(ManeuverLimits(V_MIN, V_CAP, 0.45, d, V0), FUEL) for d in (0.06, 0.9)]
    rng = np.random.default_rng(seed)
    dists = list(rng.uniform(0, 1000, n))
    speeds = list(rng.uniform(5, V_CAP, n))
    families = family_tables(tabs, dists, speeds)
    return [envelope(*(f[i] for f in families)) for i in range(n)]


def _reference_envelope(*tables: ArrivalTable) -> ArrivalTable:
    durations = np.unique(np.concatenate([t.duration_s for t in tables]))
    fuel = speed = None
    for t in tables:
        f = t.delta_fuel_g(durations) + t.baseline_fuel_g
        v = np.interp(durations, t.duration_s, t.cruise_speed_mps)
        if fuel is None:
            fuel, speed = f, np.where(np.isfinite(f), v, 0.0)
            continue
        better = f < fuel
        fuel, speed = np.where(better, f, fuel), np.where(better, v, speed)
    keep = np.isfinite(fuel)
    return ArrivalTable(
        durations[keep], fuel[keep], speed[keep], tables[0].baseline_duration_s, tables[0].baseline_fuel_g
    )


def test_envelope_is_its_definition_to_the_bit() -> None:
    tabs = [ArrivalTabulator(ManeuverLimits(V_MIN, V_CAP, 0.45, d, V0), FUEL) for d in (0.06, 0.9)]
    rng = np.random.default_rng(11)
    dists, speeds = list(rng.uniform(0, 1000, 30)) + [2.0], list(rng.uniform(0, V_CAP, 30)) + [V0]
    families = family_tables(tabs, dists, speeds)
    for i in range(len(dists)):
        got, ref = envelope(*(f[i] for f in families)), _reference_envelope(*(f[i] for f in families))
        for name in ("duration_s", "fuel_g", "cruise_speed_mps"):
            assert getattr(got, name).tobytes() == getattr(ref, name).tobytes()


def test_grid_rows_are_their_definition_to_the_bit() -> None:
    s = PairingSettings(
        gap_s=1.0,
        max_platoon_size=10,
        eta=0.1,
        theta_g_per_m=FUEL.theta_g_per_m(V0),
        d2_m=1000.0,
        downstream_m=DOWNSTREAM,
        late_join_s=30.0,
        v0_mps=V0,
        v_cap_mps=V_CAP,
        chase_gain_g_per_m=0.01,
    )
    now = 100.0
    tables = _zone_tables(12, 5)
    vehicles = [PairingVehicle(f"v{i}", t, ROUTES[i % len(ROUTES)]) for i, t in enumerate(tables)]
    grid = build_grid(now, vehicles, s)
    step, rel = s.step_s, grid.times_s - now
    by_id = {v.vehicle_id: v for v in vehicles}
    ordered = [by_id[vid] for vid in grid.vehicle_ids]
    for i, v in enumerate(ordered):
        member = v.table.delta_fuel_g(rel, tol_s=step / 2)
        lead = np.where(rel >= v.table.baseline_duration_s - step / 2, member, np.inf)
        assert grid.lead[i].tobytes() == lead.tobytes()
        if i == 0:
            assert grid.member[i].tobytes() == member.tobytes()
            continue
        shared = shared_after_junction_m(ordered[i - 1].route_edges, v.route_edges, s)
        if shared <= 0:
            assert np.isinf(grid.member[i]).all()
            continue
        f1 = float(v.table.delta_fuel_g(v.table.earliest_s))
        late = late_member_cost_g(grid.earliest_s[i] - grid.times_s, f1, shared, s)
        late[grid.times_s >= grid.earliest_s[i] - step / 2] = np.inf
        assert grid.member[i].tobytes() == np.minimum(member, late).tobytes()
    assert np.isfinite(grid.member[1:]).any()
