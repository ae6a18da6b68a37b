"""CPU time of the offline analysis ``platoonopt compare i210`` runs in its main process.

Three parts, each timed with ``time.process_time`` (best of ``--repeat`` rounds):

- ``thresholds``: :func:`platoonopt.scenario.thresholds.scenario_thresholds` of i210 (600 s of demand,
  the compare's drain) with ``by_size``: the closed-loop threshold and the thresholds by platoon
  position of every junction;
- ``poisson``: the five Poisson optima of the pair model as compare computes them
  (:func:`platoonopt.analysis.threshold.optimal_threshold`, ``complete``, the run parameters' D1
  and D2), at each junction's truck rate;
- ``interior``: closed-loop, by-size and Poisson optima of four junctions with interior optima
  (:data:`INTERIOR`), which i210's "always" thresholds leave unexercised;
- ``bounds``: the clairvoyant and the network bound of seed 0's i210 demand, on synthetic
  detections (every CAV of the route file detected at each junction it passes, 200 s apart from its
  departure, at V0 with a seeded jitter of 0.2 m/s).

``--check`` compares every result, as ``repr`` floats, with ``tests/data/analysis_speed_i210.json``
(exit code 1 on a difference); ``--record`` rewrites that file.

    python benchmarks/analysis_speed.py [--repeat N] [--check | --record]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

RECORDED = Path(__file__).resolve().parents[1] / "tests" / "data" / "analysis_speed_i210.json"


def scenario():
    """i210 with 600 s of demand and the compare's drain."""
    from platoonopt.params import DEFAULT_DRAIN_S
    from platoonopt.scenario.spec import load_scenario

    return load_scenario("i210", {"duration_s": 600, "drain_s": DEFAULT_DRAIN_S})


def thresholds_part(scen) -> dict[str, Any]:
    """Per junction: r*, its case and cost, and the thresholds by size with their cost."""
    from platoonopt.scenario.thresholds import scenario_thresholds

    closed = scenario_thresholds(scen, by_size=True)
    return {
        jid: {
            "optimal_threshold_s": j.optimal_threshold_s,
            "case": j.case,
            "expected_cost_g_per_truck": j.expected_cost_g_per_truck,
            "truck_rate_vph": j.truck_rate_vph,
            "thresholds_s_by_size": list(j.thresholds_s_by_size),
            "expected_cost_g_per_truck_by_size": j.expected_cost_g_per_truck_by_size,
        }
        for jid, j in closed.junctions.items()
    }


def poisson_part(scen, rates_vph: dict[str, float]) -> dict[str, Any]:
    """Per junction: the pair model's Poisson optimum at ``rates_vph[junction]`` (compare's call)."""
    from platoonopt.analysis.threshold import optimal_threshold
    from platoonopt.scenario.drafting import cost_model

    p = scen.params
    cost = cost_model(p)
    out, scans = {}, {}
    for jid, rate in rates_vph.items():
        args = (p.d1_m, p.d2_m, p.v0_mps, p.v_cap_mps, p.eta, "complete", p.accel_mps2, p.decel_mps2, rate)
        kw = {"gap_s": p.platoon_gap_s, "max_platoon_size": p.max_platoon_size, "scan_memo": scans}
        res = optimal_threshold(cost, *args, **kw)
        out[jid] = {
            "optimal_threshold_s": res.optimal_threshold_s,
            "expected_cost_g_per_vehicle": res.expected_cost_g_per_vehicle,
            "break_even_s": res.break_even_s,
        }
    return out


