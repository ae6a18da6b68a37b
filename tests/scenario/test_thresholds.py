"""Per-junction closed-loop thresholds from a built scenario, and ``threshold_s = "auto"``."""

from __future__ import annotations

import math

import pytest

from platoonopt.analysis.closed_loop import ClosedLoopJunction, closed_loop_threshold
from platoonopt.errors import ConfigError
from platoonopt.fuel import FuelModel
from platoonopt.scenario.demand import Flow
from platoonopt.scenario.spec import load_scenario
from platoonopt.scenario.thresholds import mean_rate_vph, scenario_thresholds, split_auto


def test_mean_rate_weights_the_slots_inside_the_window():
    flow = Flow("1-2", ("a",), (100.0, 400.0, 900.0), 3600.0)
    assert mean_rate_vph(flow, 1800.0) == 100.0
    assert mean_rate_vph(flow, 5400.0) == pytest.approx((100.0 * 3600 + 400.0 * 1800) / 5400)
    assert mean_rate_vph(Flow("f0", ("a",), (250.0,)), 600.0) == 250.0


def test_split_auto_keeps_the_numbers():
    numeric, auto = split_auto({"threshold_s": "auto", "threshold_s.J2": "10", "d1_m": "900"})
    assert auto == ("threshold_s",) and numeric == {"threshold_s.J2": "10", "d1_m": "900"}


def test_single_junction_thresholds_come_from_its_geometry_and_demand():
    scenario = load_scenario("single-junction", {"duration_s": 600})
    result = scenario_thresholds(scenario)
    j1 = result.junctions["J1"]
    # the scenario file's demand: 3340 veh/h on the mainline, 1560 on the ramp, 10 % trucks
    assert dict(j1.truck_rate_vph_by_branch) == pytest.approx({"main": 334.0, "ramp": 156.0})
    assert j1.d1_m == pytest.approx(1000.0) and 900.0 < j1.d2_m <= 1000.0
    want = closed_loop_threshold(
        FuelModel.from_sumo("HBEFA3/HDV_D_EU6"),
        ClosedLoopJunction(d1_m=j1.d1_m, d2_m=j1.d2_m, arrival_rate_vph=490.0),
    )
    assert (j1.optimal_threshold_s, j1.case) == (want.optimal_threshold_s, want.case)
    assert result.overrides() == {"threshold_s.J1": want.optimal_threshold_s}
    assert result.as_dict()["junctions"]["J1"]["case"] == want.case


def test_cars_faster_than_the_road_chase_at_its_limit_and_merge_from_two_approaches():
    cars = {"cav_emission_class": "HBEFA3/PC_G_EU4", "v0_mps": 25, "v_cap_mps": 33, "platoon_gap_s": 1.4}
    j1 = scenario_thresholds(load_scenario("single-junction", {"duration_s": 600, **cars})).junctions["J1"]
    # V̂f = 33 m/s is above the 29.06 m/s limit, which caps every commanded truck
    junction = ClosedLoopJunction(
        d1_m=j1.d1_m,
        d2_m=j1.d2_m,
        arrival_rate_vph=490.0,
        v0_mps=25.0,
        v_cap_mps=29.06,
        gap_s=1.4,
        cross_share=1.0 - (334.0**2 + 156.0**2) / 490.0**2,
    )
    want = closed_loop_threshold(FuelModel.from_sumo("HBEFA3/PC_G_EU4"), junction)
    assert j1.optimal_threshold_s == pytest.approx(want.optimal_threshold_s, rel=1e-9)
    assert j1.case == want.case


def test_auto_resolves_into_per_junction_thresholds_and_numbers_win():
    resolved = load_scenario("single-junction", {"duration_s": 600, "threshold_s": "auto"})
    r = resolved.params.threshold_for("J1")
    assert r == pytest.approx(1000.0 / resolved.params.v0_mps)  # heavy trucks: every one chases
    explicit = load_scenario("single-junction", {"threshold_s": "auto", "threshold_s.J1": "12"})
    assert explicit.params.threshold_for("J1") == 12.0
    with pytest.raises(ConfigError, match="threshold_s.J9"):
        load_scenario("single-junction", {"threshold_s.J9": "auto"})


def test_no_trucks_means_no_threshold():
    result = scenario_thresholds(load_scenario("single-junction", {"duration_s": 600, "cav_ratio": 0}))
    j1 = result.junctions["J1"]
    assert (j1.optimal_threshold_s, j1.case, j1.truck_rate_vph) == (0.0, "never", 0.0)
    assert not math.isnan(j1.d2_m)


def test_a_scenario_file_may_ask_for_auto(tmp_path):
    from platoonopt.resources import scenarios_dir

    text = (scenarios_dir() / "single-junction.toml").read_text(encoding="utf-8")
    text = text.replace("threshold_s = 10.0", 'threshold_s = "auto"')
    text = text.replace('od_file = "i210_od.csv"', f'od_file = "{scenarios_dir() / "i210_od.csv"}"')
    path = tmp_path / "auto.toml"
    path.write_text(text, encoding="utf-8")
    scenario = load_scenario(path, {"duration_s": 600})
    assert scenario.params.threshold_for("J1") == pytest.approx(1000.0 / scenario.params.v0_mps)
    assert load_scenario(path, {"threshold_s": "7"}).params.threshold_for("J1") == 7.0
    path.write_text(text.replace('"auto"', '"soon"'), encoding="utf-8")
    with pytest.raises(ConfigError, match="threshold_s"):
        load_scenario(path)


CARS = {"cav_emission_class": "HBEFA3/PC_G_EU4", "v0_mps": 25, "v_cap_mps": 33, "platoon_gap_s": 1.4}


def test_auto_tables_by_platoon_position_and_numbers_win():
    resolved = load_scenario("single-junction", {**CARS, "d2_m": 5000, "threshold_s_by_size": "auto"})
    table = resolved.params.threshold_size_for("J1")
    assert len(table) == resolved.params.max_platoon_size - 1
    assert table[0] > table[-1] > 0.0  # cars: the chain's drift lowers the later positions' thresholds
    assert resolved.params.threshold_for("J1") == 10.0  # the single threshold is left alone
    explicit = load_scenario(
        "single-junction", {"threshold_s_by_size": "auto", "threshold_s_by_size.J1": "9,8"}
    )
    assert explicit.params.threshold_size_for("J1") == (9.0, 8.0)
    with pytest.raises(ConfigError, match="threshold_s_by_size.J9"):
        load_scenario("single-junction", {"threshold_s_by_size.J9": "auto"})


def test_a_scenario_file_may_give_a_table(tmp_path):
    from platoonopt.resources import scenarios_dir

    text = (scenarios_dir() / "single-junction.toml").read_text(encoding="utf-8")
    text = text.replace("threshold_s = 10.0", "threshold_s = 10.0\nthreshold_s_by_size = [30, 20, 12.5]")
    text = text.replace('od_file = "i210_od.csv"', f'od_file = "{scenarios_dir() / "i210_od.csv"}"')
    path = tmp_path / "table.toml"
    path.write_text(text, encoding="utf-8")
    params = load_scenario(path).params
    assert params.threshold_size_for("J1") == (30.0, 20.0, 12.5)
    assert params.as_dict()["threshold_s_by_size"] == "30.0,20.0,12.5"
    assert params.with_overrides(params.as_dict()) == params  # the table reads back exactly
    path.write_text(text.replace("[30, 20, 12.5]", "[30, -2]"), encoding="utf-8")
    with pytest.raises(ConfigError, match="threshold_s_by_size"):
        load_scenario(path)
