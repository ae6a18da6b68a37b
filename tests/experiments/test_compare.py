"""Policy comparison on real short single-junction runs: structure, baselines, best threshold, bound."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

import platoonopt
from platoonopt.errors import ConfigError
from platoonopt.experiments.compare import ComparisonResult, compare
from platoonopt.experiments.tables import route_edges
from platoonopt.scenario.spec import build_scenario, load_scenario
from platoonopt.sumo.executor import run

SHORT = {"duration_s": 300.0}
GRID = (0.0, 10.0)
POLICIES = [
    "none",
    "threshold_0",
    "threshold_10",
    "threshold_best",
    "threshold_r*",
    "threshold_size",
    "mpc",
    "mpc_network",
]


@pytest.fixture(scope="module")
def result(tmp_path_factory) -> tuple[ComparisonResult, object]:
    out = tmp_path_factory.mktemp("compare")
    return compare(
        "single-junction", seeds=2, overrides=SHORT, threshold_grid_s=GRID, workers=2, out=out
    ), out


def test_tables_have_one_row_per_policy_and_seed(result) -> None:
    res, _ = result
    assert res.seeds == (0, 1) and res.threshold_grid_s == GRID
    assert list(res.summary["policy"]) == POLICIES
    runs = res.runs
    # none, two grid points, r*, threshold_size, mpc, mpc_network; threshold_best is a summary row
    assert len(runs) == 2 * 7
    assert set(runs["policy"]) == set(POLICIES) - {"threshold_best"}
    for _, part in runs.groupby("policy"):
        assert sorted(part["seed"]) == [0, 1]
    assert list(res.bounds["seed"]) == [0, 1]
    thr = res.runs[res.runs["policy"] == "threshold_r*"]
    assert np.allclose(thr["threshold_s"], res.analytic_threshold_s)
    assert res.analytic["variant"] == "closed-loop"
    assert res.analytic_threshold_s == pytest.approx(res.analytic["optimal_threshold_s"])
    assert res.analytic["by_junction"]["J1"]["optimal_threshold_s"] == res.analytic_threshold_s
    # heavy trucks: every position's threshold is D1/V0, as the single r*, and the runs agree
    assert res.analytic["by_size"]["threshold_s_by_size.J1"] == [round(res.analytic_threshold_s, 2)] * 9
    sized = res.runs[res.runs["policy"] == "threshold_size"].set_index("seed")
    rstar = res.runs[res.runs["policy"] == "threshold_r*"].set_index("seed")
    assert (sized["total_fuel_g"] == rstar["total_fuel_g"]).all()
    assert (sized["controller"] == "threshold-size").all()
    # one junction: the network MPC has no upstream platoons nor a cascade, and runs as the MPC
    network = res.runs[res.runs["policy"] == "mpc_network"].set_index("seed")
    mpc = res.runs[res.runs["policy"] == "mpc"].set_index("seed")
    assert (network["controller"] == "mpc-network").all()
    assert (network["total_fuel_g"] == mpc["total_fuel_g"]).all()
    assert res.network_bound_g == pytest.approx(res.clairvoyant_bound_g)
    assert list(res.bounds["network_fuel_bound_g"]) == pytest.approx(list(res.bounds["fuel_bound_g"]))


def test_closed_loop_r_star_runs_per_junction_thresholds_only_when_they_differ() -> None:
    from platoonopt.experiments.compare import _fixed_grids, _policy_grids, _rstar_grids
    from platoonopt.params import RunParams
    from platoonopt.sweep.plan import plan_sweep

    p = RunParams()
    sized = {"threshold_s_by_size.J1": [30.0, 20.5], "threshold_s_by_size.J2": [12.0]}
    shared = _rstar_grids(30.0, {}, sized)
    assert shared[0] == {"controller": ["threshold"], "threshold_s": [30.0]}
    assert shared[1] == {
        "controller": ["threshold-size"],
        "threshold_s_by_size.J1": ["30,20.5"],
        "threshold_s_by_size.J2": ["12"],
    }
    own = _rstar_grids(30.0, {"threshold_s.J1": 30.0, "threshold_s.J2": 12.0}, sized)
    assert own[0] == {
        "controller": ["threshold"],
        "threshold_s": [30.0],
        "threshold_s.J1": [30.0],
        "threshold_s.J2": [12.0],
    }
    grids = _policy_grids((0.0, 10.0), 30.0, p, own)
    assert grids[1] == {"controller": ["threshold"], "threshold_s": [0.0, 10.0]}
    assert [g["controller"] for g in grids] == [
        ["none"],
        ["threshold"],
        ["threshold"],
        ["threshold-size"],
        ["mpc"],
        ["mpc-network"],
    ]
    # the runs made before r* is known and those made at it are every policy's runs, once each
    # (an r* on the grid shares the grid's runs)
    one = _rstar_grids(30.0, {}, {"threshold_s_by_size.J1": [30.0, 20.5]})  # single-junction: J1
    on_grid = _policy_grids((0.0, 30.0), 30.0, p, one)
    every = {s.run_id for s in plan_sweep("single-junction", on_grid, seeds=2)}
    before = {s.run_id for s in plan_sweep("single-junction", _fixed_grids((0.0, 30.0), p), seeds=2)}
    after = {s.run_id for s in plan_sweep("single-junction", one, seeds=2)}
    assert before | after == every and len(every) == 2 * 6


def test_slow_controllers_are_queued_first() -> None:
    from platoonopt.experiments.compare import _fixed_grids
    from platoonopt.experiments.compare_runs import slow_first
    from platoonopt.params import RunParams

    order = [g["controller"][0] for g in slow_first(_fixed_grids((0.0,), RunParams()))]
    assert order == ["mpc-network", "mpc", "none", "threshold"]


def test_none_saves_nothing_and_threshold_zero_is_no_coordination(result) -> None:
    res, _ = result
    none = res.policy("none")
    assert none["saving_vs_none_pct"] == 0.0 and none["delta_f1_g"] == 0.0 and none["delta_f2_g"] == 0.0
    zero = res.runs[res.runs["policy"] == "threshold_0"].set_index("seed")
    base = res.runs[res.runs["policy"] == "none"].set_index("seed")
    assert (zero["total_fuel_g"] == base["total_fuel_g"]).all()  # r = 0: nobody follows anybody
    assert (zero["platoons_formed"] == 0).all()


def test_deltas_equal_the_executors_uncoordinated_twin(result) -> None:
    """The ``none`` run of a seed is the same demand the executor's baseline twin runs."""
    res, _ = result
    overrides = {**res.inputs["overrides"], "threshold_s": 10.0}  # compare's own, drain time included
    assert overrides["drain_s"] > 0
    twin = run("single-junction", "threshold", seed=1, overrides=overrides, baseline=True)
    row = res.runs[(res.runs["policy"] == "threshold_10") & (res.runs["seed"] == 1)].iloc[0]
    none = res.runs[(res.runs["policy"] == "none") & (res.runs["seed"] == 1)].iloc[0]
    assert row["total_fuel_g"] == twin.summary["total_fuel_g"]
    assert none["total_fuel_g"] == twin.summary["baseline_total_fuel_g"]
    assert row["delta_f1_g"] == pytest.approx(twin.summary["delta_f1_g"], abs=1e-9)
    assert row["delta_f2_g"] == pytest.approx(twin.summary["delta_f2_g"], abs=1e-9)


