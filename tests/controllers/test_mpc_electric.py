"""The MPC on the electric truck's battery energy, on synthetic observations (the point-mass plant)."""

from __future__ import annotations

import dataclasses

import pytest

from platoonopt.consumption import PlatoonEnergy
from platoonopt.controllers.base import JoinPlatoon, SetSpeed
from platoonopt.controllers.mpc import ELECTRIC_JOIN_GAP_S, ELECTRIC_MEMBER_MARGIN_WH, MpcController
from platoonopt.controllers.pairing import PairingSettings
from platoonopt.errors import ConfigError
from platoonopt.params import RunParams
from platoonopt.scenario.drafting import cost_model
from tests.controllers.test_mpc import V0, V_CAP, Plant, Truck, context, joins

ELECTRIC = cost_model(RunParams(powertrain="electric"))


def run_electric(trucks: list[Truck], d2_m: float, until_s: float = 150.0) -> tuple[MpcController, Plant]:
    ctrl = MpcController(platoon_gap_s=1.0)
    ctrl.reset(dataclasses.replace(context(d2_m), fuel_model=ELECTRIC))
    plant = Plant(trucks)
    plant.run(ctrl, until_s)
    return ctrl, plant


def test_the_pairing_prices_the_electric_truck_in_wh() -> None:
    assert isinstance(ELECTRIC, PlatoonEnergy)
    s = PairingSettings.for_junction(
        ELECTRIC, 1000.0, {}, gap_s=1.0, max_platoon_size=4, eta=0.1, v0_mps=V0, v_cap_mps=V_CAP
    )
    assert s.member_saving_g_per_m == ELECTRIC.platoon_saving_per_m(V0, 0.1, False)
    assert s.lead_saving_g_per_m > 0.0 and s.join_cost_g == ELECTRIC.join_cost(V0)
    assert s.chase_gain_g_per_m < 0.0  # energy per metre rises with speed


def test_no_pair_when_coordinating_costs_energy() -> None:
    # 3 s apart: cheap to catch up, but over D2 = 1 km drafting saves less than closing in costs
    ctrl, plant = run_electric([Truck("a", "main", 1.0), Truck("b", "ramp", 4.0)], d2_m=1000.0)
    saving_wh = 1000.0 * ELECTRIC.platoon_saving_per_m(V0, 0.1)
    assert saving_wh < ELECTRIC.join_cost(V0)
    assert joins(plant) == []
    assert all(not isinstance(c, SetSpeed) for _, cmds in plant.log for c in cmds)
    assert ctrl.stats()["solves"] == 0


def test_the_same_pair_platoons_over_a_long_road_and_joins_at_the_junction() -> None:
    ctrl, plant = run_electric([Truck("a", "main", 1.0), Truck("b", "ramp", 4.0)], d2_m=20000.0)
    a, b = plant.trucks
    assert joins(plant) == [("b", "a")]
    assert b.passed_s - a.passed_s == pytest.approx(ctrl.platoon_gap_s, abs=0.6)  # on the planned profiles
    # b was never told to follow a within ELECTRIC_JOIN_GAP_S of it: it joined when it passed the junction
    (joined_s,) = [t for t, cmds in plant.log for c in cmds if isinstance(c, JoinPlatoon)]
    assert b.passed_s <= joined_s < b.passed_s + 1.0
    assert ELECTRIC_JOIN_GAP_S * V0 < 150.0  # the executor's r1: joining earlier would hand b to CACC


def test_the_nlp_plans_on_the_smooth_battery_rate_and_beats_the_qp() -> None:
    from platoonopt.controllers.nlp import SpeedProfileNLP
    from platoonopt.controllers.qp import FuelSurrogate, ProfileLimits, SpeedProfileQP

    limits = ProfileLimits(0.5 * V0, V_CAP, 0.5, 1.0)
    qp = SpeedProfileQP(FuelSurrogate.fit(ELECTRIC, limits), limits, 30)
    nlp = SpeedProfileNLP(ELECTRIC, limits, 30)
    dist_m, duration_s = 600.0, 600.0 / V0 - 4.0  # gain 4 s over 600 m
    q = qp.solve(dist_m, duration_s, V0, V0, "b")
    n = nlp.solve(dist_m, duration_s, V0, V0, initial=q)
    assert q.ok and n.ok
    assert n.position_m[-1] == pytest.approx(dist_m, abs=1e-6) and n.speed_mps[-1] == pytest.approx(
        V0, abs=1e-6
    )
    assert n.fuel_g(ELECTRIC) <= q.fuel_g(ELECTRIC) + 1e-6  # Wh: the exact model, not the surrogate


