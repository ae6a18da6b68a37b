"""The closed-loop model of the threshold rule: kinematics by hand, the paper's ΔTC as its special case."""

from __future__ import annotations

import numpy as np
import pytest

from platoonopt.analysis.closed_loop import (
    ClosedLoopJunction,
    closed_loop_cost_g,
    closed_loop_member_cost_fn,
    closed_loop_terms,
    closed_loop_threshold,
    credited,
    cross_share,
    maneuver_distance_m,
    merge_dip_fuel_g,
    merge_dip_mps,
    platooned_distance_m,
    settled_gap_m,
    time_gained_s,
)
from platoonopt.analysis.increments import delta_tc_g, feasible_headway_s
from platoonopt.analysis.profile_fuel import FuelIntegrator, shortest_time_s
from platoonopt.errors import ConfigError
from platoonopt.fuel import FuelModel
from platoonopt.scenario.demand import ACC_HEADWAY_S, TRUCK_LENGTH_M, TRUCK_MIN_GAP_M, TRUCK_TAU_S

V0 = 13.4112  # 30 mph
CAP = 17.8816  # 40 mph
HDV = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
PC = FuelModel.from_sumo("HBEFA3/PC_G_EU4")


def test_maneuver_distance_by_hand_at_the_cap_and_below_it():
    # V0 10, V̂f 20, a = b = 1: ramps 300 m gain 300/10 − 20 = 10 s; each metre at 20 m/s gains 0.05 s
    assert maneuver_distance_m(15.0, 10.0, 20.0, 1.0, 1.0) == pytest.approx(400.0, rel=1e-12)
    assert maneuver_distance_m(10.0, 10.0, 20.0, 1.0, 1.0) == pytest.approx(300.0, rel=1e-12)
    # below the cap: peak 10 + w, w = sqrt(2·10·2.5/2) = 5, X = 2·5·25/2 = 125
    assert maneuver_distance_m(2.5, 10.0, 20.0, 1.0, 1.0) == pytest.approx(125.0, rel=1e-12)
    assert maneuver_distance_m(-3.0, 10.0, 20.0, 1.0, 1.0) == 0.0


@pytest.mark.parametrize("time_s", [0.5, 5.0, 16.0, 40.0])
def test_maneuver_distance_inverts_the_shortest_time(time_s):
    x = float(maneuver_distance_m(time_s, V0, CAP, 0.5, 1.0))
    assert x / V0 - shortest_time_s(x, V0, CAP, 0.5, 1.0) == pytest.approx(time_s, rel=1e-9)


def test_time_gained_and_platooned_distance_by_hand():
    assert time_gained_s(np.array([10.0, 3.0]), 2, 2.5).tolist() == [5.0, -2.0]
    got = platooned_distance_m(np.array([1000.0, 1300.0, 2500.0]), 1000.0, 1000.0)
    assert got.tolist() == [1000.0, 700.0, 0.0]


def test_met_followers_cost_the_papers_complete_delta_tc():
    j = ClosedLoopJunction(d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0)
    h_f = feasible_headway_s(1000.0, V0, CAP, gap_s=j.gap_s)
    h = np.linspace(0.0, h_f * 0.999, 40)
    terms = closed_loop_terms(HDV, j, h)
    want = delta_tc_g(h, HDV, 1000.0, 1000.0, V0, CAP, 0.1, gap_s=j.gap_s)
    np.testing.assert_allclose(terms["cost_g"], want, rtol=1e-10, atol=1e-10)
    assert (terms["platooned_m"] == 1000.0).all() and (terms["maneuver_m"] == 1000.0).all()


