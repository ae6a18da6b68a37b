"""The analytic model on the electric truck: ΔF1, ΔF2, the closed loop and r*, checked in closed form."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import quad

from platoonopt.analysis.closed_loop import (
    ClosedLoopJunction,
    closed_loop_member_cost_fn,
    closed_loop_threshold,
)
from platoonopt.analysis.profile import catch_up_profile
from platoonopt.analysis.profile_fuel import FuelIntegrator
from platoonopt.analysis.threshold import delta_f1_g, delta_f2_g, delta_tc_g, optimal_threshold
from platoonopt.consumption import CostModel, PlatoonEnergy, in_cost_unit
from platoonopt.energy import EnergyModel, drag_reduction
from platoonopt.errors import ConfigError
from platoonopt.fuel import FuelModel
from platoonopt.params import RunParams
from platoonopt.scenario.demand import CACC_GAP_FRACTION
from platoonopt.scenario.drafting import cacc_bumper_gap_m, cost_model
from platoonopt.sumo.cacc import CACC_CLOSING_MARGIN_MPS

P = RunParams(powertrain="electric")
TRUCK = EnergyModel.electric_truck()
MODEL = PlatoonEnergy(TRUCK, cacc_bumper_gap_m(P.r2_m))
V0, CAP, A, B = P.v0_mps, P.v_cap_mps, P.accel_mps2, P.decel_mps2


def _rate_wh_s(v: float, a: float) -> float:
    return float(TRUCK.rate_wh_s(v, a))


def test_the_run_parameters_choose_the_cost_model() -> None:
    electric = cost_model(P)
    assert isinstance(electric, PlatoonEnergy) and isinstance(electric, CostModel)
    assert electric.cost_unit == "Wh" and electric.model == TRUCK
    assert electric.gap_m == CACC_GAP_FRACTION * P.r2_m + 2.5 == 20.5
    assert electric.join_excursion_mps == CACC_CLOSING_MARGIN_MPS
    fuel = cost_model(RunParams())
    assert isinstance(fuel, FuelModel) and fuel.cost_unit == "g"


def test_the_fuel_model_s_protocol_is_its_own_rates() -> None:
    fuel = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
    v, a = np.linspace(1.0, 20.0, 7), np.linspace(-1.0, 1.0, 7)
    assert np.array_equal(fuel.cost_rate_milli_s(v, a), fuel.rate_mg_s(v, a))
    assert np.array_equal(fuel.cost_per_m(v), fuel.fuel_per_m_g(v))
    assert fuel.profile_cost(v, 0.5) == fuel.profile_fuel_g(v, 0.5)
    assert fuel.platoon_saving_per_m(V0, 0.1) == 0.1 * fuel.theta_g_per_m(V0)
    assert fuel.join_cost(V0) == 0.0


def test_delta_f2_per_metre_is_the_drafting_saving_at_the_gap() -> None:
    gap = MODEL.gap_m
    solo = float(TRUCK.energy_per_m_wh(V0))
    follower = solo - float(TRUCK.drafting(float(drag_reduction("follower", gap))).energy_per_m_wh(V0))
    leader = solo - float(TRUCK.drafting(float(drag_reduction("leader", gap))).energy_per_m_wh(V0))
    # Cd·(1 − r) only scales the drag term: the saving is r·½ρ·A·Cd·V0² / η_p per metre, in Wh
    drag_wh_per_m = 0.5 * 1.2041 * TRUCK.front_area_m2 * TRUCK.air_drag_coefficient * V0**2 / 3600.0
    expect = (MODEL.follower_reduction + MODEL.leader_reduction) * drag_wh_per_m / TRUCK.propulsion_efficiency
    assert follower + leader == pytest.approx(expect, rel=1e-12)
    for d2_m, eta in ((1000.0, 0.1), (5000.0, 0.0)):  # η is not used
        assert delta_f2_g(MODEL, d2_m, V0, eta) == pytest.approx(-(follower + leader) * d2_m, rel=1e-12)
    assert MODEL.platoon_saving_per_m(V0, 0.1, first_follower=False) == pytest.approx(follower, rel=1e-12)


@pytest.mark.parametrize("h_s", [0.5, 4.0, 12.0])
def test_delta_f1_is_the_exact_integral_of_the_energy_rate_over_the_profile(h_s: float) -> None:
    d1_m = 1000.0
    prof = catch_up_profile(d1_m, d1_m / V0 - h_s, V0, V0, A, B, CAP)
    assert prof.feasible
    p1 = quad(lambda t: _rate_wh_s(V0 + prof.accel1_mps2 * t, prof.accel1_mps2), 0, prof.phase1_s)[0]
    v3 = prof.cruise_speed_mps
    p3 = quad(lambda t: _rate_wh_s(v3 + prof.accel3_mps2 * t, prof.accel3_mps2), 0, prof.phase3_s, limit=200)[
        0
    ]
    total = p1 + _rate_wh_s(v3, 0.0) * prof.cruise_s + p3
    expect = total - _rate_wh_s(V0, 0.0) * d1_m / V0
    got = delta_f1_g(h_s, MODEL, d1_m, V0, CAP, accel_mps2=A, decel_mps2=B)
    assert got == pytest.approx(expect, rel=1e-9, abs=1e-9)
    assert delta_tc_g(h_s, MODEL, d1_m, 1000.0, V0, CAP, 0.1, accel_mps2=A, decel_mps2=B) == pytest.approx(
        got + delta_f2_g(MODEL, 1000.0, V0, 0.1), rel=1e-12
    )


def test_the_integrator_splits_at_the_switch_to_recuperation() -> None:
    integ = FuelIntegrator(MODEL, CAP * 1.01 + 0.1)
    (kink,) = MODEL.wheel_power_kinks_mps(-0.07)
    assert 0.0 < kink < CAP  # braking at 0.07 m/s² recuperates below this speed, drives above it
    got = float(integ.phase_g(CAP, 1.0, -0.07))
    expect = quad(lambda v: _rate_wh_s(v, -0.07), 1.0, CAP, points=[kink])[0] / 0.07
    assert got == pytest.approx(expect, rel=1e-12)


def test_the_closed_loop_cost_of_a_met_follower_is_the_pair_delta_tc() -> None:
    junction = ClosedLoopJunction.from_params(P, d1_m=1000.0, d2_m=1000.0, arrival_rate_vph=300.0)
    cost = closed_loop_member_cost_fn(MODEL, junction)
    h = np.array([1.0, 3.0])
    pair = delta_tc_g(
        h + P.platoon_gap_s,
        MODEL,
        1000.0,
        1000.0,
        V0,
        CAP,
        P.eta,
        accel_mps2=A,
        decel_mps2=B,
        gap_s=P.platoon_gap_s,
    )
    assert cost(h + P.platoon_gap_s, 1) == pytest.approx(pair, rel=1e-9)
    # a second follower earns no leader saving
    second = cost(h + 2 * P.platoon_gap_s, 2) - cost(h + P.platoon_gap_s, 1)
    leader_m = MODEL.drafting_saving_wh_per_m(V0, "leader") * 1000.0
    assert second == pytest.approx(np.full(2, leader_m), rel=1e-9)


def test_longer_platooned_roads_raise_the_threshold() -> None:
    r = []
    for d2_m in (1000.0, 5000.0):
        junction = ClosedLoopJunction.from_params(P, d1_m=1000.0, d2_m=d2_m, arrival_rate_vph=490.0)
        res = closed_loop_threshold(MODEL, junction)
        assert res.case == "interior" and res.emission_class == "Energy/unknown"
        r.append(res.optimal_threshold_s)
    assert 0.0 < r[0] < r[1] < 10.0


def test_the_paper_variant_needs_the_hbefa_polynomial() -> None:
    with pytest.raises(ConfigError, match="variant"):
        optimal_threshold(MODEL, 1000.0, 1000.0, variant="paper")


def test_join_cost_is_the_recuperation_loss_of_the_closing_excursion() -> None:
    m = TRUCK.mass_kg + TRUCK.rotating_mass_kg
    wheel_j = 0.5 * m * ((V0 + 1.0) ** 2 - V0**2)
    assert MODEL.join_cost(V0) == pytest.approx(wheel_j * (1 / 0.88 - 0.7) / 3600.0, rel=1e-12)
    assert dataclasses.replace(MODEL, join_excursion_mps=0.0).join_cost(V0) == 0.0


def test_smooth_rate_approaches_the_exact_rate() -> None:
    v, a = np.linspace(5.0, CAP, 9), np.linspace(-1.0, 0.5, 9)
    exact = MODEL.cost_rate_milli_s(v, a)
    assert np.allclose(MODEL.smooth_rate_milli_s(v, a, 1e-6), exact, rtol=1e-9, atol=1e-6)


def test_keys_in_grams_are_renamed_for_watt_hours() -> None:
    values = {
        "delta_f1_g": 1.0,
        "gap_s": 2.0,
        "table": [{"delta_tc_g": 3.0}],
        "expected_cost_g_per_vehicle": 4,
    }
    assert in_cost_unit(values, "Wh") == {
        "delta_f1_wh": 1.0,
        "gap_s": 2.0,
        "table": [{"delta_tc_wh": 3.0}],
        "expected_cost_wh_per_vehicle": 4,
    }
    assert in_cost_unit(values, "g") == values
