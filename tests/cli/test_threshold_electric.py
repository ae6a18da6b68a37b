"""``platoonopt threshold --powertrain electric``: the analytic model on the electric truck, in Wh."""

from __future__ import annotations

import json

import pytest

from platoonopt.analysis.threshold import delta_f2_g, optimal_threshold
from platoonopt.cli import main
from platoonopt.params import RunParams
from platoonopt.scenario.drafting import cost_model


def test_json_is_in_watt_hours_and_matches_the_analysis(capsys) -> None:
    assert main(["threshold", "--powertrain", "electric", "--d2-m", "5000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    model = cost_model(RunParams(powertrain="electric"))
    want = optimal_threshold(model, 1000.0, 5000.0, out["v0_mps"], out["v_cap_mps"], 0.1)
    assert out["cost_unit"] == "Wh" and out["emission_class"] == "Energy/unknown"
    assert out["platoon_gap_m"] == model.gap_m
    assert out["optimal_threshold_s"] == want.optimal_threshold_s and out["case"] == "interior"
    assert out["delta_f2_wh"] == delta_f2_g(model, 5000.0, out["v0_mps"], 0.1)
    assert not [k for k in out if k.endswith("_g")]
    row = out["table"][0]
    assert set(row) >= {"delta_f1_wh", "delta_f2_wh", "delta_tc_wh"} and row["delta_f1_wh"] == 0.0


def test_table_names_the_unit(capsys) -> None:
    assert main(["threshold", "--powertrain", "electric"]) == 0
    out = capsys.readouterr().out
    assert "Battery energy increments" in out and "ΔTC_wh" in out and "Energy/unknown" in out


def test_scenario_thresholds_in_electric_mode(capsys) -> None:
    args = ["threshold", "--scenario", "single-junction", "--set", "powertrain=electric", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    j1 = out["junctions"]["J1"]
    assert out["cost_unit"] == "Wh" and "expected_cost_wh_per_truck" in j1
    assert j1["case"] == "interior" and 0.0 < j1["optimal_threshold_s"] < 10.0


@pytest.mark.parametrize(
    ("args", "field"),
    [(["--variant", "paper"], "--variant"), (["--emission-class", "HBEFA3/HDV"], "--emission-class")],
)
def test_bad_combinations_give_one_line_and_exit_2(capsys, args: list[str], field: str) -> None:
    assert main(["threshold", "--powertrain", "electric", *args]) == 2
    err = capsys.readouterr()
    assert err.out == "" and field in err.err and len(err.err.strip().splitlines()) == 1


def test_an_unknown_powertrain_is_refused(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["threshold", "--powertrain", "diesel"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--powertrain" in err and "electric" in err
