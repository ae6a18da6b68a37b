"""The tables of a policy comparison, from a finished sweep: runs per policy, summary, clairvoyant bound.

Used by :func:`platoonopt.compare`. ``runs_frame`` labels each sweep row with its policy and
adds ΔF1/ΔF2 against the ``none`` run of the same seed (the uncoordinated twin: same files, same
seed); ``summary_frame`` averages over seeds; ``bound_frame`` computes the clairvoyant bound of each
seed from its ``none`` run's detections; ``completed_fuel_g`` gives each run's fuel over the trips
completed in every run of its seed.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from platoonopt.files import temporary_folder

POLICY_NONE = "none"
POLICY_BEST = "threshold_best"
POLICY_RSTAR = "threshold_r*"
POLICY_MPC = "mpc"
#: The size-aware threshold rule at each junction's closed-loop thresholds by platoon position.
POLICY_SIZE = "threshold_size"
#: The network-level MPC (``mpc-network``).
POLICY_NETWORK = "mpc_network"

#: Run-summary metrics carried into the per-run table.
METRICS: tuple[str, ...] = (
    "total_fuel_g",
    "completed_fuel_g",
    "fuel_d1_g",
    "fuel_d2_g",
    "fuel_elsewhere_g",
    "platoons_formed",
    "platoon_size_mean",
    "platooned_km",
    "speed_commands",
    "cacc_switches",
    "mean_travel_time_s",
    "mean_cav_travel_time_s",
    "cav_travel_time_s",
    "time_cost_g",
    "total_cost_g",
    "vehicles",
    "finished_vehicles",
    "collisions",
    "teleports",
    "emergency_brakes",
    "wall_time_s",
    "controller_wall_s",
)
#: Battery energy of the electric powertrain (in the run summary only then).
ENERGY = "total_energy_wh"
#: Controller statistics (``stats()``, put in the run summary by the sweep worker), renamed.
STATS: Mapping[str, str] = {
    "controller_latency_ms_median": "latency_ms_median",
    "controller_latency_ms_p99": "latency_ms_p99",
    "controller_failures": "qp_failures",
    "controller_pairing_failures": "pairing_failures",
    "controller_fallbacks": "fallbacks",
}
#: Per-run columns averaged over seeds in the summary.
MEANS: tuple[str, ...] = (
    "delta_f1_g",
    "delta_f2_g",
    "fuel_d1_g",
    "fuel_d2_g",
    "platoons_formed",
    "platooned_km",
    "mean_travel_time_s",
    "cav_travel_time_s",
    "time_cost_g",
    "total_cost_g",
    "finished_vehicles",
    "collisions",
    "teleports",
    "emergency_brakes",
    "wall_time_s",
)


def threshold_policy(threshold_s: float) -> str:
    """Name of the threshold rule at grid point ``threshold_s``: ``threshold_10``, ``threshold_2.5``."""
    return f"threshold_{threshold_s:g}"


def runs_frame(
    table: pd.DataFrame, grid_s: tuple[float, ...], r_star_s: float, seeds: tuple[int, ...]
) -> pd.DataFrame:
    """One row per policy and seed from the sweep table (which has ``completed_fuel_g`` added).

    A threshold run that is both a grid point and r* appears under both names.
    """
    thr = table[table["controller"] == "threshold"]
    at = thr["threshold_s"].astype(float).to_numpy()
    labelled = [(POLICY_NONE, table[table["controller"] == "none"])]
    labelled += [(threshold_policy(r), thr[np.isclose(at, r, rtol=0, atol=1e-12)]) for r in grid_s]
    labelled.append((POLICY_RSTAR, thr[np.isclose(at, r_star_s, rtol=0, atol=1e-12)]))
    sized = table[table["controller"] == "threshold-size"]
    if len(sized):
        labelled.append((POLICY_SIZE, sized))
    labelled.append((POLICY_MPC, table[table["controller"] == "mpc"]))
    network = table[table["controller"] == "mpc-network"]
    if len(network):
        labelled.append((POLICY_NETWORK, network))
    none = labelled[0][1].set_index("seed")
    rows = []
    for policy, part in labelled:
        part = part.drop_duplicates("seed").set_index("seed")
        for seed in seeds:
            row, base = part.loc[seed], none.loc[seed]
            is_thr = row["controller"] == "threshold"
            rec: dict[str, Any] = {
                "policy": policy,
                "controller": row["controller"],
                "threshold_s": float(row["threshold_s"]) if is_thr else math.nan,
                "seed": int(seed),
                "run_id": row["run_id"],
            }
            rec.update({k: _num(row.get(k)) for k in METRICS})
            for key, col in (
                ("delta_f1_g", "fuel_d1_g"),
                ("delta_f2_g", "fuel_d2_g"),
                ("delta_total_g", "total_fuel_g"),
            ):
                rec[key] = _num(row.get(col)) - _num(base.get(col))
            rec["saving_vs_none_pct"] = _saving_pct(_num(base.get("total_fuel_g")), rec["total_fuel_g"])
            rec["cost_saving_vs_none_pct"] = _saving_pct(_num(base.get("total_cost_g")), rec["total_cost_g"])
            done = _num(base.get("completed_fuel_g"))
            rec["completed_saving_vs_none_pct"] = _saving_pct(done, rec["completed_fuel_g"])
            rec.update({short: _num(row.get(key)) for key, short in STATS.items()})
            if ENERGY in table.columns:  # electric trucks: SUMO's battery energy beside fuel
                rec[ENERGY] = _num(row.get(ENERGY))
                rec["energy_saving_vs_none_pct"] = _saving_pct(_num(base.get(ENERGY)), rec[ENERGY])
            rows.append(rec)
    df = pd.DataFrame(rows)
    for col in ("policy", "controller", "run_id"):
        df[col] = df[col].astype("string")
    return df


def summary_frame(
    runs: pd.DataFrame, best_s: float, bound_g: float, network_bound_g: float = math.nan
) -> pd.DataFrame:
    """One row per policy (seed means), ``threshold_best`` inserted after the grid; ``above_bound_g``
    and ``above_network_bound_g`` are its fuel above the clairvoyant and the network bound."""
    groups = runs.groupby("policy", sort=False)
    none_g = float(groups.get_group(POLICY_NONE)["total_fuel_g"].mean())
    none_done_g = float(groups.get_group(POLICY_NONE)["completed_fuel_g"].mean())
    rows = [_summary_row(str(name), part, none_g, none_done_g, bound_g) for name, part in groups]
    best = _summary_row(POLICY_BEST, groups.get_group(threshold_policy(best_s)), none_g, none_done_g, bound_g)
    if ENERGY in runs.columns:  # electric trucks: battery energy beside fuel
        none_wh = float(groups.get_group(POLICY_NONE)[ENERGY].mean())
        best_part = groups.get_group(threshold_policy(best_s))
        for row, part in zip(rows, [*(p for _, p in groups)], strict=True):
            _add_energy(row, part, none_wh)
        _add_energy(best, best_part, none_wh)
    rows.insert([r["policy"] for r in rows].index(POLICY_RSTAR), best)
    none_cost_g = float(groups.get_group(POLICY_NONE)["total_cost_g"].mean())
    for row in rows:  # fuel + value of time, on seed means as the fuel saving
        row["cost_saving_vs_none_pct"] = _saving_pct(none_cost_g, row["total_cost_g"])
        row["above_network_bound_g"] = row["total_fuel_g"] - network_bound_g
    df = pd.DataFrame(rows)
    df["policy"] = df["policy"].astype("string")
    return df


def _summary_row(policy: str, part: pd.DataFrame, none_g: float, none_done_g: float, bound_g: float) -> dict:
    fuel = float(part["total_fuel_g"].mean())
    done = float(part["completed_fuel_g"].mean())
    row: dict[str, Any] = {
        "policy": policy,
        "threshold_s": float(part["threshold_s"].iloc[0]),
        "seeds": int(len(part)),
        "total_fuel_g": fuel,
        "total_fuel_std_g": float(part["total_fuel_g"].std(ddof=1)) if len(part) > 1 else math.nan,
        "saving_vs_none_pct": _saving_pct(none_g, fuel),
        "above_bound_g": fuel - bound_g,
        "completed_fuel_g": done,
        "completed_saving_vs_none_pct": _saving_pct(none_done_g, done),
    }
    row.update({key: float(part[key].mean()) for key in MEANS})
    lat, p99 = part["latency_ms_median"].dropna(), part["latency_ms_p99"].dropna()
    row["latency_ms_median"] = float(lat.median()) if len(lat) else math.nan
    row["latency_ms_p99"] = float(p99.max()) if len(p99) else math.nan
    failures = part[["qp_failures", "pairing_failures"]].dropna(how="all")
    row["solver_failures"] = float(failures.sum().sum()) if len(failures) else math.nan
    fallbacks = part["fallbacks"].dropna()
    row["fallbacks"] = float(fallbacks.sum()) if len(fallbacks) else math.nan
    return row


def _add_energy(row: dict, part: pd.DataFrame, none_wh: float) -> None:
    row[ENERGY] = float(part[ENERGY].mean())
    row["energy_saving_vs_none_pct"] = _saving_pct(none_wh, row[ENERGY])


def completed_fuel_g(table: pd.DataFrame, folder: Path) -> dict[str, float]:
    """run id -> fuel (g) of the vehicles that completed their trips in every run of the same seed.

    Total fuel over a fixed window also counts vehicles still on the road at its end; a policy that
    speeds vehicles up has carried those further (and paid for their catch-up, not yet received
    their platooning credit). The same set of completed trips for every policy removes that bias.
    """
    out: dict[str, float] = {}
    for _seed, part in table.groupby("seed"):
        frames = {
            rid: _table(folder, rid, "vehicles", ["vehicle_id", "finished", "fuel_g"]).set_index("vehicle_id")
            for rid in part["run_id"]
        }
        common = set.intersection(*(set(f.index[f["finished"].astype(bool)]) for f in frames.values()))
        for rid, f in frames.items():
            out[str(rid)] = float(f.loc[f.index.isin(common), "fuel_g"].sum())
    return out


def bound_settings(p: Any, ctx: Any, fuel_model: Any) -> Any:
    """The :class:`~.bound.BoundSettings` of a run with parameters ``p`` and control context ``ctx``:
    the run's limits, the gentle deceleration the MPC plans with, and late joins priced as the
    MPC's defaults price them."""
    from platoonopt.controllers.mpc import MpcController, planning_decel_mps2
    from platoonopt.experiments.bound import BoundSettings

    v_min = min(p.v_min_mps, p.v0_mps)
    mpc = MpcController()
    return BoundSettings(
        v0_mps=p.v0_mps,
        v_cap_mps=p.v_cap_mps,
        v_min_mps=v_min,
        accel_mps2=p.accel_mps2,
        decel_mps2=p.decel_mps2,
        gentle_decel_mps2=planning_decel_mps2(fuel_model, ctx, v_min),
        eta=p.eta,
        platoon_gap_s=p.platoon_gap_s,
        max_platoon_size=p.max_platoon_size,
        late_join_s=mpc.late_join_s,
        chase_beyond_platoon=mpc.chase_beyond_platoon,
    )


