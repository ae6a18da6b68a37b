"""Each figure's findings on synthetic results tables whose answer is known, both ways."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd
import pytest

from platoonopt.experiments.findings import fig3, fig3_analytic, fig4a, fig4b
from platoonopt.experiments.findings_mixed import J3, J4, fig5, fig6
from platoonopt.scenario.spec import load_scenario

SEED_NOISE_G = (0.0, 7.0, -5.0)


def results(
    grid: Mapping[str, Sequence[float]],
    columns: Callable[[dict[str, float], int], dict[str, float]],
    seeds: int = 3,
    controller: str = "threshold",
) -> pd.DataFrame:
    """One successful run per grid point and seed; ``columns(point, seed)`` gives its metrics."""
    rows = []
    for values in itertools.product(*grid.values()):
        point = dict(zip(grid, (float(v) for v in values), strict=True))
        for seed in range(seeds):
            head = {"run_id": f"{point}-{seed}", "scenario": "s", "controller": controller, **point}
            rows.append({**head, "seed": seed, "status": "ok", "error": None, **columns(point, seed)})
    return pd.DataFrame(rows)


def by_claim(findings, start: str):
    matches = [f for f in findings if f.claim.startswith(start)]
    assert len(matches) == 1, [f.claim for f in findings]
    return matches[0]


# --- Fig. 3 ---------------------------------------------------------------------------------------

D2S_M = (500, 1000, 3000, 5000)
THRESHOLDS_S = (0, 5, 10, 15, 20, 25)


def fig3_table(
    slope_g_per_s: Callable[[float], float], d2s_m=D2S_M, thresholds_s=THRESHOLDS_S
) -> pd.DataFrame:
    def columns(p, seed):
        fuel = 10_000 * p["d2_m"] / 500 + slope_g_per_s(p["d2_m"]) * p["threshold_s"] + SEED_NOISE_G[seed]
        return {"total_fuel_g": fuel, "vehicles": 60.0}

    return results({"d2_m": d2s_m, "threshold_s": thresholds_s}, columns)


def test_fig3_trends_reproduce_when_the_data_goes_the_papers_way_and_fail_otherwise():
    papers = fig3_table(lambda d2: 4.0 if d2 < 1000 else -4.0)
    assert by_claim(fig3(papers), "D2 = 500 m").verdict == "yes"
    assert by_claim(fig3(papers), "D2 = 3000 m and 5000 m").verdict == "yes"
    opposite = fig3_table(lambda d2: -4.0 if d2 < 1000 else 4.0)
    assert by_claim(fig3(opposite), "D2 = 500 m").verdict == "no"
    assert by_claim(fig3(opposite), "D2 = 3000 m and 5000 m").verdict == "no"
    mixed = fig3_table(lambda d2: -4.0 if d2 < 4000 else 4.0)
    assert by_claim(fig3(mixed), "D2 = 3000 m and 5000 m").verdict == "partly"


@pytest.fixture(scope="module")
def fig3_params():
    return load_scenario("single-junction").params


def fig3_like_model(params, sign_by_d2: Callable[[float], float]) -> pd.DataFrame:
    """A Fig. 3 table whose change against threshold 0 is ``sign`` times the analytic N·E[ΔTC]."""
    base = fig3_table(lambda d2: 0.0, (500, 5000), (0, 10, 20))
    model = fig3_analytic(base, params, np.array([0.0, 10.0, 20.0]))
    merged = base.merge(model[["d2_m", "threshold_s", "predicted_change_g"]], on=["d2_m", "threshold_s"])
    sign = merged["d2_m"].map(sign_by_d2)
    merged["total_fuel_g"] += sign * merged["predicted_change_g"] * (1.0 + 0.05 * merged["seed"])
    return merged.drop(columns="predicted_change_g")


def test_fig3_consistency_with_eq_dtc_is_judged_within_each_d2(fig3_params):
    claim = "the trends are consistent with eq. ΔTC"
    agree = fig3_like_model(fig3_params, lambda d2: 1.0)
    found = by_claim(fig3(agree, fig3_params), claim)
    assert found.verdict == "yes" and found.seeds == 3 and "per (D2, r)" in found.test
    against = fig3_like_model(fig3_params, lambda d2: -1.0)
    assert by_claim(fig3(against, fig3_params), claim).verdict == "no"
    # Pooled over D2 the model and the simulation still rank alike (both scale with D2); one D2
    # against the model's sign is not hidden by the others.
    one_off = fig3_like_model(fig3_params, lambda d2: -1.0 if d2 == 500 else 1.0)
    found = by_claim(fig3(one_off, fig3_params), claim)
    assert found.verdict == "partly" and "D2 = 500 m: model's sign in 0 of 2" in found.ours


def test_fig3_closed_loop_optimum_both_ways(fig3_params):
    claim = "(platoonopt) the closed-loop model's threshold is the simulated optimum"
    # Fuel falls with the threshold at every D2: the simulated optimum is the grid top, where the
    # closed-loop threshold of heavy trucks (D1/V0, "always") is clipped.
    falling = fig3_table(lambda d2: -4.0, (500, 5000), (0, 10, 20))
    assert by_claim(fig3(falling, fig3_params), claim).verdict == "yes"
    # Fuel rises with the threshold: the optimum is r = 0, two grid steps away.
    rising = fig3_table(lambda d2: 4.0, (500, 5000), (0, 10, 20))
    found = by_claim(fig3(rising, fig3_params), claim)
    assert found.verdict == "no" and "within one grid step of 10 s in 0 of 2" in found.ours


# --- Fig. 4 ---------------------------------------------------------------------------------------


def fig4a_table(saving_g: float, seed_saving_g: Sequence[float] = (0.0, 0.0, 0.0)) -> pd.DataFrame:
    def coordinated(p, seed):
        fuel = 600_000 - (saving_g + seed_saving_g[seed]) * p["threshold_s"] / 20 - 3 * p["d1_m"]
        return {"total_fuel_g": fuel, "platoons_formed": 50 + p["d1_m"] / 100 + seed}

    runs = results({"d1_m": (500, 1000, 1500), "threshold_s": (0, 10, 20)}, coordinated)
    none = results({}, lambda p, seed: {"total_fuel_g": 600_000.0 + 100 * seed}, controller="none")
    return pd.concat([runs, none], ignore_index=True)


def test_fig4a_saving_against_no_platooning_yes_no_and_inconclusive():
    claim = "total fuel is significantly less than without platooning"
    assert by_claim(fig4a(fig4a_table(12_000)), claim).verdict == "yes"
    assert by_claim(fig4a(fig4a_table(-12_000)), claim).verdict == "no"
    # +8 kg, -16 kg and +2 kg against no platooning in the three seeds
    split = fig4a_table(-2000, seed_saving_g=(10_000, -14_000, 4000))
    assert by_claim(fig4a(split), claim).verdict == "inconclusive"


def test_fig4a_d1_trends_both_ways():
    found = fig4a(fig4a_table(12_000))
    assert by_claim(found, "a longer D1 decreases total fuel").verdict == "yes"
    assert by_claim(found, "a longer D1 increases the chance").verdict == "yes"
    assert by_claim(found, "total fuel decreases as the threshold grows").verdict == "yes"
    assert by_claim(fig4a(fig4a_table(-12_000)), "total fuel decreases as the threshold").verdict == "no"


def fig4b_table(per_cav_g: Callable[[float, float], float]) -> pd.DataFrame:
    def columns(p, seed):
        cavs = 400 * p["cav_ratio"]
        return {"total_fuel_g": cavs * (per_cav_g(p["cav_ratio"], p["threshold_s"]) + seed), "cavs": cavs}

    return results({"cav_ratio": (0.05, 0.1, 0.2), "threshold_s": (0, 10, 20)}, columns)


def test_fig4b_fuel_per_cav_can_fall_where_fuel_times_share_cannot():
    claim = "share-normalised fuel decreases"
    # coordination saves more per CAV the more CAVs there are: fuel per CAV falls with the share,
    # while fuel × share (∝ share²) rises
    falling = fig4b_table(lambda share, r: 2000 - 2000 * share * r / 20)
    found = fig4b(falling)
    assert by_claim(found, claim).verdict == "yes" and "per CAV" in by_claim(found, claim).claim
    assert by_claim(found, "more platoons provide more benefit").verdict == "yes"
    rising = fig4b_table(lambda share, r: 2000 + 2000 * share * r / 20)
    assert by_claim(fig4b(rising), claim).verdict == "no"
    assert by_claim(fig4b(rising), "more platoons provide more benefit").verdict == "no"


def test_fig4b_saving_trend_uses_every_threshold_above_zero():
    # At r = 20 s the saving grows with the share; at r = 10 s it falls far more: over every r > 0
    # the saving falls.
    def per_cav(share, r):
        return {0: 2000.0, 10: 2000 - 400 * (0.25 - share), 20: 2000 - 100 * share}[int(r)]

    found = by_claim(fig4b(fig4b_table(per_cav)), "more platoons provide more benefit")
    assert found.verdict == "no" and "mean over thresholds > 0" in found.ours


# --- Fig. 5 ---------------------------------------------------------------------------------------


def fig5_table(
    fuel_g: Callable[[float, float, int], float], thresholds_s=(5, 10, 15, 20, 25)
) -> pd.DataFrame:
    return results(
        {J3: thresholds_s, J4: thresholds_s},
        lambda p, seed: {"total_fuel_g": 5.9e6 + 1000 * seed + fuel_g(p[J3], p[J4], seed)},
    )


def bowl(at3: float, at4: float) -> Callable[[float, float, int], float]:
    return lambda j3, j4, seed: 10 * (j3 - at3) ** 2 + 10 * (j4 - at4) ** 2


def test_fig5_minimum_exact_near_and_far():
    claim = "minimum fuel at threshold 10 s"
    assert by_claim(fig5(fig5_table(bowl(10, 15))), claim).verdict == "yes"
    assert by_claim(fig5(fig5_table(bowl(15, 15))), claim).verdict == "partly"
    assert by_claim(fig5(fig5_table(bowl(25, 25))), claim).verdict == "no"


def test_fig5_minimum_on_the_quick_grid_is_near_only_within_the_papers_step():
    claim = "minimum fuel at threshold 10 s"
    quick = (5, 15, 25)
    found = by_claim(fig5(fig5_table(bowl(5, 15), quick)), claim)
    assert found.verdict == "partly" and found.test.endswith("tolerance 5 s")
    # 5 s and 10 s from the paper's (10 s, 15 s): within one quick grid step of 10 s, not within 5 s
    assert by_claim(fig5(fig5_table(bowl(15, 25), quick)), claim).verdict == "no"


def test_fig5_junction_3_against_junction_4_yes_no_and_inconclusive():
    claim = "junction 3 has greater influence"
    j3_matters = fig5_table(lambda j3, j4, seed: 200 * j3 + 20 * j4)
    assert by_claim(fig5(j3_matters), claim).verdict == "yes"
    j4_matters = fig5_table(lambda j3, j4, seed: 20 * j3 + 200 * j4)
    assert by_claim(fig5(j4_matters), claim).verdict == "no"

    # ranges of about 3000 g and 3035 g, with the seeds split 2-1 as in the paper-sized quick run
    def close(j3, j4, seed):
        k3 = (160.0, 160.0, 135.0)[seed]
        k4 = (150.0, 150.0, 155.0)[seed]
        return k3 * j3 + k4 * j4

    found = by_claim(fig5(fig5_table(close)), claim)
    assert found.verdict == "inconclusive" and found.seeds == 3
    assert found.test == "seed-paired difference, t CI"


# --- Fig. 6 ---------------------------------------------------------------------------------------


def fig6_table(backgrounds, slope_g_per_s: Callable[[float, int], float], zone_net_g: float = 0.0):
    def columns(p, seed):
        r, bg = p["threshold_s"], p["background_ratio"]
        fuel = 600_000 * (1 + bg) + 50 * seed + slope_g_per_s(bg, seed) * r
        d1 = 100.0 * r + seed
        d2 = -100.0 * r + zone_net_g * r / 20
        return {"total_fuel_g": fuel, "fuel_d1_g": 50_000 + d1, "fuel_d2_g": 80_000 + d2}

    grid = {"duration_s": (1000,), "background_ratio": backgrounds, "threshold_s": (0, 10, 20)}
    return results(grid, columns)


def test_fig6_zone_claim_is_not_applicable_unless_background_09_was_run():
    claim = "[1000 s] background 0.9"
    without = fig6(fig6_table((0.0, 0.1, 0.5), lambda bg, seed: -10.0, zone_net_g=500))
    found = by_claim(without, claim)
    assert found.verdict == "n/a" and "0.9 was not run" in found.ours
    more = (0.0, 0.1, 0.5, 0.9)
    assert by_claim(fig6(fig6_table(more, lambda bg, s: -10.0, zone_net_g=500)), claim).verdict == "yes"
    assert by_claim(fig6(fig6_table(more, lambda bg, s: -10.0, zone_net_g=-500)), claim).verdict == "no"


def test_fig6_trends_and_instability():
    def slopes(bg, seed):
        if bg == 0.0:
            return -30.0 - seed
        if bg == 0.1:
            return (-30.0, 25.0, 5.0)[seed]  # the seeds disagree: unstable
        return 30.0 + seed

    found = fig6(fig6_table((0.0, 0.1, 0.5), slopes))
    assert by_claim(found, "[1000 s] no background").verdict == "yes"
    assert by_claim(found, "[1000 s] background 0.1").verdict == "yes"
    assert by_claim(found, "[1000 s] with more background").verdict == "yes"
    steady = fig6(fig6_table((0.0, 0.1, 0.5), lambda bg, seed: 30.0 + seed))
    assert by_claim(steady, "[1000 s] no background").verdict == "no"
    assert by_claim(steady, "[1000 s] background 0.1").verdict == "no"
    only_low = fig6(fig6_table((0.0, 0.1), lambda bg, seed: -30.0))
    assert by_claim(only_low, "[1000 s] with more background").verdict == "n/a"
