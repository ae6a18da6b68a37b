"""The MPC controller on synthetic observations: a point-mass plant in place of SUMO, deterministic."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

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
from platoonopt.controllers.mpc import MpcController
from platoonopt.fuel import FuelModel

V0, V_CAP = 13.4112, 17.8816
D1 = 1000.0
STEP, PERIOD = 0.5, 1.0


def context(d2_m: float = 1000.0) -> ControlContext:
    return ControlContext(
        junctions=(JunctionInfo("J1", D1, d2_m, 10.0, {"m0": 0.0}),),
        v0_mps=V0,
        v_cap_mps=V_CAP,
        accel_mps2=0.5,
        decel_mps2=1.0,
        eta=0.1,
        step_length_s=STEP,
        control_period_s=PERIOD,
        fuel_model=FuelModel.from_sumo("HBEFA3/HDV_D_EU6"),
        platoon_gap_s=1.0,
    )


@dataclass
class Truck:
    vehicle_id: str
    branch: str
    depart_s: float
    pos_m: float = -1.0  # distance travelled past the detector; < 0 before it
    speed_mps: float = V0
    target_mps: float | None = None
    passed_s: float | None = None
    max_speed_mps: float = 0.0
    pred: str | None = None  # the platoon member ahead, as an executor keeps it


@dataclass
class Plant:
    """Trucks on two approaches D1 long, cruising at V0 unless commanded; SUMO-like speed changes."""

    trucks: list[Truck]
    time_s: float = 0.0
    log: list = field(default_factory=list)

    def run(self, controller: MpcController, until_s: float) -> None:
        pending: list = []
        passages: list = []
        while self.time_s < until_s:
            for _ in range(int(PERIOD / STEP)):
                self.time_s += STEP
                for t in self.trucks:
                    if self.time_s < t.depart_s:
                        continue
                    if t.pos_m < 0:
                        t.pos_m = 0.0
                        pending.append(
                            DetectionEvent(t.vehicle_id, "J1", t.branch, self.time_s, V0, D1, ("a", "m0"))
                        )
                        continue
                    target = V0 if t.target_mps is None else min(t.target_mps, V_CAP)
                    dv = max(min(target - t.speed_mps, 0.5 * STEP), -1.0 * STEP)
                    new = t.speed_mps + dv
                    t.pos_m += 0.5 * (t.speed_mps + new) * STEP
                    t.speed_mps = new
                    t.max_speed_mps = max(t.max_speed_mps, new)
                    if t.passed_s is None and t.pos_m >= D1:
                        over = (t.pos_m - D1) / new
                        t.passed_s = self.time_s - over
                        passages.append(JunctionPassage(t.vehicle_id, "J1", t.branch, t.passed_s))
            states = {
                t.vehicle_id: VehicleState(
                    t.vehicle_id, t.speed_mps, 0.0, "e", "J1", D1 - t.pos_m, predecessor_id=t.pred
                )
                if t.pos_m < D1
                else VehicleState(
                    t.vehicle_id,
                    t.speed_mps,
                    0.0,
                    "m0",
                    cruise_junction_id="J1",
                    dist_past_junction_m=t.pos_m - D1,
                    predecessor_id=t.pred,
                )
                for t in self.trucks
                if t.pos_m >= 0
            }
            obs = Observation(self.time_s, tuple(pending), tuple(passages), states)
            pending, passages = [], []
            commands = controller.decide(obs)
            self.log.append((self.time_s, tuple(commands)))
            for cmd in commands:
                truck = next(t for t in self.trucks if t.vehicle_id == cmd.vehicle_id)
                if isinstance(cmd, SetSpeed):
                    truck.target_mps = cmd.speed_mps
                elif isinstance(cmd, ReleaseSpeed):
                    truck.target_mps = None
                elif isinstance(cmd, JoinPlatoon):
                    truck.pred = cmd.leader_id
                elif isinstance(cmd, LeavePlatoon):
                    truck.pred = None


def run(trucks: list[Truck], d2_m: float = 1000.0, until_s: float = 130.0, **kw: object):
    ctrl = MpcController(**kw)
    ctrl.reset(context(d2_m))
    plant = Plant(trucks)
    plant.run(ctrl, until_s)
    return ctrl, plant


def joins(plant: Plant) -> list[tuple[str, str]]:
    return [(c.vehicle_id, c.leader_id) for _, cmds in plant.log for c in cmds if isinstance(c, JoinPlatoon)]


def test_registered_by_name() -> None:
    assert isinstance(make_controller("mpc", max_platoon_size=4), MpcController)


def test_follower_catches_up_and_meets_at_the_junction() -> None:
    ctrl, plant = run([Truck("a", "main", 1.0), Truck("b", "ramp", 7.0)], platoon_gap_s=1.0)
    a, b = plant.trucks
    assert joins(plant) == [("b", "a")]
    assert b.max_speed_mps <= V_CAP + 1e-9
    assert b.max_speed_mps > V0 + 0.5  # it really sped up
    assert b.passed_s - a.passed_s == pytest.approx(ctrl.platoon_gap_s, abs=0.6)
    assert a.max_speed_mps <= V0 + 1e-9  # the leader was not hastened
    stats = ctrl.stats()
    assert stats["solves"] > 0 and stats["failures"] == 0 and stats["fallbacks"] == 0
    assert len(stats["latency_ms"]) == stats["decisions"] == len(plant.log)


def test_leader_waits_when_the_cruise_saving_is_large() -> None:
    # 16 s apart: beyond reach by speeding up alone (about 10 s); with D2 = 5000 m waiting pays
    ctrl, plant = run([Truck("a", "main", 1.0), Truck("b", "ramp", 17.0)], d2_m=5000.0, until_s=150.0)
    a, b = plant.trucks
    assert joins(plant) == [("b", "a")]
    slowed = [
        c.speed_mps for _, cmds in plant.log for c in cmds if isinstance(c, SetSpeed) and c.vehicle_id == "a"
    ]
    assert slowed and min(slowed) < V0 - 0.5
    assert b.passed_s - a.passed_s == pytest.approx(ctrl.platoon_gap_s, abs=0.6)


def test_no_platoon_when_too_far_apart() -> None:
    ctrl, plant = run([Truck("a", "main", 1.0), Truck("b", "ramp", 90.0)], until_s=180.0)
    assert joins(plant) == []
    assert all(not isinstance(c, SetSpeed) for _, cmds in plant.log for c in cmds)


def test_failed_solves_fall_back_to_the_threshold_rule() -> None:
    # a jerk limit no catch-up can meet: every QP fails, the threshold rule steers the follower
    ctrl, plant = run([Truck("a", "main", 1.0), Truck("b", "ramp", 7.0)], jerk_mps3=1e-6)
    stats = ctrl.stats()
    assert stats["failures"] > 0 and stats["fallbacks"] >= stats["failures"]
    assert joins(plant)[0] == ("b", "a")  # the threshold rule pairs them too (7 s < r = 10 s)
    assert plant.trucks[1].max_speed_mps > V0 + 0.5


def test_same_inputs_same_commands() -> None:
    trucks = lambda: [Truck("a", "main", 1.0), Truck("b", "ramp", 4.0), Truck("c", "main", 9.0)]  # noqa: E731
    _, p1 = run(trucks())
    _, p2 = run(trucks())
    assert p1.log == p2.log


def test_follower_beyond_reach_joins_late_chases_and_closes_after_the_junction() -> None:
    # 25 s behind, its leader not allowed to wait: the slot is out of reach, so it chases at V̂f and
    # closes the rest after the junction with the closing law
    ctrl, plant = run([Truck("a", "main", 1.0), Truck("b", "ramp", 26.0)], until_s=170.0, v_min_mps=V0)
    a, b = plant.trucks
    assert joins(plant) == [("b", "a")]
    assert ctrl.stats()["late_joins"] >= 1
    before = [
        c.speed_mps
        for t, cmds in plant.log
        for c in cmds
        if isinstance(c, SetSpeed) and c.vehicle_id == "b" and t <= b.passed_s
    ]
    after = [
        c.speed_mps
        for t, cmds in plant.log
        for c in cmds
        if isinstance(c, SetSpeed) and c.vehicle_id == "b" and t > b.passed_s + PERIOD
    ]
    assert before and all(v == pytest.approx(V_CAP) for v in before)
    assert b.passed_s - a.passed_s > ctrl.platoon_gap_s + 0.5  # it missed its slot
    assert after and max(after) > V0 + 0.5  # closing on its leader after the junction
    assert a.max_speed_mps <= V0 + 1e-9
    assert b.max_speed_mps <= V_CAP + 1e-9


def test_without_late_joins_the_same_follower_stays_alone() -> None:
    ctrl, plant = run(
        [Truck("a", "main", 1.0), Truck("b", "ramp", 26.0)], until_s=170.0, v_min_mps=V0, late_join_s=0.0
    )
    assert joins(plant) == [] and ctrl.stats()["late_joins"] == 0


def test_a_commanded_vehicle_leaving_the_zone_without_passing_the_junction_is_released() -> None:
    # b is commanded while catching up; then it takes an off-ramp inside the zone: no passage, no
    # zone, so its command must not outlive the zone
    ctrl, plant = run([Truck("a", "main", 1.0), Truck("b", "ramp", 7.0)], until_s=30.0)
    assert any(isinstance(c, SetSpeed) and c.vehicle_id == "b" for _, cmds in plant.log for c in cmds)
    a, b = plant.trucks
    states = {
        "a": VehicleState("a", V0, 0.0, "e", "J1", D1 - a.pos_m),
        "b": VehicleState("b", b.speed_mps, 0.0, "off_ramp"),
    }
    commands = ctrl.decide(Observation(plant.time_s + PERIOD, (), (), states))
    assert ReleaseSpeed("b") in commands


def _split_run(split: bool) -> str | None:
    # a and b form a platoon of the largest size (2); c comes 23 s behind b. If the executor splits
    # b from a once they passed, b leads a platoon of one and c may join it late; otherwise it may
    # not. Returns c's predecessor at the end. Re-planned every period (replan_tol_m=0): kept plans
    # would hold on to the pairing made at c's detection (c behind b, b alone), so b never joins a.
    ctrl = MpcController(max_platoon_size=2, platoon_gap_s=1.0, replan_tol_m=0.0)
    ctrl.reset(context())
    plant = Plant([Truck("a", "main", 1.0), Truck("b", "ramp", 7.0), Truck("c", "main", 30.0)])
    b, c = plant.trucks[1:]
    while b.passed_s is None:
        plant.run(ctrl, plant.time_s + PERIOD)
    plant.run(ctrl, plant.time_s + PERIOD)
    assert b.pred == "a"
    if split:
        b.pred = None  # as the executor reports it after a split
    plant.run(ctrl, 200.0)
    return c.pred


def test_the_anchor_s_platoon_size_follows_the_executor_s_links() -> None:
    assert _split_run(split=True) == "b"
    assert _split_run(split=False) is None
