"""When the MPC keeps a junction's plan: tracks, keys and passages on synthetic states (no SUMO)."""

from __future__ import annotations

import numpy as np
import pytest

from platoonopt.controllers.base import DetectionEvent, Observation, VehicleState
from platoonopt.controllers.mpc import MpcController
from platoonopt.controllers.qp import FuelSurrogate, ProfileLimits, SpeedProfileQP
from platoonopt.controllers.replan import JunctionPlan, PlanKey, Track, profile_state
from platoonopt.fuel import FuelModel

from .test_mpc import PERIOD, Plant, Truck, context

V0 = 13.4112


def _profile():
    fuel = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
    limits = ProfileLimits(8.9, 17.88, 0.5, 1.0, 1.0)
    qp = SpeedProfileQP(FuelSurrogate.fit(fuel, limits), limits, 30)
    profile = qp.solve(600.0, 40.0, V0, V0)  # faster than V0: it speeds up, then slows to V0
    assert profile.ok
    return profile


def state(vid: str, dist_m: float, speed_mps: float) -> VehicleState:
    return VehicleState(vid, speed_mps, 0.0, "e", "J1", dist_m)


def test_a_profile_track_predicts_the_profile_s_own_positions_and_speeds() -> None:
    profile = _profile()
    track = Track("profile", 100.0, 600.0, V0, 140.0, None, profile)
    for k in (0, 7, 19, 30):
        dist, speed = track.predict(100.0 + float(profile.time_s[k]))
        assert dist == pytest.approx(600.0 - profile.position_m[k], abs=1e-9)
        assert speed == pytest.approx(profile.speed_mps[k], abs=1e-9)
    assert track.predict(140.0)[0] == pytest.approx(0.0, abs=1e-3)  # at the junction on time
    # between knots, position is the integral of the piecewise-linear speed
    tau = 0.5 * (profile.time_s[3] + profile.time_s[4])
    moved, _ = profile_state(profile, tau)
    fine = np.linspace(0.0, tau, 20001)
    assert moved == pytest.approx(
        np.trapezoid(np.interp(fine, profile.time_s, profile.speed_mps), fine), abs=1e-6
    )
    # a profile track commands the profile's speed one control period ahead
    assert track.speed_command_mps(110.0, 1.0) == pytest.approx(profile.speed_at(11.0))


def test_chase_and_cruise_tracks() -> None:
    chase = Track("chase", 0.0, 800.0, V0, 50.0, "a", target_mps=17.88, accel_mps2=0.5)
    ramp_s = (17.88 - V0) / 0.5
    dist, speed = chase.predict(4.0)
    assert speed == pytest.approx(V0 + 2.0)
    assert dist == pytest.approx(800.0 - (V0 * 4.0 + 0.5 * 0.5 * 16.0))
    dist, speed = chase.predict(ramp_s + 10.0)
    assert speed == pytest.approx(17.88)
    assert dist == pytest.approx(800.0 - (0.5 * (V0 + 17.88) * ramp_s + 17.88 * 10.0))
    cruise = Track("cruise", 10.0, 500.0, V0, 10.0 + 500.0 / V0)
    assert cruise.predict(20.0) == pytest.approx((500.0 - 10.0 * V0, V0))
    assert Track("hold", 0.0, 30.0, V0, 2.0).predict(1.0) is None


def _plan(tracks: dict[str, Track], anchor=None) -> JunctionPlan:
    ids = tuple(sorted(tracks))
    return JunctionPlan(
        PlanKey(ids, anchor, tuple(t.predecessor_id for _, t in sorted(tracks.items()))), 0.0, tracks
    )


def test_a_plan_holds_only_for_the_same_key_and_vehicles_within_tolerance() -> None:
    a = Track("cruise", 0.0, 900.0, V0, 900.0 / V0)
    b = Track("chase", 0.0, 1000.0, V0, 80.0, "a", target_mps=17.88, accel_mps2=0.5)
    plan = _plan({"a": a, "b": b})
    t = 5.0
    on = [state("a", *a.predict(t)), state("b", *b.predict(t))]
    assert plan.holds(plan.key, on, t, 2.0, 0.5)
    # 1.5 m and 0.4 m/s off: within; 2.5 m or 0.6 m/s off: re-plan
    da, va = a.predict(t)
    assert plan.holds(plan.key, [state("a", da + 1.5, va - 0.4), on[1]], t, 2.0, 0.5)
    assert not plan.holds(plan.key, [state("a", da + 2.5, va), on[1]], t, 2.0, 0.5)
    assert not plan.holds(plan.key, [state("a", da, va + 0.6), on[1]], t, 2.0, 0.5)
    assert [s.vehicle_id for s in plan.off_track([state("a", da + 2.5, va), on[1]], t, 2.0, 0.5)] == ["a"]
    # a new vehicle, another anchor or a changed link: re-plan
    for key in (
        PlanKey(("a", "b", "c"), None, (None, "a", None)),
        PlanKey(("a", "b"), ("z", 1.0, 0), (None, "a")),
        PlanKey(("a", "b"), None, (None, None)),
    ):
        assert not plan.holds(key, on, t, 2.0, 0.5)
    # zero tolerance: never kept; a plan with a member on the fallback rule: never kept
    assert not plan.holds(plan.key, on, t, 0.0, 0.5)
    assert not JunctionPlan(plan.key, 0.0, plan.tracks, reusable=False).holds(plan.key, on, t, 2.0, 0.5)


