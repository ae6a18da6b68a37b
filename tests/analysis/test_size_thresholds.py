"""Thresholds by platoon position r(k): the chain model against the single-threshold one, the pair
optimum against its closed form, the chain drift and the size cap, and the value of time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from platoonopt.analysis.arrivals import expected_cost_per_vehicle_g
from platoonopt.analysis.closed_loop import (
    ClosedLoopJunction,
    closed_loop_member_cost_fn,
    closed_loop_terms,
    closed_loop_threshold,
)
from platoonopt.analysis.size_thresholds import (
    ChainModel,
    closed_loop_size_thresholds,
    size_thresholds,
)
from platoonopt.fuel import FuelModel
from tests.helpers.analytic import thresholds_by_value_of_time

HDV = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
CAR = FuelModel.from_sumo("HBEFA3/PC_G_EU4")
#: passenger cars above their economical speed: an interior closed-loop optimum (README)
CAR_JUNCTION = dict(
    d1_m=1000.0,
    d2_m=5000.0,
    arrival_rate_vph=490.0,
    v0_mps=25.0,
    v_cap_mps=33.0,
    gap_s=1.4,
    max_platoon_size=3,
    # r2 above the first follower's ACC gap at 25 m/s (25 m), so that every position is credited
    r2_m=30.0,
)


def linear_cost(a_g: float, b_g_per_s: float):
    """c(s, k) = −A + B·s for every position: a saving that shrinks with the total headway."""
    return lambda s, k: -a_g + b_g_per_s * np.asarray(s, dtype=float)


def test_one_threshold_everywhere_is_the_single_threshold_model() -> None:
    j = ClosedLoopJunction(1000.0, 1000.0, 300.0)
    cost = closed_loop_member_cost_fn(HDV, j)
    lam = j.arrival_rate_vph / 3600.0
    model = ChainModel(cost, lam, j.max_platoon_size, j.t0_s)
    for r in (5.0, 20.0, 60.0):
        single = expected_cost_per_vehicle_g(r, lam, cost, j.max_platoon_size, j.t0_s)
        assert model.expected_cost_g([r]) == pytest.approx(single, rel=1e-3)  # grid D1/V0 / 200
        assert model.expected_cost_g([r] * 9) == model.expected_cost_g([r])  # the last entry repeats
    assert model.expected_cost_g([0.0, 30.0]) == 0.0  # nobody joins the first position: no platoons


def test_pair_optimum_meets_its_closed_form() -> None:
    # max_platoon_size 2: J(r) = ∫_0^r c(s) λe^(−λs) ds / (2 − e^(−λr)), optimal where c(r) = J(r)
    a, b, lam, t0 = 10.0, 0.5, 0.05, 50.0

    def j_of(r: float) -> float:
        e = math.exp(-lam * r)
        numerator = -a * (1.0 - e) + b * ((1.0 - e) / lam - r * e)
        return numerator / (2.0 - e)

    r_closed = brentq(lambda r: -a + b * r - j_of(r), 1e-6, t0)
    assert r_closed < a / b  # below the break-even c = 0: a rejected CAV leads a chain of its own
    model = ChainModel(linear_cost(a, b), lam, 2, t0)
    res = size_thresholds(model)
    (r_k,) = res.thresholds_s
    assert r_k == pytest.approx(r_closed, abs=model.step_s)
    assert res.expected_cost_g_per_vehicle == pytest.approx(j_of(r_closed), rel=1e-3)
    assert -a + b * r_k == pytest.approx(res.expected_cost_g_per_vehicle, abs=b * model.step_s)


def test_chain_drift_lowers_the_thresholds_of_later_positions_and_never_loses() -> None:
    model = ChainModel(linear_cost(10.0, 0.5), 0.05, 5, 50.0)
    res = size_thresholds(model)
    r = res.thresholds_s
    assert len(r) == 4  # the size cap: positions 1..max_platoon_size−1
    assert all(x >= y - model.step_s for x, y in zip(r, r[1:], strict=False))
    assert r[0] > r[-1] + 1.0
    assert res.expected_cost_g_per_vehicle <= res.single_cost_g_per_vehicle
    assert res.gain_g_per_vehicle > 0.0
    # the last position: admitted at the boundary, its mean cost equals J (nothing opens behind it)
    last = model.expected_cost_g([*r[:-1], r[-1] + 0.5]) - model.expected_cost_g([*r[:-1], r[-1] - 0.5])
    assert abs(last) < 1e-3


def test_no_trailing_position_is_no_threshold() -> None:
    res = size_thresholds(ChainModel(linear_cost(10.0, 0.5), 0.05, 1, 50.0))
    assert res.thresholds_s == () and res.expected_cost_g_per_vehicle == 0.0


def test_heavy_trucks_join_at_every_position() -> None:
    # every second gained saves c0: every CAV joins the one before it, whatever its position
    j = ClosedLoopJunction(1000.0, 1000.0, 490.0, max_platoon_size=4)
    res = closed_loop_size_thresholds(HDV, j)
    assert res.thresholds_s == pytest.approx((j.t0_s,) * 3)


@pytest.fixture(scope="module")
def cars() -> dict[float, tuple[float, tuple[float, ...]]]:
    """value of time -> (closed-loop r*, r(k)) for the passenger-car junction."""
    return thresholds_by_value_of_time(CAR, CAR_JUNCTION)


def test_interior_thresholds_fall_with_the_position(cars) -> None:
    single, r = cars[0.0]
    assert 0.0 < r[1] < single < r[0] < CAR_JUNCTION["d1_m"] / CAR_JUNCTION["v0_mps"]


def test_a_first_follower_outside_r2_gets_the_lower_threshold() -> None:
    # At r2 = 20 m the first follower settles at its ACC gap (25 m) and earns no platoon credit.
    j = ClosedLoopJunction(**{**CAR_JUNCTION, "r2_m": 20.0})
    single = closed_loop_threshold(CAR, j).optimal_threshold_s
    r = closed_loop_size_thresholds(CAR, j, single).thresholds_s
    assert r[0] < r[1]


def test_a_value_of_time_raises_every_threshold(cars) -> None:
    (single_0, r_0), (single_v, r_v) = cars[0.0], cars[0.5]
    assert single_v > single_0 + 1.0
    assert all(v > z + 0.5 for v, z in zip(r_v, r_0, strict=True))


def test_the_value_of_time_is_one_term_of_the_member_cost() -> None:
    base = closed_loop_terms(CAR, ClosedLoopJunction(**CAR_JUNCTION), [2.0, 6.0], k=1)
    priced = closed_loop_terms(
        CAR, ClosedLoopJunction(**CAR_JUNCTION, value_of_time_g_per_s=0.5), [2.0, 6.0], k=1
    )
    assert (base["time_cost_g"] == 0.0).all()
    assert np.allclose(priced["time_cost_g"], -0.5 * priced["time_gained_s"])
    assert np.allclose(priced["cost_g"], base["cost_g"] + priced["time_cost_g"])
