"""RunResult: data in memory, Parquet + summary.json on disk, written atomically."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from platoonopt.results import SUMMARY_FILE, TABLES, RunResult


def _result(total_g: float = 123.5) -> RunResult:
    vehicles = pd.DataFrame(
        {
            "vehicle_id": pd.array(["a", "b"], dtype="string"),
            "fuel_g": [1.5, 2.25],
            "platoon_id": pd.array([0, None], dtype="Int64"),
        }
    )
    events = pd.DataFrame({"time_s": [0.5], "kind": pd.array(["detection"], dtype="string")})
    junctions = pd.DataFrame({"junction_id": ["J1"], "fuel_d1_g": [10.0]})
    platoons = pd.DataFrame(
        {"platoon_id": pd.Series([], dtype="int64"), "size": pd.Series([], dtype="int64")}
    )
    return RunResult(
        scenario="single-junction",
        controller="threshold",
        seed=7,
        params={"d1_m": 1000.0, "threshold_s.J1": 10.0},
        summary={"total_fuel_g": total_g, "delta_f1_g": None, "ratio": math.nan, "collisions": 0},
        vehicles=vehicles,
        events=events,
        junctions=junctions,
        platoons=platoons,
    )


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    result = _result()
    folder = result.save(tmp_path / "run")
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        [SUMMARY_FILE, *(f"{t}.parquet" for t in TABLES)]
    )
    back = RunResult.load(folder)
    assert (back.scenario, back.controller, back.seed) == ("single-junction", "threshold", 7)
    assert back.params == result.params
    assert back.summary["total_fuel_g"] == 123.5 and back["collisions"] == 0
    assert back.summary["delta_f1_g"] is None and back.summary["ratio"] is None  # NaN is written as null
    for name in TABLES:
        pd.testing.assert_frame_equal(getattr(back, name), getattr(result, name), check_dtype=False)
    assert json.loads((folder / SUMMARY_FILE).read_text())["summary"]["total_fuel_g"] == 123.5


def test_save_replaces_an_existing_folder_completely(tmp_path: Path) -> None:
    target = tmp_path / "run"
    _result(1.0).save(target)
    (target / "stale.txt").write_text("old")
    _result(2.0).save(target)
    assert not (target / "stale.txt").exists()
    assert RunResult.load(target).summary["total_fuel_g"] == 2.0
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary folders left


def test_failed_save_leaves_the_previous_folder_and_no_debris(tmp_path: Path) -> None:
    target = tmp_path / "run"
    _result(1.0).save(target)
    bad = _result(2.0)
    bad.events["kind"] = [object()]  # not serialisable to Parquet
    with pytest.raises(Exception):  # noqa: B017 - pyarrow's own error type
        bad.save(target)
    assert RunResult.load(target).summary["total_fuel_g"] == 1.0
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_failed_first_save_creates_nothing(tmp_path: Path) -> None:
    bad = _result()
    bad.summary["total_fuel_g"] = object()  # type: ignore[index]
    with pytest.raises(TypeError):
        bad.save(tmp_path / "run")
    assert list(tmp_path.iterdir()) == []
