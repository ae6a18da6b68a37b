"""Where a policy's fuel saving comes from: the η credit, shorter trips, and the maneuvers.

    platoonopt compare single-junction --seeds 3 --set d2_m=1000 --out cmp/
    python examples/fuel_split.py cmp/

For every policy of a comparison, the saving against ``none`` on the same seed (the same trips) of
the CAV trucks is split into the η credit the ledger gave platooned followers, the idle term
c0 × (travel time saved) of the trucks' HBEFA3 polynomial (fuel they did not burn because their
trips were shorter), and the rest (mostly the kinetic energy of the maneuvers). Means over seeds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from platoonopt.fuel import FuelModel
from platoonopt.results import RunResult


def policy_label(result: RunResult) -> str:
    if result.controller == "threshold":
        return f"threshold r = {float(result.params['threshold_s']):g} s"
    return result.controller


def fuel_split(out: Path) -> pd.DataFrame:
    """One row per policy: saving, η credit, c0 × time saved, rest (g) and platooned km."""
    runs = [RunResult.load(d) for d in sorted((out / "sweep" / "runs").iterdir()) if d.is_dir()]
    none = {r.seed: r.vehicles.set_index("vehicle_id") for r in runs if r.controller == "none"}
    rows = []
    for r in runs:
        if r.controller == "none" or r.seed not in none:
            continue
        c0_g_s = FuelModel.from_sumo(str(r.params["cav_emission_class"])).c0 / 3600.0
        v = r.vehicles.set_index("vehicle_id")
        v = v[v["is_cav"]]
        n = none[r.seed].reindex(v.index)
        saving = -(v["fuel_g"] - n["fuel_g"]).sum()
        credit = (v["fuel_raw_g"] - v["fuel_g"]).sum()
        time = -c0_g_s * (v["travel_time_s"] - n["travel_time_s"]).sum()
        rows.append(
            {
                "policy": policy_label(r),
                "saving_g": saving,
                "eta_credit_g": credit,
                "c0_time_g": time,
                "rest_g": saving - credit - time,
                "platooned_km": v["platooned_m"].sum() / 1000.0,
            }
        )
    return pd.DataFrame(rows).groupby("policy").mean().round(1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the --out folder of `platoonopt compare`")
    print(fuel_split(parser.parse_args().out).to_string())


if __name__ == "__main__":
    main()
