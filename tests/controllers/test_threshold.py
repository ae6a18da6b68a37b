"""The paper's threshold policy on synthetic observations (no SUMO)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import pytest

from platoonopt.analysis.profile import CatchUpPlanner, catch_up_profile
from platoonopt.analysis.threshold import max_headway_s
from platoonopt.controllers.base import (
    ControlContext,
    DetectionEvent,
    JoinPlatoon,
    JunctionInfo,
    JunctionPassage,
    LeavePlatoon,
    Observation,
    ReleaseSpeed,
    SetSpeed,
    VehicleState,
    make_controller,
)
from platoonopt.controllers.threshold import ThresholdController
from platoonopt.errors import ConfigError

V0 = 13.4112
CAP = 17.8816
D1 = 1000.0
D2 = 1000.0
T0 = D1 / V0


def context(thresholds=(("J1", 10.0),), control_period_s=1.0) -> ControlContext:
    return ControlContext(
        junctions=tuple(JunctionInfo(j, D1, D2, r) for j, r in thresholds),
        v0_mps=V0,
        v_cap_mps=CAP,
        accel_mps2=0.5,
        decel_mps2=1.0,
        eta=0.1,
        step_length_s=0.5,
        control_period_s=control_period_s,
        platoon_gap_s=1.0,
    )


def detect(vid: str, t: float, junction: str = "J1", branch: str = "main") -> DetectionEvent:
    return DetectionEvent(vid, junction, branch, t, V0, D1)


def approaching(vid: str, dist: float, speed: float = V0, junction: str = "J1") -> VehicleState:
    return VehicleState(vid, speed, 0.0, "e", junction_id=junction, dist_to_junction_m=dist)


def of_type(commands, cls):
    return [c for c in commands if isinstance(c, cls)]


# ---------------------------------------------------------------------- the rule
def test_headway_below_threshold_joins_the_previous_cav():
    c = ThresholdController()
    c.reset(context())
    first = Observation(0.0, detections=(detect("a", 0.0),), vehicles={"a": approaching("a", D1)})
    assert c.decide(first) == []
    out = c.decide(
        Observation(
            5.0,
            detections=(detect("b", 5.0, branch="ramp"),),
            vehicles={"a": approaching("a", D1 - 5 * V0), "b": approaching("b", D1)},
        )
    )
    assert of_type(out, JoinPlatoon) == [JoinPlatoon("b", "a", "J1")]
    (cmd,) = of_type(out, SetSpeed)
    assert cmd.vehicle_id == "b" and V0 < cmd.speed_mps <= V0 + 0.5 * 1.0 + 1e-9  # accelerating at a_max
    assert c.active_plans["b"] == ("J1", "a", pytest.approx(0.0 + T0 + 1.0))


def test_headway_at_or_above_threshold_changes_nothing():
    c = ThresholdController(threshold_s=5.0)
    c.reset(context())
    c.decide(Observation(0.0, detections=(detect("a", 0.0),)))
    second = Observation(5.0, detections=(detect("b", 5.0),), vehicles={"b": approaching("b", D1)})
    assert c.decide(second) == []
    assert c.active_plans == {}


def test_per_junction_thresholds_and_constructor_override():
    ctx = context(thresholds=(("J1", 5.0), ("J2", 20.0)))
    c = ThresholdController()
    c.reset(ctx)
    obs = Observation(0.0, detections=(detect("a", 0.0, "J1"), detect("x", 0.0, "J2")))
    c.decide(obs)
    out = c.decide(Observation(8.0, detections=(detect("b", 8.0, "J1"), detect("y", 8.0, "J2"))))
    assert of_type(out, JoinPlatoon) == [JoinPlatoon("y", "x", "J2")]
    assert c.threshold_for("J1") == 5.0 and c.threshold_for("J2") == 20.0
    forced = ThresholdController(threshold_s=0.0)
    forced.reset(ctx)
    forced.decide(obs)
    assert forced.decide(Observation(1.0, detections=(detect("b", 1.0, "J1"), detect("y", 1.0, "J2")))) == []


def test_leader_already_past_the_junction_changes_nothing():
    c = ThresholdController(threshold_s=3600.0)
    c.reset(context())
    c.decide(Observation(0.0, detections=(detect("a", 0.0),)))
    assert c.decide(Observation(T0 + 0.5, detections=(detect("b", T0 + 0.5),))) == []


def test_chain_targets_the_platoon_leader_plus_gaps():
    c = ThresholdController(platoon_gap_s=1.5)
    c.reset(context())
    out = c.decide(Observation(0.0, detections=(detect("a", 0.0), detect("b", 3.0), detect("c", 6.0))))
    assert of_type(out, JoinPlatoon) == [JoinPlatoon("b", "a", "J1"), JoinPlatoon("c", "b", "J1")]
    plans = c.active_plans
    assert plans["b"] == ("J1", "a", pytest.approx(T0 + 1.5))
    assert plans["c"] == ("J1", "b", pytest.approx(T0 + 3.0))  # the leader's schedule, not b's


def test_max_platoon_size_starts_a_new_platoon():
    c = ThresholdController(max_platoon_size=2)
    c.reset(context())
    events = (detect("a", 0.0), detect("b", 3.0), detect("c", 6.0), detect("d", 8.0))
    c.decide(Observation(0.0, detections=events))
    plans = c.active_plans
    assert set(plans) == {"b", "d"}
    assert plans["d"] == ("J1", "c", pytest.approx(6.0 + T0 + 1.0))


def test_detections_in_one_observation_are_taken_in_time_order():
    c = ThresholdController()
    c.reset(context())
    c.decide(Observation(1.0, detections=(detect("b", 0.8), detect("a", 0.2))))
    assert c.active_plans["b"][1] == "a"


def test_target_beyond_the_cap_chases_at_the_cap():
    h = max_headway_s(D1, V0, CAP) + 2.0
    c = ThresholdController(threshold_s=h + 1.0)
    c.reset(context())
    c.decide(Observation(0.0, detections=(detect("a", 0.0),)))
    out = c.decide(Observation(h, detections=(detect("b", h),), vehicles={"b": approaching("b", D1)}))
    assert of_type(out, JoinPlatoon) == [JoinPlatoon("b", "a", "J1")]
    assert of_type(out, SetSpeed) == [SetSpeed("b", CAP)]


def test_exits_forget_followers_and_release_those_whose_predecessor_left():
    c = ThresholdController()
    c.reset(context())
    c.decide(Observation(0.0, detections=(detect("a", 0.0), detect("b", 2.0), detect("c", 4.0))))
    out = c.decide(Observation(5.0, exited=("b",)))
    assert out == [ReleaseSpeed("c")]  # b's own plan is forgotten silently
    assert c.active_plans == {}


def test_follower_ahead_of_its_predecessor_after_the_junction_leaves_the_platoon():
    c = ThresholdController()
    c.reset(context())
    c.decide(Observation(0.0, detections=(detect("a", 0.0), detect("b", 2.0))))
    vehicles = {
        "a": VehicleState("a", V0, 0.0, "m", cruise_junction_id="J1", dist_past_junction_m=10.0),
        "b": VehicleState("b", V0, 0.0, "m", cruise_junction_id="J1", dist_past_junction_m=30.0),
    }
    out = c.decide(Observation(80.0, passages=(JunctionPassage("b", "J1", "main", 79.0),), vehicles=vehicles))
    assert out == [ReleaseSpeed("b"), LeavePlatoon("b")]


def test_a_new_junction_replaces_the_plan_of_the_previous_one():
    c = ThresholdController()
    c.reset(context(thresholds=(("J1", 10.0), ("J2", 10.0))))
    c.decide(Observation(0.0, detections=(detect("a", 0.0, "J1"), detect("b", 2.0, "J1"))))
    out = c.decide(Observation(200.0, detections=(detect("b", 200.0, "J2"),)))
    assert out == [ReleaseSpeed("b")]
    assert c.active_plans == {}


def test_platoon_gap_and_size_cap_come_from_the_context_unless_given():
    ctx = dataclasses.replace(context(), platoon_gap_s=2.5, max_platoon_size=2)
    events = (detect("a", 0.0), detect("b", 3.0), detect("c", 6.0), detect("d", 8.0))
    c = ThresholdController()
    assert (c.platoon_gap_s, c.max_platoon_size) == (None, None)
    c.reset(ctx)
    assert (c.platoon_gap_s, c.max_platoon_size) == (2.5, 2)
    c.decide(Observation(0.0, detections=events))
    # pairs (a, b) and (c, d): b targets a's arrival plus 2.5 s, d targets c's
    assert c.active_plans == {
        "b": ("J1", "a", pytest.approx(T0 + 2.5)),
        "d": ("J1", "c", pytest.approx(6.0 + T0 + 2.5)),
    }
    # explicit arguments win over the context
    explicit = ThresholdController(platoon_gap_s=0.5, max_platoon_size=3)
    explicit.reset(ctx)
    assert (explicit.platoon_gap_s, explicit.max_platoon_size) == (0.5, 3)
    explicit.decide(Observation(0.0, detections=events))
    assert explicit.active_plans == {
        "b": ("J1", "a", pytest.approx(T0 + 0.5)),  # d leads a new one
        "c": ("J1", "b", pytest.approx(T0 + 1.0)),
    }
    # a later run with another context takes its values (one explicit, one not)
    mixed = ThresholdController(max_platoon_size=3)
    mixed.reset(ctx)
    mixed.reset(dataclasses.replace(ctx, platoon_gap_s=4.0, max_platoon_size=7))
    assert (mixed.platoon_gap_s, mixed.max_platoon_size) == (4.0, 3)
    for name, bad in (("platoon_gap_s", -1.0), ("max_platoon_size", 0), ("max_platoon_size", 2.5)):
        with pytest.raises(ConfigError) as err:
            ThresholdController().reset(dataclasses.replace(ctx, **{name: bad}))
        assert err.value.field == name


def test_registry_and_bad_parameters():
    assert isinstance(make_controller("threshold", threshold_s=4.0), ThresholdController)
    with pytest.raises(ConfigError, match="threshold_s"):
        ThresholdController(threshold_s=-1.0)
    with pytest.raises(ConfigError, match="max_platoon_size"):
        ThresholdController(max_platoon_size=2.5)
    with pytest.raises(RuntimeError):
        ThresholdController().decide(Observation(0.0))


# ---------------------------------------------------------------------- closed loop on a point-mass road
@dataclass
class Car:
    vid: str
    x_m: float
    v_mps: float = V0
    target_mps: float | None = None
    predecessor: str | None = None
    detected_s: float | None = None
    passed_s: float | None = None
    max_speed_mps: float = 0.0
    speeds: list[float] = field(default_factory=list)


def run_point_masses(controller, spawn, duration_s=200.0, dt=0.5, period=1.0, length_m=7.1, r2_m=20.0):
    """A straight road: detector at x = 0, junction at D1, cruising zone to D1 + D2. SUMO-like kinematics:
    speed moves towards the command at most a·dt up or b·dt down, position advances with the new speed."""
    cars = {vid: Car(vid, x) for vid, x in spawn}
    finished: dict[str, Car] = {}
    controller.reset(context(control_period_s=period))
    detections, passages, exited, t = [], [], [], 0.0
    steps_per_tick = round(period / dt)
    for step in range(round(duration_s / dt) + 1):
        t = step * dt
        if step % steps_per_tick == 0:
            states = _states(cars, r2_m, length_m)
            obs = Observation(t, tuple(detections), tuple(passages), states, tuple(exited))
            detections, passages, exited = [], [], []
            for cmd in controller.decide(obs):
                car = cars[cmd.vehicle_id]
                if isinstance(cmd, SetSpeed):
                    car.target_mps = cmd.speed_mps
                elif isinstance(cmd, ReleaseSpeed):
                    car.target_mps = None
                elif isinstance(cmd, JoinPlatoon):
                    car.predecessor = cmd.leader_id
        for car in list(cars.values()):
            want = V0 if car.target_mps is None else car.target_mps
            if car.target_mps is None and car.predecessor in cars and car.x_m > D1:  # follow (CACC-like)
                want = min(want, cars[car.predecessor].v_mps)
            v_new = min(want, car.v_mps + 0.5 * dt) if want >= car.v_mps else max(want, car.v_mps - 1.0 * dt)
            x_new = car.x_m + v_new * dt
            if car.x_m < 0 <= x_new:
                car.detected_s = t + dt * (0 - car.x_m) / (x_new - car.x_m)
                detections.append(DetectionEvent(car.vid, "J1", "main", car.detected_s, v_new, D1))
            if car.x_m < D1 <= x_new:
                car.passed_s = t + dt * (D1 - car.x_m) / (x_new - car.x_m)
                passages.append(JunctionPassage(car.vid, "J1", "main", car.passed_s))
            car.x_m, car.v_mps = x_new, v_new
            car.max_speed_mps = max(car.max_speed_mps, v_new)
            car.speeds.append(v_new)
            if car.x_m > D1 + D2 + 500:
                exited.append(car.vid)
                del cars[car.vid]
                finished[car.vid] = car
    return {**finished, **cars}


def _states(cars, r2_m, length_m):
    out = {}
    for c in cars.values():
        kw = {}
        if 0 <= c.x_m < D1:
            kw = dict(junction_id="J1", dist_to_junction_m=D1 - c.x_m)
        elif D1 <= c.x_m < D1 + D2:
            kw = dict(cruise_junction_id="J1", dist_past_junction_m=c.x_m - D1)
        pred = cars.get(c.predecessor) if c.predecessor else None
        platooned = bool(pred and c.x_m >= D1 and pred.x_m - c.x_m - length_m <= r2_m)
        out[c.vid] = VehicleState(c.vid, c.v_mps, 0.0, "e", platooned=platooned, **kw)
    return out


@pytest.mark.parametrize("headway_s", [0.5, 2.0, 6.0, 10.0, 15.0, 16.9])
@pytest.mark.parametrize("period", [0.5, 1.0])
def test_closed_loop_follower_arrives_on_time_under_the_cap(headway_s, period):
    ctl = ThresholdController(threshold_s=20.0, platoon_gap_s=1.0)
    cars = run_point_masses(ctl, [("lead", -0.1), ("foll", -0.1 - headway_s * V0)], period=period)
    lead, foll = cars["lead"], cars["foll"]
    scheduled = lead.detected_s + T0 + 1.0
    assert abs(foll.passed_s - scheduled) < 0.1
    assert foll.max_speed_mps <= CAP + 1e-9
    assert foll.target_mps is None  # released once platooned


def test_closed_loop_chain_of_three_arrives_in_order():
    ctl = ThresholdController(threshold_s=8.0, platoon_gap_s=1.5)
    cars = run_point_masses(ctl, [("a", -0.1), ("b", -0.1 - 4 * V0), ("c", -0.1 - 9 * V0)])
    scheduled = cars["a"].detected_s + T0
    assert abs(cars["b"].passed_s - (scheduled + 1.5)) < 0.1
    assert abs(cars["c"].passed_s - (scheduled + 3.0)) < 0.1


def test_closed_loop_infeasible_follower_chases_at_the_cap():
    h = max_headway_s(D1, V0, CAP) + 3.0
    ctl = ThresholdController(threshold_s=h + 1.0)
    cars = run_point_masses(ctl, [("lead", -0.1), ("foll", -0.1 - h * V0)], duration_s=120.0)
    foll = cars["foll"]
    assert foll.max_speed_mps == pytest.approx(CAP)
    assert foll.passed_s > cars["lead"].detected_s + T0 + 1.0  # it could not make it


def test_same_inputs_give_the_same_commands():
    def trace():
        ctl = ThresholdController()
        ctl.reset(context())
        out = []
        for i in range(5):
            t = 3.0 * i
            dist = {f"v{j}": D1 - (t - 3.0 * j) * V0 for j in range(i + 1)}
            obs = Observation(
                t, detections=(detect(f"v{i}", t),), vehicles={v: approaching(v, d) for v, d in dist.items()}
            )
            out.append(tuple(ctl.decide(obs)))
        return out

    assert trace() == trace()
    assert math.isfinite(sum(c.speed_mps for step in trace() for c in step if isinstance(c, SetSpeed)))


def test_a_follower_leaving_the_zone_without_passing_the_junction_is_released():
    # b follows a, then takes an off-ramp inside the coordination zone: no passage, no zone left,
    # so its catch-up command must not follow it to its destination
    c = ThresholdController()
    c.reset(context())
    c.decide(Observation(0.0, detections=(detect("a", 0.0),), vehicles={"a": approaching("a", D1)}))
    out = c.decide(
        Observation(
            5.0,
            detections=(detect("b", 5.0),),
            vehicles={"a": approaching("a", D1 - 5 * V0), "b": approaching("b", D1)},
        )
    )
    assert of_type(out, SetSpeed)
    out = c.decide(
        Observation(
            30.0, vehicles={"a": approaching("a", D1 - 30 * V0), "b": VehicleState("b", V0, 0.0, "off_ramp")}
        )
    )
    assert out == [ReleaseSpeed("b")]
    assert c.active_plans == {}


# ---------------------------------------------------------------------- re-planning
def _follower_at(c: ThresholdController, t: float, dist: float, speed: float) -> SetSpeed:
    obs = Observation(t, vehicles={"a": approaching("a", D1 - t * V0), "b": approaching("b", dist, speed)})
    (cmd,) = of_type(c.decide(obs), SetSpeed)
    return cmd


def _two_trucks(**kwargs) -> ThresholdController:
    c = ThresholdController(**kwargs)
    c.reset(context())
    c.decide(Observation(0.0, detections=(detect("a", 0.0),), vehicles={"a": approaching("a", D1)}))
    c.decide(
        Observation(
            9.0,
            detections=(detect("b", 9.0),),
            vehicles={"a": approaching("a", D1 - 9 * V0), "b": approaching("b", D1)},
        )
    )
    return c


def test_a_follower_on_its_profile_follows_it_without_re_planning():
    plan = catch_up_profile(D1, T0 + 1.0 - 9.0, V0, V0, 0.5, 1.0, CAP)
    on_plan = (10.0, D1 - float(plan.distance_at(1.0)), float(plan.speed_at(1.0)) + 0.05)
    held = _follower_at(_two_trucks(replan_tolerance_s=0.5), *on_plan).speed_mps
    assert held == CatchUpPlanner(0.5, 1.0, CAP, 1.0).command_along_mps(plan, 1.0, on_plan[2])
    assert held != _follower_at(_two_trucks(), *on_plan).speed_mps  # the default re-plans every period


def test_a_follower_off_its_profile_beyond_the_tolerance_is_re_planned():
    plan = catch_up_profile(D1, T0 + 1.0 - 9.0, V0, V0, 0.5, 1.0, CAP)
    ahead = (10.0, D1 - float(plan.distance_at(1.0)) - 150.0, float(plan.speed_at(1.0)))
    kept = _follower_at(_two_trucks(replan_tolerance_s=0.5), *ahead).speed_mps
    assert kept == _follower_at(_two_trucks(), *ahead).speed_mps
    assert kept != CatchUpPlanner(0.5, 1.0, CAP, 1.0).command_along_mps(plan, 1.0, ahead[2])


def test_the_re_planning_tolerance_is_checked():
    with pytest.raises(ConfigError, match="replan_tolerance_s"):
        ThresholdController(replan_tolerance_s=-1.0)


def test_observe_then_steer_each_follower_is_decide():
    # the MPC's fallback observes every period and steers only the vehicles it is handed
    def drive(split: bool) -> list:
        ctrl = ThresholdController()
        ctrl.reset(context())
        log = []
        for k, t in enumerate((10.0, 14.0, 15.0, 16.0, 17.0)):
            dets = (detect("a", 10.0), detect("b", 14.0, branch="ramp")) if k == 1 else ()
            states = {
                "a": approaching("a", D1 - V0 * (t - 10.0)),
                "b": approaching("b", D1 - V0 * (t - 14.0)),
            }
            obs = Observation(t, dets, (), states)
            if split:
                cmds = ctrl.observe(obs)
                for v in sorted(ctrl.active_plans):
                    cmds += ctrl.steer(v, obs)
            else:
                cmds = list(ctrl.decide(obs))
            log.append(cmds)
        return log

    assert drive(split=True) == drive(split=False)
    assert of_type([c for cmds in drive(split=True) for c in cmds], SetSpeed)


# ---------------------------------------------------------------------- decisions asked of the caller
def _answered(controller: ThresholdController, obs: Observation, follows: bool):
    """Run ``decisions`` on ``obs``, answering every request with ``follows``; (requests, commands)."""
    steps = controller.decisions(obs)
    requests = []
    try:
        request = next(steps)
        while True:
            requests.append(request)
            request = steps.send(follows)
    except StopIteration as done:
        return requests, done.value


@pytest.mark.parametrize("follows", [True, False])
def test_decisions_ask_each_join_and_obey_the_answer(follows: bool) -> None:
    c = ThresholdController(threshold_s=0.5)  # the rule itself would never join at h = 30 s
    c.reset(context())
    requests, _ = _answered(c, Observation(0.0, detections=(detect("a", 0.0),)), follows)
    assert requests == []  # nothing to follow yet
    obs = Observation(
        30.0,
        detections=(detect("b", 30.0),),
        vehicles={"a": approaching("a", D1 - 30 * V0), "b": approaching("b", D1)},
    )
    requests, commands = _answered(c, obs, follows)
    (request,) = requests
    assert (request.event.vehicle_id, request.leader_id, request.platoon_leader_id) == ("b", "a", "a")
    assert request.headway_s == 30.0 and request.member_index == 1
    assert request.target_time_s == pytest.approx(T0 + 1.0)
    assert of_type(commands, JoinPlatoon) == ([JoinPlatoon("b", "a", "J1")] if follows else [])
    assert ("b" in c.active_plans) is follows


def test_no_decision_when_the_leader_is_past_the_junction() -> None:
    c = ThresholdController()
    c.reset(context())
    _answered(c, Observation(0.0, detections=(detect("a", 0.0),)), True)
    requests, commands = _answered(c, Observation(T0 + 1.0, detections=(detect("b", T0 + 1.0),)), True)
    assert requests == [] and of_type(commands, JoinPlatoon) == []


def test_decide_is_decisions_answered_by_the_rule() -> None:
    obs = [
        Observation(0.0, detections=(detect("a", 0.0),), vehicles={"a": approaching("a", D1)}),
        Observation(
            4.0,
            detections=(detect("b", 4.0),),
            vehicles={"a": approaching("a", D1 - 4 * V0), "b": approaching("b", D1)},
        ),
    ]
    by_rule, by_answers = ThresholdController(), ThresholdController()
    by_rule.reset(context())
    by_answers.reset(context())
    for o in obs:
        expected = by_rule.decide(o)
        steps = by_answers.decisions(o)
        try:
            request = next(steps)
            while True:
                request = steps.send(by_answers.admits(request))
        except StopIteration as done:
            assert done.value == expected


def test_a_platooned_follower_gets_no_approach_command_unless_a_link_next_to_it_changes():
    def third_tick(controller, detections=()):
        controller.reset(context())
        controller.decide(
            Observation(0.0, detections=(detect("a", 0.0),), vehicles={"a": approaching("a", D1)})
        )
        controller.decide(
            Observation(
                3.0,
                detections=(detect("b", 3.0),),
                vehicles={"a": approaching("a", D1 - 3 * V0), "b": approaching("b", D1)},
            )
        )
        b = dataclasses.replace(approaching("b", D1 - 40.0), platooned=True, predecessor_id="a")
        vehicles = {"a": approaching("a", D1 - 50.0), "b": b, "x": approaching("x", D1)}
        out = controller.decide(Observation(6.0, detections=detections, vehicles=vehicles))
        return [s.vehicle_id for s in of_type(out, SetSpeed)], of_type(out, JoinPlatoon)

    assert third_tick(ThresholdController()) == ([], [])  # the CACC model drives b: no command
    # x joins behind b earlier in the tick (which may break b's links first): b is planned
    assert third_tick(ThresholdController(), (detect("x", 6.0),)) == (
        ["b", "x"],
        [JoinPlatoon("x", "b", "J1")],
    )
    # a positive re-planning tolerance plans every follower
    assert third_tick(ThresholdController(replan_tolerance_s=0.5)) == (["b"], [])
