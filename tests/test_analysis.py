"""The analytic model: V_f, h_max, ΔF1 (paper / complete), ΔF2, ΔTC and the optimal threshold."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from platoonopt.analysis import (
    catch_up_profile,
    catch_up_speed_mps,
    delta_f1_g,
    delta_f2_g,
    delta_tc_g,
    expected_cost_g,
    feasible_headway_s,
    max_headway_s,
    optimal_threshold,
    threshold_table,
)
from platoonopt.errors import ConfigError
from platoonopt.fuel import FuelModel
from platoonopt.profile import FuelIntegrator

V0 = 13.4112  # 30 mph
CAP = 17.8816  # 40 mph
HDV = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
PC = FuelModel.from_sumo("HBEFA3/PC_G_EU4")


def printed_delta_f1_g(fm: FuelModel, h: float, d1: float, v0: float, cap: float) -> float:
    """The paper's printed ΔF1, term by term, converted from g/h·s to g."""
    v_f = min(d1 / (d1 / v0 - h), cap)
    s_f, s_0 = d1 / v_f, d1 / v0
    return (s_f * (fm.c3 * v_f + fm.c4 * v_f**2 + fm.c5 * v_f**3)
            - s_0 * (fm.c3 * v0 + fm.c4 * v0**2 + fm.c5 * v0**3)) / 3600.0


# ---------------------------------------------------------------------- kinematics
@given(d1=st.floats(1.0, 5000.0), v0=st.floats(0.5, 60.0))
def test_catch_up_speed_at_zero_headway_is_v0(d1, v0):
    assert catch_up_speed_mps(0.0, d1, v0) == pytest.approx(v0, rel=1e-12)


def test_catch_up_speed_and_h_max():
    assert catch_up_speed_mps(10.0, 1000.0, 10.0) == pytest.approx(1000.0 / 90.0)
    np.testing.assert_allclose(catch_up_speed_mps(np.array([0.0, 50.0]), 1000.0, 10.0), [10.0, 20.0])
    assert math.isinf(catch_up_speed_mps(100.0, 1000.0, 10.0))
    assert max_headway_s(1000.0, 10.0, 20.0) == pytest.approx(50.0)
    assert catch_up_speed_mps(max_headway_s(1000.0, V0, CAP), 1000.0, V0) == pytest.approx(CAP)


def test_complete_feasible_limit_accounts_for_speed_changes():
    t_min = 1000.0 / CAP + (CAP - V0) ** 2 * (1 / (2 * 0.5) + 1 / (2 * 1.0)) / CAP
    hf = feasible_headway_s(1000.0, V0, CAP, variant="complete", accel_mps2=0.5, decel_mps2=1.0)
    assert hf == pytest.approx(1000.0 / V0 - t_min, rel=1e-12)
    assert hf < max_headway_s(1000.0, V0, CAP)
    assert feasible_headway_s(1000.0, V0, CAP, variant="complete", gap_s=1.0) == pytest.approx(hf + 1.0)
    assert feasible_headway_s(1000.0, V0, CAP, variant="paper") == max_headway_s(1000.0, V0, CAP)


# ---------------------------------------------------------------------- ΔF1 paper
@pytest.mark.parametrize("fm", [HDV, PC], ids=["HDV_D_EU6", "PC_G_EU4"])
def test_paper_delta_f1_is_the_printed_equation(fm):
    h = np.linspace(0.0, 25.0, 51)
    got = delta_f1_g(h, fm, 1000.0, V0, CAP, variant="paper")
    want = [printed_delta_f1_g(fm, x, 1000.0, V0, CAP) for x in h]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


def test_paper_delta_f1_vanishes_without_quadratic_terms():
    # HDV_D_EU6 has c4 = c5 = 0: s_f·c3·V_f = c3·D1 = s_0·c3·V0, so the printed ΔF1 is exactly 0.
    assert HDV.c4 == 0 and HDV.c5 == 0
    assert np.all(delta_f1_g(np.linspace(0, 30, 61), HDV, 1000.0, V0, CAP, variant="paper") == 0.0)