def test_chasers_close_after_the_junction_without_a_jump_at_the_meeting_limit():
    j = ClosedLoopJunction(d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0)
    h_f = feasible_headway_s(1000.0, V0, CAP, gap_s=j.gap_s)
    cost = closed_loop_member_cost_fn(HDV, j)
    below, above = cost(np.array([h_f - 1e-6, h_f + 1e-6]), 1)
    assert above == pytest.approx(below, abs=1e-3)
    # the paper's chaser forms no platoon: its ΔTC jumps up by more than η·θ·D2 at the limit
    paper = delta_tc_g(np.array([h_f + 1e-6]), HDV, 1000.0, 1000.0, V0, CAP, 0.1, gap_s=j.gap_s)[0]
    assert paper - above > 0.1 * HDV.theta_g_per_m(V0) * 1000.0
    terms = closed_loop_terms(HDV, j, [h_f + 10.0])
    assert 0.0 < terms["platooned_m"][0] < 1000.0


def test_each_second_gained_at_the_cap_saves_c0_for_a_heavy_truck():
    # HBEFA3 heavy-duty fuel at constant speed is c0 + c3·v: holding V̂f 1 m longer gains
    # 1/V0 − 1/V̂f seconds and changes the fuel by exactly −c0 per second gained
    assert HDV.coefficients_g_h[2] == HDV.coefficients_g_h[4] == HDV.coefficients_g_h[5] == 0.0
    j = ClosedLoopJunction(d1_m=1000.0, d2_m=5000.0, arrival_rate_vph=490.0)
    terms = closed_loop_terms(HDV, j, [32.5, 42.5])
    assert terms["time_gained_s"].diff()[1] == pytest.approx(10.0)
    assert terms["maneuver_g"].diff()[1] == pytest.approx(-HDV.c0 * 10.0 / 3600.0, rel=1e-7)
    assert terms["credit_g"].diff()[1] == pytest.approx(
        0.1 * HDV.theta_g_per_m(V0) * 10.0 / (1 / V0 - 1 / CAP), rel=1e-9
    )


def test_a_chase_still_open_at_the_end_of_d2_is_released_there():
    j = ClosedLoopJunction(d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0)
    terms = closed_loop_terms(HDV, j, [60.0, 70.0])
    assert terms["platooned_m"].tolist() == [0.0, 0.0]
    assert terms["cost_g"][0] == terms["cost_g"][1]
    d_b = (CAP**2 - V0**2) / 2.0
    assert terms["maneuver_m"][0] == pytest.approx(2000.0 + d_b, rel=1e-8)


def test_expected_cost_is_zero_without_threshold_and_chasing_pays_for_heavy_trucks():
    j = ClosedLoopJunction(d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0)
    assert closed_loop_cost_g(0.0, HDV, j) == 0.0
    assert closed_loop_cost_g(60.0, HDV, j) < closed_loop_cost_g(15.0, HDV, j) < 0.0
    res = closed_loop_threshold(HDV, j)
    assert res.case == "always" and res.optimal_threshold_s == pytest.approx(1000.0 / V0)
    assert res.expected_cost_g_per_vehicle == pytest.approx(closed_loop_cost_g(80.0, HDV, j))
    assert res.as_dict()["d2_m"] == 1000.0


def test_cars_above_their_economical_speed_get_an_interior_threshold():
    j = ClosedLoopJunction(
        d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0, v0_mps=25.0, v_cap_mps=33.0, gap_s=1.4
    )
    res = closed_loop_threshold(PC, j)
    assert res.case == "interior" and 0.0 < res.optimal_threshold_s < 10.0
    assert closed_loop_cost_g(20.0, PC, j) > 0.0  # chasing costs fuel when speed does


@pytest.mark.parametrize(
    ("field", "value"),
    [("d1_m", -1.0), ("arrival_rate_vph", 0.0), ("max_platoon_size", 2.5), ("v_cap_mps", 10.0)],
)
def test_bad_junction_inputs_name_the_field(field, value):
    kwargs = dict(d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0)
    kwargs[field] = value
    with pytest.raises(ConfigError, match=field):
        ClosedLoopJunction(**kwargs)