def bound_frame(
    scenario: Any, folder: Path, none_rows: pd.DataFrame, fuel_model: Any, seeds: tuple[int, ...]
) -> tuple[pd.DataFrame, dict[str, int]]:
    """The clairvoyant bounds per seed, and the detections per junction summed over seeds.

    Each seed's bound pairs the detections of its ``none`` run (indexed by seed in ``none_rows``)
    in hindsight (:func:`~.bound.clairvoyant_bound`), with the routes of that seed's demand
    and the gentle deceleration the MPC plans with; fuel bound = F_none + min(ΔF1 + ΔF2). The
    ``network_`` columns are the network bound of the same detections
    (:func:`~.network_bound.network_bound`: platoons valued across the cascade).
    """
    from platoonopt.experiments.bound import clairvoyant_bound, detections_from_events
    from platoonopt.experiments.network_bound import network_bound
    from platoonopt.scenario.spec import build_scenario
    from platoonopt.sumo.executor import control_context

    p = scenario.params
    rows = []
    counts = dict.fromkeys(scenario.junction_ids, 0)
    with temporary_folder(prefix="platoonopt-compare-build-") as tmp:
        for seed in seeds:
            built = build_scenario(scenario, tmp / f"seed-{seed}", seed=seed)
            ctx = control_context(built, p, seed)
            det = detections_from_events(_table(folder, none_rows.loc[seed, "run_id"], "events"))
            for jid, n in det["junction_id"].value_counts().items():
                counts[str(jid)] = counts.get(str(jid), 0) + int(n)
            routes = route_edges(built.route_file)
            det["route_edges"] = [routes.get(v, ()) for v in det["vehicle_id"]]
            settings = bound_settings(p, ctx, fuel_model)
            none_g = float(none_rows.loc[seed, "total_fuel_g"])
            row: list[Any] = [seed, none_g]
            shared: dict = {}  # both bounds price the same vehicles' arrival tables
            for solve in (clairvoyant_bound, network_bound):
                res = solve(det, ctx.junctions, fuel_model, settings, shared)
                platoons = int(res.junctions["platoons"].sum()) if len(res.junctions) else 0
                row += [res.delta_f1_g, res.delta_f2_g, res.fuel_bound_g(none_g), platoons]
            rows.append(tuple(row))
    cols = ["seed", "none_fuel_g", "delta_f1_g", "delta_f2_g", "fuel_bound_g", "platoons"]
    cols += [f"network_{c}" for c in cols[2:]]
    return pd.DataFrame(rows, columns=cols), counts