def test_paper_delta_f1_closed_form_for_pc():
    h = 10.0
    v_f = 1000.0 / (1000.0 / V0 - h)
    want = 1000.0 * PC.c4 * (v_f - V0) / 3600.0
    assert delta_f1_g(h, PC, 1000.0, V0, CAP, variant="paper") == pytest.approx(want, rel=1e-12)


@settings(max_examples=150, deadline=None)
@given(
    c3=st.floats(-200.0, 800.0),
    c4=st.floats(0.0, 20.0),
    c5=st.floats(0.0, 1.0),
    d1=st.floats(100.0, 3000.0),
    v0=st.floats(5.0, 25.0),
    dv=st.floats(0.5, 10.0),
)
def test_paper_delta_f1_non_decreasing_in_h_when_c4_c5_nonnegative(c3, c4, c5, d1, v0, dv):
    fm = FuelModel("HBEFA3/test", 3000.0, 300.0, 0.0, c3, c4, c5)
    h = np.linspace(0.0, d1 / v0 * (1 - 1e-9), 400)  # up to the leader-past limit D1/V0
    f1 = delta_f1_g(h, fm, d1, v0, v0 + dv, variant="paper")
    assert np.all(np.diff(f1) >= -1e-9 * max(1.0, float(np.max(np.abs(f1)))))


def test_beyond_h_max_the_follower_chases_and_no_platoon_forms():
    hm = max_headway_s(1000.0, V0, CAP)
    f2 = delta_f2_g(PC, 1000.0, V0, 0.1)
    for variant in ("paper", "complete"):
        hf = feasible_headway_s(1000.0, V0, CAP, variant=variant)
        inside, beyond = hf - 1e-6, 0.5 * (hm + 1000.0 / V0)
        tc_in = delta_tc_g(inside, PC, 1000.0, 1000.0, V0, CAP, 0.1, variant=variant)
        f1_in = delta_f1_g(inside, PC, 1000.0, V0, CAP, variant=variant)
        assert tc_in == pytest.approx(f1_in + f2)
        tc_out = delta_tc_g(beyond, PC, 1000.0, 1000.0, V0, CAP, 0.1, variant=variant)
        assert tc_out == delta_f1_g(beyond, PC, 1000.0, V0, CAP, variant=variant) > 0
    # the chase is the same wherever it happens
    a = delta_f1_g(np.array([hm + 1.0, hm + 20.0]), PC, 1000.0, V0, CAP, variant="paper")
    assert a[0] == a[1] == pytest.approx(printed_delta_f1_g(PC, hm, 1000.0, V0, CAP))


def test_leader_past_the_junction_changes_nothing():
    h = np.array([1000.0 / V0, 1000.0 / V0 + 5.0])
    for variant in ("paper", "complete"):
        assert np.all(delta_f1_g(h, PC, 1000.0, V0, CAP, variant=variant) == 0.0)
        assert np.all(delta_tc_g(h, PC, 1000.0, 1000.0, V0, CAP, 0.1, variant=variant) == 0.0)


# ---------------------------------------------------------------------- ΔF1 complete
@pytest.mark.parametrize("fm", [HDV, PC], ids=["HDV_D_EU6", "PC_G_EU4"])
@pytest.mark.parametrize("h", [0.0, 0.5, 5.0, 12.0, 16.5])
@pytest.mark.parametrize("gap", [0.0, 1.0])
def test_complete_delta_f1_is_the_profile_fuel_minus_cruising(fm, h, gap):
    t = 1000.0 / V0 - h + gap
    profile = catch_up_profile(1000.0, t, V0, V0, 0.5, 1.0, CAP)
    assert profile.feasible
    base_g = float(fm.rate_mg_s(V0, 0.0)) * 1000.0 / V0 / 1000.0
    want = FuelIntegrator(fm, 20.0).profile_g(profile) - base_g
    got = delta_f1_g(h, fm, 1000.0, V0, CAP, variant="complete", gap_s=gap)
    assert got == pytest.approx(want, rel=1e-9, abs=1e-9)
    # and against a SUMO-style time series at 1 ms
    _, v = profile.sample(0.001)
    assert got == pytest.approx(fm.profile_fuel_g(v, 0.001) - base_g, abs=0.05)


