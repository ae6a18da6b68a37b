"""platoonopt.experiments.validate: the lost share from sweep tables whose answer is known, and a real run."""

from __future__ import annotations

import json
import re

import pandas as pd
import pytest

from platoonopt.errors import ConfigError
from platoonopt.experiments.validate import (
    CASES,
    LOST_SHARE_TARGET,
    ValidationCase,
    case_names,
    summarise,
    validate,
)
from tests.helpers.analytic import policy_row

CASE = ValidationCase("synthetic", "single-junction")
GRID = (0.0, 10.0, 20.0)


def table(fuel: dict[object, list[float]], r_star_s: float = 15.0) -> pd.DataFrame:
    """A sweep table: ``fuel`` maps "none", a grid r or "r*" to per-seed total fuel."""
    rows = [
        {**policy_row(policy, seed, r_star_s), "total_fuel_g": f}
        for policy, values in fuel.items()
        for seed, f in enumerate(values)
    ]
    return pd.DataFrame(rows)


def test_lost_share_is_the_part_of_the_best_saving_lost_at_r_star():
    fuel = {
        "none": [100, 102, 98],
        0.0: [100, 102, 98],
        10.0: [90, 92, 88],
        20.0: [95, 97, 93],
        "r*": [92, 94, 90],
    }
    c = summarise(CASE, table(fuel), GRID, {"J1": 15.0})
    assert c.best_r_s == 10.0
    assert c.fuel_none_g == pytest.approx(100.0)
    assert c.fuel_best_g == pytest.approx(90.0)
    assert c.fuel_at_analytic_g == pytest.approx(92.0)
    assert c.lost_share == pytest.approx(0.2)
    assert not c.passed
    # The seed-paired loss has no spread here (the same 2 g on every seed).
    assert (c.lost_g.mean, c.lost_g.low, c.lost_g.high) == pytest.approx((2.0, 2.0, 2.0))
    assert c.best_r_range_s == (10.0, 10.0)


def test_r_star_at_the_best_passes_and_an_indistinguishable_neighbour_widens_the_range():
    fuel = {
        "none": [100, 104, 96],
        0.0: [100, 104, 96],
        10.0: [90, 95, 85],
        20.0: [91, 93, 87],  # paired differences to r = 10: +1, -2, +2 -> CI contains 0
        "r*": [90, 95, 85],
    }
    c = summarise(CASE, table(fuel), GRID, {"J1": 15.0})
    assert c.lost_share == 0.0 and c.passed
    assert c.best_r_range_s == (10.0, 20.0)


def test_no_saving_to_lose_passes_only_when_r_star_costs_nothing():
    flat = {"none": [100, 101, 99], 0.0: [100, 101, 99], 10.0: [103, 104, 102], 20.0: [105, 106, 104]}
    never = summarise(CASE, table({**flat, "r*": [100, 101, 99]}, 0.0), GRID, {"J1": 0.0})
    assert never.best_r_s == 0.0 and never.lost_share == 0.0 and never.passed
    costly = summarise(CASE, table({**flat, "r*": [103, 104, 102]}, 10.0), GRID, {"J1": 10.0})
    assert costly.lost_share is None and not costly.passed
    assert costly.as_dict()["lost_share"] is None


def test_an_electric_case_is_judged_on_battery_energy_and_written_in_wh():
    from platoonopt.experiments.validate import ValidationResult
    from platoonopt.experiments.validate_report import markdown

    energy = {"none": [100, 102, 98], 0.0: [100, 102, 98], 10.0: [90, 92, 88], 20.0: [95, 97, 93]}
    frame = table({**energy, "r*": [90, 92, 88]}).rename(columns={"total_fuel_g": "total_energy_wh"})
    c = summarise(CASE, frame, GRID, {"J1": 15.0})
    assert c.unit == "wh" and c.best_r_s == 10.0 and c.passed
    page = markdown(ValidationResult(cases=(c,), quick=True, grid_s=GRID, seeds=3))
    assert "| 90 Wh |" in page and "## Fuel by threshold (Wh)" in page and not re.search(r"\bwh\b", page)


def test_the_cases_are_the_stated_set():
    assert len(CASES) >= 6
    names = case_names()
    for name in ("single-junction-d2-500", "single-junction-d2-1000", "single-junction-d2-5000", "i210"):
        assert name in names
    assert "passenger-car" in names and "custom-network" in names
    assert LOST_SHARE_TARGET == 0.03


def test_unknown_case_and_too_few_seeds_are_one_line_errors():
    with pytest.raises(ConfigError, match="cases.*known: single-junction-d2-500"):
        validate(cases=["nope"])
    with pytest.raises(ConfigError, match=r"seeds.*\[2, 1000\]"):
        validate(cases=["i210"], seeds=1)


@pytest.mark.slow
def test_a_short_real_validation_is_resumable(tmp_path):
    kwargs = dict(quick=True, cases=["single-junction-d2-500"], seeds=2, overrides={"duration_s": 120.0})
    first = validate(**kwargs, out=tmp_path, workers=2)
    runs = sorted((tmp_path / "cases" / "single-junction-d2-500" / "runs").iterdir())
    assert len(runs) == 2 * (1 + 6 + 1)
    stamps = [p.stat().st_mtime_ns for p in runs]
    again = validate(**kwargs, out=tmp_path, workers=2)
    assert [p.stat().st_mtime_ns for p in runs] == stamps  # nothing recomputed
    assert again.to_json_dict()["cases"] == first.to_json_dict()["cases"]
    c = first.cases[0]
    # r = 0 never coordinates: it is the uncoordinated run, to the gram.
    assert c.fuel_by_threshold_g[0.0] == c.fuel_none_g
    saved = json.loads((tmp_path / "validation.json").read_text())
    assert saved["cases"][0]["name"] == "single-junction-d2-500"
    assert "| single-junction-d2-500 |" in (tmp_path / "validation.md").read_text()


def test_the_r_star_runs_are_read_back_from_a_saved_table() -> None:
    from platoonopt.experiments.validate_tables import rstar_rows, saved_r_star

    rows = [policy_row(policy, seed, 42.5) for seed in (0, 1) for policy in ("none", 0.0, 40.0, "r*")]
    table = pd.DataFrame(rows)
    assert rstar_rows(table).tolist() == [False, False, False, True] * 2
    assert saved_r_star(table) == {"J1": 42.5}
    # a table without per-junction keys has no r* run
    assert not rstar_rows(table.drop(columns=["threshold_s.J1"])).any()