def run_failing(fallback_joins: bool | None) -> tuple[MpcController, Plant]:
    # a jerk limit no catch-up can meet and no late joins: every QP fails, the fallback steers
    kw = dict(jerk_mps3=1e-6, late_join_s=0.0, fallback_joins=fallback_joins)
    ctrl = MpcController(platoon_gap_s=1.0, **kw)
    ctrl.reset(dataclasses.replace(context(20000.0), fuel_model=ELECTRIC))
    plant = Plant([Truck("a", "main", 1.0), Truck("b", "ramp", 7.0)])
    plant.run(ctrl, 150.0)
    return ctrl, plant


def test_a_failed_solve_in_wh_falls_back_to_no_coordination() -> None:
    ctrl, plant = run_failing(None)
    stats = ctrl.stats()
    assert stats["failures"] > 0 and stats["fallbacks"] >= stats["failures"]
    assert joins(plant) == []  # the threshold rule (r = 10 s > 6 s) would have paired them
    assert max(t.max_speed_mps for t in plant.trucks) < V0 + 0.1  # no chase at up to V̂f
    assert all(t.passed_s is not None for t in plant.trucks)


def test_the_threshold_fallback_can_still_be_asked_for_in_wh() -> None:
    ctrl, plant = run_failing(True)
    assert ctrl.stats()["failures"] > 0
    assert joins(plant)[0] == ("b", "a")
    assert plant.trucks[1].max_speed_mps > V0 + 0.5


def test_fallback_joins_is_checked() -> None:
    with pytest.raises(ConfigError, match="fallback_joins"):
        MpcController(fallback_joins="maybe")  # type: ignore[arg-type]


def three_in_a_row(member_margin_g: float) -> list[int]:
    from platoonopt.controllers.maneuver import ManeuverLimits, arrival_table
    from platoonopt.controllers.pairing import PairingVehicle, solve_pairing

    limits = ManeuverLimits(0.66 * V0, V_CAP, 0.5, 1.0, V0)
    s = PairingSettings.for_junction(
        ELECTRIC, 5000.0, {"m0": 0.0}, gap_s=1.0, max_platoon_size=4, eta=0.1, v0_mps=V0, v_cap_mps=V_CAP,
        member_margin_g=member_margin_g,
    )  # fmt: skip
    # detected 1 s apart at 1 km: each passes at its slot with no maneuver (ΔF1 = 0)
    vehicles = [
        PairingVehicle(f"v{i}", arrival_table(1000.0 - V0 * (2.0 - i), V0, limits, ELECTRIC), ("a", "m0"))
        for i in range(3)
    ]
    return [len(p.vehicle_ids) for p in solve_pairing(2.0, vehicles, s).platoons]


def test_the_member_margin_refuses_a_marginal_join_behind_a_follower() -> None:
    member_wh = 5000.0 * ELECTRIC.platoon_saving_per_m(V0, 0.1, False) - ELECTRIC.join_cost(V0)
    assert 0.0 < member_wh < ELECTRIC_MEMBER_MARGIN_WH  # the second follower's predicted saving (Wh)
    assert three_in_a_row(0.0) == [3]  # the plain model takes it
    assert sorted(three_in_a_row(ELECTRIC_MEMBER_MARGIN_WH)) == [1, 2]  # a pair still forms
    assert three_in_a_row(member_wh - 1.0) == [3]  # a margin below the predicted saving keeps it


def test_the_margin_is_the_electric_default_only() -> None:
    from tests.controllers.test_mpc import context as fuel_context

    electric, fuel = MpcController(), MpcController()
    electric.reset(dataclasses.replace(context(5000.0), fuel_model=ELECTRIC))
    fuel.reset(fuel_context(5000.0))
    assert electric._settings["J1"].member_margin_g == ELECTRIC_MEMBER_MARGIN_WH
    assert fuel._settings["J1"].member_margin_g == 0.0
    with pytest.raises(ConfigError, match="member_margin_wh"):
        MpcController(member_margin_wh=-1.0)