def test_complete_delta_f1_keeps_c0_and_the_coasting_cut():
    # Zero headway and gap: the follower just cruises at V0.
    assert delta_f1_g(0.0, HDV, 1000.0, V0, CAP, variant="complete") == pytest.approx(0.0, abs=1e-9)
    # HDV fuel per metre c0/v + c3 falls with speed and braking at 1 m/s² is free (coasting cut):
    # arriving earlier saves fuel in the zone, unlike the paper's ΔF1 of exactly 0.
    assert delta_f1_g(10.0, HDV, 1000.0, V0, CAP, variant="complete") < -5.0
    # Waiting for a gap behind a simultaneous leader means slowing down: more time, more fuel.
    assert delta_f1_g(0.0, HDV, 1000.0, V0, CAP, variant="complete", gap_s=1.0) > 0


def test_delta_f2_is_eta_theta_d2():
    theta = (HDV.c0 + HDV.c3 * V0) / 3.6 / V0 / 1000.0  # g/m
    assert delta_f2_g(HDV, 5000.0, V0, 0.1) == pytest.approx(-0.1 * theta * 5000.0, rel=1e-12)
    assert delta_f2_g(HDV, 5000.0, V0, 0.0) == 0.0


# ---------------------------------------------------------------------- threshold
def test_break_even_threshold_for_pc_paper_is_the_closed_form_root():
    eta, d1, d2 = 0.1, 1000.0, 1000.0
    theta = PC.theta_g_per_m(V0)
    v_f = V0 + 3600.0 * eta * theta * d2 / (d1 * PC.c4)  # D1·c4·(V_f − V0)/3600 = η·θ·D2
    want = d1 / V0 - d1 / v_f
    res = optimal_threshold(PC, d1, d2, V0, CAP, eta, "paper")
    assert res.case == res.break_even_case == "interior"
    assert res.break_even_s == pytest.approx(want, abs=1e-9)
    assert res.optimal_threshold_s == res.break_even_s
    tc = delta_tc_g(res.break_even_s, PC, d1, d2, V0, CAP, eta, variant="paper")
    assert tc == pytest.approx(0, abs=1e-9)


def test_a_tiny_saving_at_zero_headway_gives_a_tiny_interior_break_even():
    # ΔTC(0) = −ηθD2 < 0 by a few ng: coordinating pays below a break-even of about 1e-7 s, and
    # r* = 0 ("never") would be wrong. Closed form as in the paper-variant test above.
    fm = FuelModel("HBEFA3/test", 3000.0, 300.0, 0.0, -150.0, 1.0, 0.0)
    eta, d1, d2 = 1e-9, 1000.0, 200.0
    v_f = V0 + 3600.0 * eta * fm.theta_g_per_m(V0) * d2 / (d1 * fm.c4)
    want = d1 / V0 - d1 / v_f
    res = optimal_threshold(fm, d1, d2, V0, CAP, eta, "paper")
    assert 0.0 < want < 1e-6
    assert res.break_even_case == "interior"
    assert res.break_even_s == pytest.approx(want, rel=1e-5)
    rare = optimal_threshold(fm, d1, d2, V0, CAP, eta, "paper", arrival_rate_vph=0.01)
    assert rare.case == "interior" and rare.optimal_threshold_s == pytest.approx(want, rel=1e-3)
    # a break-even below the resolution (here about 1e-298 s) is reported as 0 in both modes
    for rate in (None, 0.01):
        res = optimal_threshold(fm, d1, d2, V0, CAP, 1e-300, "paper", arrival_rate_vph=rate)
        assert (res.optimal_threshold_s, res.case) == (0.0, "never")