#: Junctions with interior optima (cars above their economical speed, a merge of two approaches,
#: a value of time, the electric truck): the search paths i210's "always" thresholds do not take.
INTERIOR = {
    "car": (
        "HBEFA3/PC_G_EU4",
        {"v0_mps": 25.0, "v_cap_mps": 33.0, "gap_s": 1.4, "max_platoon_size": 3, "r2_m": 30.0},
    ),
    "car_merge_vot": (
        "HBEFA3/PC_G_EU4",
        {"v0_mps": 25.0, "v_cap_mps": 29.0, "gap_s": 1.4, "cross_share": 0.43, "value_of_time_g_per_s": 0.5},
    ),
    "hdv_short": ("HBEFA3/HDV_D_EU6", {"d2_m": 300.0, "max_platoon_size": 4}),
    "electric": ("electric", {"d2_m": 300.0, "max_platoon_size": 4}),
}


def interior_part() -> dict[str, Any]:
    """Closed-loop threshold, thresholds by size and Poisson optimum of each :data:`INTERIOR` case."""
    from platoonopt.analysis.closed_loop import ClosedLoopJunction, closed_loop_threshold
    from platoonopt.analysis.size_thresholds import closed_loop_size_thresholds
    from platoonopt.analysis.threshold import optimal_threshold
    from platoonopt.fuel import FuelModel
    from platoonopt.params import RunParams
    from platoonopt.scenario.drafting import cost_model

    out = {}
    for name, (cls, kw) in INTERIOR.items():
        model = (
            cost_model(RunParams(powertrain="electric")) if cls == "electric" else FuelModel.from_sumo(cls)
        )
        j = ClosedLoopJunction(**{"d1_m": 1000.0, "d2_m": 1000.0, "arrival_rate_vph": 490.0, **kw})
        res = closed_loop_threshold(model, j)
        sized = closed_loop_size_thresholds(model, j, res.optimal_threshold_s)
        pair = optimal_threshold(
            model,
            j.d1_m,
            j.d2_m,
            j.v0_mps,
            j.v_cap_mps,
            j.eta,
            "complete",
            j.accel_mps2,
            j.decel_mps2,
            j.arrival_rate_vph,
            gap_s=j.gap_s,
            max_platoon_size=j.max_platoon_size,
        )
        out[name] = {
            "optimal_threshold_s": res.optimal_threshold_s,
            "case": res.case,
            "expected_cost_g_per_vehicle": res.expected_cost_g_per_vehicle,
            **{f"by_size_{k}": v for k, v in sized.as_dict().items()},
            "poisson_threshold_s": pair.optimal_threshold_s,
            "poisson_cost_g_per_vehicle": pair.expected_cost_g_per_vehicle,
            "break_even_s": pair.break_even_s,
            "delta_tc_at_zero_g": pair.delta_tc_at_zero_g,
        }
    return out


def bound_inputs(scen, folder: Path):
    """(detections, junctions, fuel model, settings) of seed 0's demand, as compare's bound frame."""
    import numpy as np
    import pandas as pd

    from platoonopt.experiments.tables import bound_settings, route_edges
    from platoonopt.fuel import FuelModel
    from platoonopt.scenario.spec import build_scenario
    from platoonopt.sumo.executor import control_context

    p = scen.params
    built = build_scenario(scen, folder / "seed-0", seed=0)
    ctx = control_context(built, p, 0)
    fuel = FuelModel.from_sumo(p.cav_emission_class)
    routes = route_edges(built.route_file)
    text = built.route_file.read_text()
    departs = {
        m[1]: float(m[2])
        for m in re.finditer(r'<vehicle id="([^"]+)" type="cav" [^>]*depart="([^"]+)"', text)
    }
    rng = np.random.default_rng(0)
    rows = []
    for vid, depart in departs.items():
        passed = [lay for lay in built.junctions if set(lay.approach_edges.values()) & set(routes[vid])]
        for n, lay in enumerate(passed):
            speed = p.v0_mps + 0.2 * float(rng.standard_normal())
            rows.append((vid, lay.junction_id, "main", depart + 200.0 * (n + 1), speed, routes[vid]))
    det = pd.DataFrame(
        rows, columns=["vehicle_id", "junction_id", "branch", "time_s", "speed_mps", "route_edges"]
    )
    settings = bound_settings(p, ctx, fuel)
    return det, ctx.junctions, fuel, settings