def test_best_threshold_is_the_argmin_of_the_grid_means(result) -> None:
    res, _ = result
    means = {r: res.runs[res.runs["policy"] == f"threshold_{r:g}"]["total_fuel_g"].mean() for r in GRID}
    assert res.best_threshold_s == min(GRID, key=lambda r: (means[r], r))
    best = res.policy("threshold_best")
    assert best["threshold_s"] == res.best_threshold_s
    assert best["total_fuel_g"] == pytest.approx(means[res.best_threshold_s])
    none = res.policy("none")["total_fuel_g"]
    for name in POLICIES:
        row = res.policy(name)
        assert row["saving_vs_none_pct"] == pytest.approx(100 * (none - row["total_fuel_g"]) / none)


def test_bound_is_below_no_coordination_and_mpc_reports_its_solver(result) -> None:
    res, _ = result
    b = res.bounds
    assert (b["delta_f1_g"] + b["delta_f2_g"] <= 1e-9).all()
    assert np.allclose(b["fuel_bound_g"], b["none_fuel_g"] + b["delta_f1_g"] + b["delta_f2_g"])
    assert res.clairvoyant_bound_g == pytest.approx(b["fuel_bound_g"].mean())
    assert res.clairvoyant_bound_g <= res.policy("none")["total_fuel_g"]
    mpc = res.policy("mpc")
    assert mpc["latency_ms_median"] > 0 and mpc["latency_ms_p99"] >= mpc["latency_ms_median"]
    assert mpc["solver_failures"] >= 0 and mpc["fallbacks"] >= 0
    assert res.policy("threshold_10")["latency_ms_median"] is None  # the threshold rule reports no solver


def test_completed_trip_fuel_uses_the_same_trips_for_every_policy(result) -> None:
    res, out = result
    for seed in (0, 1):
        rows = res.runs[res.runs["seed"] == seed]
        frames = [
            pd.read_parquet(out / "sweep" / "runs" / rid / "vehicles.parquet") for rid in rows["run_id"]
        ]
        common = set.intersection(*(set(f.loc[f["finished"], "vehicle_id"]) for f in frames))
        assert common
        for (_, row), f in zip(rows.iterrows(), frames, strict=True):
            assert row["completed_fuel_g"] == pytest.approx(
                f.loc[f["vehicle_id"].isin(common), "fuel_g"].sum()
            )