def test_degenerate_cases():
    # Paper variant, c4 = c5 = 0: ΔF1 = 0, ΔTC = −ηθD2 < 0 for every meeting headway.
    res = optimal_threshold(HDV, 1000.0, 1000.0, V0, CAP, 0.1, "paper")
    assert res.case == "always" and res.optimal_threshold_s == pytest.approx(res.h_max_s)
    # No drag saving: ΔTC = ΔF1 >= 0, never coordinate.
    assert optimal_threshold(PC, 1000.0, 1000.0, V0, CAP, 0.0, "paper").case == "never"
    # Complete variant, HDV: catching up saves fuel even in the zone; coordinate up to the feasible limit.
    res = optimal_threshold(HDV, 1000.0, 1000.0, V0, CAP, 0.1, "complete")
    assert res.case == "always" and res.optimal_threshold_s == pytest.approx(res.feasible_headway_s)
    # Complete variant, PC above its most economical speed sqrt(c0/c4) ≈ 18.3 m/s: an interior optimum.
    res = optimal_threshold(PC, 1000.0, 1000.0, 25.0, 33.0, 0.1, "complete")
    assert res.case == "interior"
    assert delta_tc_g(res.break_even_s, PC, 1000.0, 1000.0, 25.0, 33.0, 0.1) == pytest.approx(0.0, abs=1e-7)


@settings(max_examples=60, deadline=None)
@given(
    c4=st.floats(1.0, 20.0),
    eta=st.floats(0.01, 0.3),
    d1=st.floats(300.0, 3000.0),
    d2=st.floats(100.0, 10000.0),
    variant=st.sampled_from(["paper", "complete"]),
    v0=st.floats(18.0, 28.0),
)
def test_delta_tc_vanishes_at_an_interior_break_even(c4, eta, d1, d2, variant, v0):
    fm = FuelModel("HBEFA3/test", 3000.0, 300.0, 0.0, -150.0, c4, 0.0)
    res = optimal_threshold(fm, d1, d2, v0, v0 + 6.0, eta, variant)
    assert 0.0 <= res.break_even_s <= res.feasible_headway_s
    if res.break_even_case == "interior":
        tc = delta_tc_g(res.break_even_s, fm, d1, d2, v0, v0 + 6.0, eta, variant=variant)
        assert tc == pytest.approx(0.0, abs=1e-7 * max(1.0, abs(res.delta_f2_g)))


@pytest.mark.parametrize("variant", ["paper", "complete"])
def test_poisson_mode_tends_to_break_even_as_arrivals_thin(variant):
    v0, cap = (V0, CAP) if variant == "paper" else (25.0, 33.0)
    r_star = optimal_threshold(PC, 1000.0, 1000.0, v0, cap, 0.1, variant).break_even_s
    errors = [abs(optimal_threshold(PC, 1000.0, 1000.0, v0, cap, 0.1, variant, arrival_rate_vph=lam)
                  .optimal_threshold_s - r_star) for lam in (100.0, 10.0, 1.0, 0.1)]
    assert errors[-1] < 0.01
    assert all(b <= a + 1e-6 for a, b in zip(errors, errors[1:], strict=False))
    assert errors[0] > 0.1  # chains matter at 100 CAVs/h