def route_edges(route_file: Path) -> dict[str, tuple[str, ...]]:
    """vehicle id -> route edges in a SUMO route file (named ``<route>`` references or nested ones)."""
    named: dict[str, tuple[str, ...]] = {}
    out: dict[str, tuple[str, ...]] = {}
    for elem in ET.parse(route_file).getroot():
        if elem.tag == "route" and elem.get("id"):
            named[elem.get("id", "")] = tuple(elem.get("edges", "").split())
        elif elem.tag in ("vehicle", "trip"):
            inner = elem.find("route")
            if inner is not None:
                out[elem.get("id", "")] = tuple(inner.get("edges", "").split())
            else:
                out[elem.get("id", "")] = named.get(elem.get("route", ""), ())
    return out


def _table(folder: Path, run_id: str, name: str, columns: list[str] | None = None) -> pd.DataFrame:
    """One table of a run saved in a sweep folder (``RunResult.save`` layout)."""
    return pd.read_parquet(folder / "runs" / str(run_id) / f"{name}.parquet", columns=columns)


def _saving_pct(reference_g: float, fuel_g: float) -> float:
    return 100.0 * (reference_g - fuel_g) / reference_g if reference_g else math.nan


def _num(value: Any) -> float:
    if value is None or value is pd.NA:
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan
