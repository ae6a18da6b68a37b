"""The analytic trade-off of the paper's threshold rule for one truck class.

Prints ΔF1, ΔF2 and ΔTC over a headway grid and the optimal threshold, in both variants of ΔF1
(the paper's printed form and the complete integral of the profile the executor drives).

    python examples/threshold_tradeoff.py
"""

from __future__ import annotations

import numpy as np

from platoonopt import FuelModel
from platoonopt.analysis import delta_f1_g, delta_tc_g, max_headway_s, optimal_threshold


def main() -> None:
    fuel = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
    d1_m, d2_m, v0_mps, v_cap_mps, eta = 1000.0, 1000.0, 13.4112, 17.8816, 0.1
    h_s = np.linspace(0.0, max_headway_s(d1_m, v0_mps, v_cap_mps), 7)
    for variant in ("paper", "complete"):
        f1 = delta_f1_g(h_s, fuel, d1_m, v0_mps, v_cap_mps, variant=variant)
        tc = delta_tc_g(h_s, fuel, d1_m, d2_m, v0_mps, v_cap_mps, eta, variant=variant)
        print(f"variant={variant}")
        for h, x, t in zip(h_s, f1, tc, strict=True):
            # ΔF2 is counted only where the follower meets its leader (a platoon forms).
            print(f"  h={h:6.2f} s  ΔF1={x:8.3f} g  ΔF2={t - x:8.3f} g  ΔTC={t:8.3f} g")
        r = optimal_threshold(fuel, d1_m, d2_m, v0_mps, v_cap_mps, eta, variant=variant)
        print(f"  optimal threshold r* = {r.optimal_threshold_s:.2f} s ({r.case}), h_max = {r.h_max_s:.2f} s")


if __name__ == "__main__":
    main()