def test_poisson_expected_cost_matches_a_seeded_monte_carlo():
    """Simulate the chain rule directly: i.i.d. exponential headways, members target the platoon leader."""
    r, lam_vph, size_max = 8.0, 300.0, 4
    kw = dict(variant="paper")
    exact = expected_cost_g(r, PC, 1000.0, 1000.0, V0, CAP, 0.1, lam_vph, max_platoon_size=size_max, **kw)
    rng = np.random.default_rng(12345)
    n = 400_000
    headways = rng.exponential(3600.0 / lam_vph, n)
    cost = np.zeros(n)
    member, since_leader = 0, 0.0
    members_s, members_k, idx = [], [], []
    for i, h in enumerate(headways):
        if h < r and member + 1 < size_max:
            member += 1
            since_leader += h
            members_s.append(since_leader)
            members_k.append(member)
            idx.append(i)
        else:
            member, since_leader = 0, 0.0
    s, k = np.array(members_s), np.array(members_k)
    for kk in range(1, size_max):
        sel = k == kk
        # A chain member's cost is the pair ΔTC at its total headway behind the leader; past D1/V0 it
        # chases (the pair's leader-past rule does not apply to a member whose predecessor is not past).
        s_eff = np.minimum(s[sel], 1000.0 / V0 - 1e-9)
        cost[np.array(idx)[sel]] = delta_tc_g(s_eff, PC, 1000.0, 1000.0, V0, CAP, 0.1, **kw)
    mc = cost.mean()
    stderr = cost.std() / math.sqrt(n)
    assert abs(mc - exact) < 4 * stderr + 1e-4 * abs(exact)


def test_result_carries_every_input_and_serializes():
    res = optimal_threshold(PC, 1000.0, 5000.0, V0, CAP, 0.1, "complete", 0.5, 1.0, arrival_rate_vph=50.0,
                            gap_s=1.0)
    d = res.as_dict()
    for key in ("optimal_threshold_s", "h_max_s", "variant", "case", "emission_class", "d1_m", "d2_m",
                "v0_mps", "v_cap_mps", "eta", "accel_mps2", "decel_mps2", "gap_s", "arrival_rate_vph",
                "max_platoon_size"):
        assert key in d
    assert d["emission_class"] == "HBEFA3/PC_G_EU4" and d["gap_s"] == 1.0
    assert res.expected_cost_g_per_vehicle is not None and res.expected_cost_g_per_vehicle < 0


def test_table_columns_add_up():
    df = threshold_table(np.arange(0, 22, 2.0), PC, 1000.0, 1000.0, V0, CAP, 0.1)
    assert list(df.columns) == ["headway_s", "catch_up_speed_mps", "meets", "delta_f1_g", "delta_f2_g",
                                "delta_tc_g"]
    np.testing.assert_allclose(df.delta_f1_g + df.delta_f2_g, df.delta_tc_g)
    assert df.meets.iloc[0] and not df.meets.iloc[-1]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(d1_m=-5.0), "d1_m"),
        (dict(d2_m=0.0), "d2_m"),
        (dict(v_cap_mps=V0), "v_cap_mps"),
        (dict(eta=1.0), "eta"),
        (dict(eta=-0.1), "eta"),
        (dict(variant="exact"), "variant"),
        (dict(arrival_rate_vph=0.0), "arrival_rate_vph"),
        (dict(accel_mps2=0.0), "accel_mps2"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    args = dict(fuel_model=PC, d1_m=1000.0, d2_m=1000.0, v0_mps=V0, v_cap_mps=CAP, eta=0.1, variant="paper")
    args.update(kwargs)
    with pytest.raises(ConfigError) as err:
        optimal_threshold(**args)
    assert err.value.field == field
    with pytest.raises(ConfigError, match="h_s"):
        delta_f1_g(-1.0, PC, 1000.0, V0, CAP)


@settings(max_examples=25, deadline=None)
@given(
    c4=st.floats(1.0, 20.0),
    eta=st.floats(0.0, 0.3),
    d2=st.floats(200.0, 8000.0),
)
def test_poisson_optimum_tends_to_the_break_even_for_rare_arrivals(c4, eta, d2):
    fm = FuelModel("HBEFA3/test", 3000.0, 300.0, 0.0, -150.0, c4, 0.0)
    pair = optimal_threshold(fm, 1000.0, d2, V0, CAP, eta, "paper")
    rare = optimal_threshold(fm, 1000.0, d2, V0, CAP, eta, "paper", arrival_rate_vph=0.01)
    assert rare.optimal_threshold_s == pytest.approx(pair.break_even_s, abs=0.01)
    assert rare.case == pair.break_even_case
