"""What the analysis keeps between evaluations, and the member costs it evaluates for every platoon
position in one pass, change no result: each value equals the one computed afresh, on its own."""

from __future__ import annotations

import numpy as np
import pytest

from platoonopt.analysis.arrivals import (
    SharedScanCost,
    expected_cost_fn,
    expected_cost_per_vehicle_g,
    member_costs,
)
from platoonopt.analysis.closed_loop import ClosedLoopJunction, closed_loop_member_cost_fn
from platoonopt.analysis.increments import member_cost_fn
from platoonopt.analysis.profile_fuel import FuelIntegrator
from platoonopt.analysis.size_thresholds import ChainModel
from platoonopt.controllers.maneuver import ManeuverLimits, arrival_table, envelope
from platoonopt.errors import ConfigError
from platoonopt.experiments.bound import _vehicle_table
from platoonopt.fuel import FuelModel
from platoonopt.params import RunParams
from platoonopt.scenario.drafting import cost_model

HDV = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
JUNCTION = ClosedLoopJunction(d1_m=1000.0, d2_m=300.0, arrival_rate_vph=490.0, max_platoon_size=4)


def test_a_speed_seen_before_gives_the_value_of_a_fresh_integrator() -> None:
    kept, fresh = FuelIntegrator(HDV, 20.0), FuelIntegrator(HDV, 20.0)
    for v in (13.4112, 17.5, 0.0, 13.4112):
        assert kept.antiderivative(v, 0.5) == fresh.antiderivative(np.array([v]), 0.5)[0]
        assert kept.cruise_g(v, 3.0) == fresh.cruise_g(np.array([v]), 3.0)[0]
    with pytest.raises(ConfigError, match="v_mps"):
        kept.antiderivative(25.0, 0.5)
    with pytest.raises(ConfigError, match="v_mps"):
        kept.antiderivative(25.0, 0.5)  # an invalid speed is refused every time, never kept


def test_the_chain_model_resumed_equals_a_fresh_one() -> None:
    cost = closed_loop_member_cost_fn(HDV, JUNCTION)
    lam, t0 = JUNCTION.arrival_rate_vph / 3600.0, JUNCTION.t0_s
    resumed = ChainModel(cost, lam, JUNCTION.max_platoon_size, t0)
    for r in (
        [30.0, 30.0, 30.0],
        [30.0, 20.0, 30.0],
        [30.0, 20.0, 10.0],
        [30.0, 20.0, 10.0],
        [5.0],
        [0.0, 3.0],
    ):
        assert resumed.expected_cost_g(r) == ChainModel(
            cost, lam, JUNCTION.max_platoon_size, t0
        ).expected_cost_g(r)


def test_thresholds_past_d1_over_v0_cost_what_d1_over_v0_does() -> None:
    cost = closed_loop_member_cost_fn(HDV, JUNCTION)
    lam, t0 = JUNCTION.arrival_rate_vph / 3600.0, JUNCTION.t0_s
    expected = expected_cost_fn(lam, cost, JUNCTION.max_platoon_size, t0)
    for r in (10.0, t0, t0 + 5.0, 120.0):
        assert expected(r) == expected_cost_per_vehicle_g(r, lam, cost, JUNCTION.max_platoon_size, t0)


def test_shared_scan_costs_are_copies_of_the_member_cost() -> None:
    cost = closed_loop_member_cost_fn(HDV, JUNCTION)
    shared = SharedScanCost(cost, size=2)
    s = np.linspace(0.0, 40.0, 201)
    first = shared(s, 2)
    first[:] = 0.0  # a caller writing into its result changes nothing kept
    for k in (2, 1, 3, 2):
        assert np.array_equal(shared(s, k), cost(s, k))


def test_a_vehicle_table_kept_for_the_next_bound_equals_a_fresh_envelope() -> None:
    gentle = ManeuverLimits(5.0, 17.8816, 0.5, 0.3, 13.4112)
    hard = ManeuverLimits(5.0, 17.8816, 0.5, 1.0, 13.4112)
    fresh = envelope(arrival_table(1000.0, 13.2, gentle, HDV), arrival_table(1000.0, 13.2, hard, HDV))
    memo: dict = {}
    for _ in range(2):
        kept = _vehicle_table(1000.0, 13.2, gentle, hard, HDV, memo)
        assert np.array_equal(kept.duration_s, fresh.duration_s) and np.array_equal(kept.fuel_g, fresh.fuel_g)
        assert kept.baseline_fuel_g == fresh.baseline_fuel_g
    assert len(memo) == 1 and _vehicle_table(1000.0, 13.2, gentle, hard, HDV, memo) is kept
    with pytest.raises(ValueError):
        kept.fuel_g[0] = 0.0  # shared between bounds: read-only
    alone = _vehicle_table(1000.0, 13.2, gentle, hard, HDV)  # no memo: a fresh, writable table
    assert alone is not kept and alone.fuel_g.flags.writeable


@pytest.mark.parametrize(
    "model", [HDV, cost_model(RunParams(powertrain="electric"))], ids=["hdv", "electric"]
)
def test_every_position_in_one_pass_equals_one_pass_per_position(model) -> None:
    junction = ClosedLoopJunction(
        d1_m=1000.0, d2_m=300.0, arrival_rate_vph=490.0, cross_share=0.43, value_of_time_g_per_s=0.5
    )
    pair = member_cost_fn(model, 1000.0, 300.0, 13.4112, 17.8816, 0.1, gap_s=2.5)
    for cost in (closed_loop_member_cost_fn(model, junction), pair, SharedScanCost(pair, size=3)):
        grids = [np.arange(200 * k + 1) * 0.37 for k in (1, 2, 3, 4)] + [np.array([0.0, 80.0, 200.0])]
        ks = [1, 2, 3, 4, 9]
        for _ in range(2):  # the shared cost: once computed, then kept or not
            for s, k, together in zip(grids, ks, member_costs(cost, grids, ks), strict=True):
                assert np.array_equal(together, cost(s, k))