def bounds_part(inputs) -> dict[str, Any]:
    """ΔF1, ΔF2 and platoons of the clairvoyant and the network bound, in total and per junction."""
    from platoonopt.experiments.bound import clairvoyant_bound
    from platoonopt.experiments.network_bound import network_bound

    out: dict[str, Any] = {}
    tables: dict = {}  # both bounds price the same vehicles' arrival tables, as in compare
    for name, solve in (("clairvoyant", clairvoyant_bound), ("network", network_bound)):
        res = solve(*inputs, tables)
        out[name] = {
            "delta_f1_g": res.delta_f1_g,
            "delta_f2_g": res.delta_f2_g,
            "junctions": res.junctions.to_dict(orient="records"),
            "members": len(res.platoons),
        }
    return out


def timed(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """(least CPU seconds over ``repeat`` rounds, the last result)."""
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.process_time()
        result = fn()
        best = min(best, time.process_time() - start)
    return best, result


def run(repeat: int) -> tuple[dict[str, float], dict[str, Any]]:
    """CPU seconds and results of every part."""
    scen = scenario()
    seconds, results = {}, {}
    seconds["thresholds"], results["thresholds"] = timed(lambda: thresholds_part(scen), repeat)
    rates = {jid: j["truck_rate_vph"] for jid, j in results["thresholds"].items()}
    seconds["poisson"], results["poisson"] = timed(lambda: poisson_part(scen, rates), repeat)
    seconds["interior"], results["interior"] = timed(interior_part, repeat)
    with tempfile.TemporaryDirectory(prefix="platoonopt-analysis-speed-") as tmp:
        inputs = bound_inputs(scen, Path(tmp))
        seconds["bounds"], results["bounds"] = timed(lambda: bounds_part(inputs), repeat)
    return seconds, results


def as_recorded(results: dict[str, Any]) -> dict[str, Any]:
    """``results`` with every float as its ``repr`` string (JSON round trip without rounding doubt)."""
    if isinstance(results, dict):
        return {str(k): as_recorded(v) for k, v in results.items()}
    if isinstance(results, list | tuple):
        return [as_recorded(v) for v in results]
    if isinstance(results, float):
        return repr(results)
    if hasattr(results, "item"):  # numpy scalars
        return as_recorded(results.item())
    return results


def differences(got: Any, want: Any, where: str = "") -> list[str]:
    """Where ``got`` and ``want`` (both :func:`as_recorded`) differ."""
    if isinstance(want, dict) and isinstance(got, dict):
        keys = sorted(set(want) | set(got))
        return [d for k in keys for d in differences(got.get(k), want.get(k), f"{where}.{k}")]
    if isinstance(want, list) and isinstance(got, list) and len(want) == len(got):
        return [
            d
            for i, (g, w) in enumerate(zip(got, want, strict=True))
            for d in differences(g, w, f"{where}[{i}]")
        ]
    return [] if got == want else [f"{where}: {got!r} != {want!r}"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeat", type=int, default=1)
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help=f"compare the results with {RECORDED.name}")
    mode.add_argument("--record", action="store_true", help=f"rewrite {RECORDED.name}")
    args = parser.parse_args(argv)
    seconds, results = run(args.repeat)
    print(f"{'part':<12}{'cpu_s':>10}")
    for part, s in seconds.items():
        print(f"{part:<12}{s:>10.3f}")
    print(f"{'total':<12}{sum(seconds.values()):>10.3f}")
    got = as_recorded(results)
    if args.record:
        RECORDED.write_text(json.dumps(got, indent=1) + "\n")
        print(f"recorded {RECORDED}")
    if args.check:
        diff = differences(got, json.loads(RECORDED.read_text()))
        print("identical to the recorded results" if not diff else "\n".join(["DIFFERENT:", *diff]))
        return 1 if diff else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