def test_settled_gaps_first_follower_at_the_acc_gap_the_others_inside_r2():
    # Behind the (non-CACC) platoon leader SUMO's CACC falls back to ACC: 1.0 s · V0.
    assert settled_gap_m(1, 13.41, 20.0) == pytest.approx(ACC_HEADWAY_S * 13.41)
    assert settled_gap_m(2, 13.41, 20.0) == pytest.approx(18.0)
    assert settled_gap_m(5, 25.0, 20.0) == pytest.approx(18.0)
    assert credited(1, 13.41, 20.0) and credited(2, 25.0, 20.0)
    assert not credited(1, 25.0, 20.0)  # 25 m > r2: a first follower at 25 m/s is never platooned


def test_a_first_follower_outside_r2_earns_no_credit_the_second_does():
    j = ClosedLoopJunction(
        d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0, v0_mps=25.0, v_cap_mps=29.0, gap_s=1.4
    )
    first, second = closed_loop_terms(PC, j, [5.0], k=1), closed_loop_terms(PC, j, [5.0], k=2)
    assert first["platooned_m"].iloc[0] == 0.0 and first["credit_g"].iloc[0] == 0.0
    assert second["platooned_m"].iloc[0] > 0.0 and second["credit_g"].iloc[0] < 0.0


def test_cross_share_of_two_approaches():
    assert cross_share([334.0, 156.0]) == pytest.approx(2 * 334 * 156 / 490**2)
    assert cross_share([490.0]) == 0.0
    assert cross_share([100.0, 100.0]) == pytest.approx(0.5)


def test_merge_dip_by_hand():
    # PC at 25 m/s, spacing 1.4 s: short by tau·V0 + minGap + length − 1.4·V0 = 25 + 2.5 + 16.5 − 35 = 9 m;
    # a = 0.5, b = 1 (α = 3): w = sqrt(2·9/3)
    short_m = TRUCK_TAU_S * 25.0 + TRUCK_MIN_GAP_M + TRUCK_LENGTH_M - 1.4 * 25.0
    assert merge_dip_mps(25.0, 1.4, 0.5, 1.0) == pytest.approx(np.sqrt(2.0 * short_m / 3.0))
    # The time a triangular dip of depth w loses is α·w²/(2·V0): it equals the shortfall / V0.
    w = merge_dip_mps(25.0, 1.4, 0.5, 1.0)
    assert 3.0 * w * w / (2 * 25.0) == pytest.approx(short_m / 25.0)
    # Heavy trucks at 30 mph with 2.5 s spacing merge cleanly.
    assert merge_dip_mps(V0, 2.5, 0.5, 1.0) == 0.0


def test_merge_dip_fuel_is_the_exact_integral_against_cruising():
    integ = FuelIntegrator(PC, 30.0)
    v0, w, a, b = 25.0, 3.0, 0.5, 1.0
    dt = 0.001
    down = np.arange(v0, v0 - w, -b * dt)
    up = np.arange(v0 - w, v0, a * dt)
    rate_g_s = np.concatenate([PC.rate_mg_s(down, -b), PC.rate_mg_s(up, a)]) / 1000.0
    road_m = float(np.sum(np.concatenate([down, up])) * dt)
    numeric_g = float(np.sum(rate_g_s) * dt) - float(PC.rate_mg_s(v0, 0.0)) / 1000.0 * road_m / v0
    assert merge_dip_fuel_g(integ, w, v0, a, b) == pytest.approx(numeric_g, rel=2e-3)
    assert merge_dip_fuel_g(integ, 0.0, v0, a, b) == 0.0


def test_merge_dips_raise_the_cost_only_where_spacing_is_short():
    kw = dict(d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0, v0_mps=25.0, v_cap_mps=29.0, gap_s=1.4)
    alone, mixed = ClosedLoopJunction(**kw), ClosedLoopJunction(**kw, cross_share=0.43)
    assert closed_loop_cost_g(5.0, PC, mixed) > closed_loop_cost_g(5.0, PC, alone)
    hdv = dict(d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=490.0)
    assert closed_loop_cost_g(15.0, HDV, ClosedLoopJunction(**hdv, cross_share=0.43)) == closed_loop_cost_g(
        15.0, HDV, ClosedLoopJunction(**hdv)
    )