def test_same_seeds_give_identical_numbers_twice(result) -> None:
    res, _ = result
    again = compare("single-junction", seeds=[1], overrides=SHORT, threshold_grid_s=(10.0,), workers=2)
    cols = ["total_fuel_g", "fuel_d1_g", "fuel_d2_g", "platoons_formed", "platooned_km", "delta_f1_g"]
    for policy in ("none", "threshold_10", "threshold_r*", "mpc"):
        first = res.runs[(res.runs["policy"] == policy) & (res.runs["seed"] == 1)][cols].reset_index(
            drop=True
        )
        second = again.runs[again.runs["policy"] == policy][cols].reset_index(drop=True)
        pd.testing.assert_frame_equal(first, second)
    assert again.bounds.iloc[0]["fuel_bound_g"] == res.bounds.iloc[1]["fuel_bound_g"]


def test_saved_tables_and_json(result) -> None:
    res, out = result
    for name in ("runs", "summary", "bounds"):
        assert len(pd.read_parquet(out / f"{name}.parquet")) == len(getattr(res, name))
        assert len(pd.read_csv(out / f"{name}.csv")) == len(getattr(res, name))
    data = json.loads((out / "comparison.json").read_text())
    assert data == json.loads(res.to_json())
    assert list(data["policies"]) == POLICIES
    assert all({"total_fuel_g", "saving_vs_none_pct"} <= set(v) for v in data["policies"].values())
    assert data["clairvoyant_bound_g"] == pytest.approx(res.clairvoyant_bound_g)
    assert not [p.name for p in out.rglob(".*") if p.name != ".sweep.lock"]


def test_within_one_grid_step_reads_the_grid_neighbours(result) -> None:
    res, _ = result
    grid = (0.0, 5.0, 10.0, 15.0, 20.0)
    at = dataclasses.replace(res, threshold_grid_s=grid, best_threshold_s=10.0)
    assert dataclasses.replace(at, analytic_threshold_s=14.9).analytic_within_one_grid_step
    assert dataclasses.replace(at, analytic_threshold_s=5.0).analytic_within_one_grid_step
    assert not dataclasses.replace(at, analytic_threshold_s=15.1).analytic_within_one_grid_step
    edge = dataclasses.replace(res, threshold_grid_s=grid, best_threshold_s=20.0, analytic_threshold_s=40.0)
    assert edge.analytic_within_one_grid_step
    assert edge.best_at_grid_top and not at.best_at_grid_top
    assert edge.to_json_dict()["best_threshold_at_grid_top"] is True


def test_a_value_of_time_shows_both_parts_of_the_cost(result) -> None:
    from platoonopt.plots.comparison import table_cells

    res, _ = result
    header, _ = table_cells(res)
    assert "time_cost_g" not in header and "cost_g" not in header  # fuel alone: the usual table
    priced = compare(
        "single-junction",
        seeds=[0],
        overrides={**SHORT, "value_of_time_g_per_s": 1.5},
        threshold_grid_s=(10.0,),
        workers=2,
    )
    header, rows = table_cells(priced)
    at = header.index("fuel_g")
    assert header[at : at + 5] == ["fuel_g", "saving_%", "time_cost_g", "cost_g", "cost_sav_%"]
    runs = priced.runs
    assert np.allclose(runs["time_cost_g"], 1.5 * runs["cav_travel_time_s"])
    assert np.allclose(runs["total_cost_g"], runs["total_fuel_g"] + runs["time_cost_g"])
    assert (runs["cav_travel_time_s"] > 0).all()
    # the same trips and fuel as unpriced runs: the value of time changes what the thresholds are,
    # not how a given threshold drives
    plain = res.runs[(res.runs["policy"] == "threshold_10") & (res.runs["seed"] == 0)].iloc[0]
    row = runs[runs["policy"] == "threshold_10"].iloc[0]
    assert row["total_fuel_g"] == plain["total_fuel_g"]
    best = priced.policy("threshold_best")
    assert best["total_cost_g"] == pytest.approx(best["total_fuel_g"] + best["time_cost_g"])


def test_route_file_gives_every_vehicle_its_edges(tmp_path) -> None:
    built = build_scenario(load_scenario("single-junction", SHORT), tmp_path, seed=0)
    routes = route_edges(built.route_file)
    assert routes and all(edges[-1] == "exit" and len(edges) == 3 for edges in routes.values())


def test_package_level_name_calls_compare() -> None:
    with pytest.raises(ConfigError, match="variant"):
        platoonopt.compare("single-junction", variant="exact")


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"seeds": 0}, "seeds"),
        ({"seeds": [1, 1]}, "seeds"),
        ({"threshold_grid_s": ()}, "threshold_grid_s"),
        ({"threshold_grid_s": (5.0, 5.0)}, "threshold_grid_s"),
        ({"threshold_grid_s": (-1.0,)}, "threshold_grid_s"),
        ({"variant": "exact"}, "variant"),
        ({"workers": 0}, "workers"),
        ({"overrides": {"d2_m": -1}}, "d2_m"),
    ],
)
def test_bad_input_names_its_field(kwargs, field, tmp_path) -> None:
    with pytest.raises(ConfigError) as err:
        compare("single-junction", **{"overrides": SHORT, **kwargs}, out=tmp_path / "out")
    assert err.value.field == field
    assert not (tmp_path / "out").exists()