def test_an_on_time_passage_leaves_the_rest_of_the_plan_in_force() -> None:
    a = Track("cruise", 0.0, 100.0, V0, 100.0 / V0)
    b = Track("chase", 0.0, 400.0, V0, 28.0, "a", target_mps=17.88, accel_mps2=0.5)
    plan = _plan({"a": a, "b": b})
    anchor = ("a", a.arrival_s, 0)
    rest = plan.after_leaving({"b"}, {"a": a.arrival_s + 0.05}, anchor, 0.15)
    assert rest is not None and rest.key == PlanKey(("b",), anchor, ("a",)) and set(rest.tracks) == {"b"}
    assert plan.after_leaving({"b"}, {"a": a.arrival_s + 0.5}, anchor, 0.15) is None  # late: re-plan
    assert plan.after_leaving({"b"}, {"a": a.arrival_s}, ("z", 1.0, 0), 0.15) is None  # another anchor
    assert plan.after_leaving({"a", "b"}, {}, None, 0.15) is plan
    # a chaser is not held to a passage time: the slots behind it are absolute
    assert plan.after_leaving({"a"}, {"b": b.arrival_s + 3.0}, ("b", b.arrival_s + 3.0, 1), 0.15) is not None
    # leaving the zone without passing (an off-ramp): fine for b, whom nobody follows; not for a
    assert plan.after_leaving({"a"}, {}, None, 0.15) is not None
    assert plan.after_leaving({"b"}, {}, None, 0.15) is None


def test_same_slot_keeps_the_profile() -> None:
    profile = _profile()
    track = Track("profile", 0.0, 600.0, V0, 40.0, "a", profile)
    plan = _plan({"b": track})
    on = state("b", *track.predict(3.0))
    tol = (0.1, 2.0, 0.5)
    assert plan.kept_track(on, "a", 40.05, 3.0, tol) is track
    assert plan.kept_track(on, "a", 40.5, 3.0, tol) is None  # another slot
    assert plan.kept_track(on, None, 40.0, 3.0, tol) is None  # another predecessor
    assert plan.kept_track(state("b", on.dist_to_junction_m + 3.0, on.speed_mps), "a", 40.0, 3.0, tol) is None


def test_the_controller_keeps_plans_between_events_and_re_plans_on_a_detection() -> None:
    ctrl = MpcController(platoon_gap_s=1.0)
    ctrl.reset(context())
    plant = Plant([Truck("a", "main", 1.0), Truck("b", "ramp", 7.0)])
    plant.run(ctrl, 20.0)
    stats = ctrl.stats()
    # detections at 1 s and 7 s re-plan; between them and after, the plan is kept
    assert stats["plans_kept"] >= stats["decisions"] - 6
    pairings = stats["pairings"]
    # a third truck's detection re-plans the junction at once
    states = {s.vehicle_id: s for s in _plant_states(plant)}
    states["c"] = VehicleState("c", V0, 0.0, "e", "J1", 1000.0)
    det = DetectionEvent("c", "J1", "main", plant.time_s + PERIOD, V0, 1000.0, ("a", "m0"))
    ctrl.decide(Observation(plant.time_s + PERIOD, (det,), (), states))
    assert ctrl.stats()["pairings"] == pairings + 1


def _plant_states(plant: Plant) -> list[VehicleState]:
    return [
        VehicleState(t.vehicle_id, t.speed_mps, 0.0, "e", "J1", 1000.0 - t.pos_m, predecessor_id=t.pred)
        for t in plant.trucks
        if 0 <= t.pos_m < 1000.0
    ]


def test_kept_plans_drive_the_follower_to_its_slot_like_re_planning_every_period() -> None:
    out = {}
    for tol in (0.0, 2.0):
        ctrl = MpcController(platoon_gap_s=1.0, replan_tol_m=tol)
        ctrl.reset(context())
        plant = Plant([Truck("a", "main", 1.0), Truck("b", "ramp", 7.0)])
        plant.run(ctrl, 130.0)
        a, b = plant.trucks
        out[tol] = (b.passed_s - a.passed_s, ctrl.stats())
    assert out[2.0][0] == pytest.approx(1.0, abs=0.6)
    assert out[2.0][0] == pytest.approx(out[0.0][0], abs=0.3)
    assert out[0.0][1]["plans_kept"] == 0 and out[2.0][1]["plans_kept"] > 0
    assert out[2.0][1]["solves"] < out[0.0][1]["solves"]
    assert out[2.0][1]["pairings"] < out[0.0][1]["pairings"]


def test_replan_tolerances_are_validated() -> None:
    from platoonopt.errors import ConfigError

    with pytest.raises(ConfigError, match="replan_tol_m"):
        MpcController(replan_tol_m=-1.0)
    with pytest.raises(ConfigError, match="replan_tol_mps"):
        MpcController(replan_tol_mps=-0.1)
