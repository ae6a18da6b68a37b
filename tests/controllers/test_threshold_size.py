"""The size-aware threshold rule on synthetic observations, and a value of time making every
controller (threshold, threshold-size, the MPC's pairing) coordinate more."""

from __future__ import annotations

import dataclasses

import pytest

from platoonopt.controllers.base import JoinPlatoon, JunctionInfo, Observation, make_controller
from platoonopt.controllers.maneuver import arrival_table
from platoonopt.controllers.mpc import MpcController
from platoonopt.controllers.pairing import PairingVehicle, solve_pairing
from platoonopt.controllers.threshold import ThresholdController
from platoonopt.controllers.threshold_size import ThresholdSizeController
from platoonopt.errors import ConfigError
from platoonopt.fuel import FuelModel
from tests.controllers.test_mpc import Plant, Truck
from tests.controllers.test_mpc import context as mpc_context
from tests.controllers.test_pairing import FUEL, LIMITS, THROUGH, V0, settings
from tests.controllers.test_threshold import D1, approaching, context, detect
from tests.helpers.analytic import thresholds_by_value_of_time


def joins_of(controller, detections: list[tuple[str, float]], junction: JunctionInfo | None = None):
    """The JoinPlatoon commands for CAVs detected at J1 at the given times, in one run."""
    ctx = context()
    if junction is not None:
        ctx = dataclasses.replace(ctx, junctions=(junction,))
    controller.reset(ctx)
    out = []
    for vid, t in detections:
        obs = Observation(t, detections=(detect(vid, t),), vehicles={vid: approaching(vid, D1)})
        out += [(c.vehicle_id, c.leader_id) for c in controller.decide(obs) if isinstance(c, JoinPlatoon)]
    return out


CHAIN = [("a", 0.0), ("b", 10.0), ("c", 18.0), ("d", 24.0)]  # headways 10, 8, 6


def test_each_position_has_its_own_threshold() -> None:
    # r(1) = 12 admits b (10 s), r(2) = 9 admits c (8 s), r(3) = 5 turns d (6 s) into a new leader
    assert joins_of(ThresholdSizeController([12.0, 9.0, 5.0]), CHAIN) == [("b", "a"), ("c", "b")]
    # the single threshold 12 admits all three
    assert joins_of(ThresholdController(12.0), CHAIN) == [("b", "a"), ("c", "b"), ("d", "c")]


def test_positions_past_the_table_use_its_last_entry_and_no_table_is_the_single_rule() -> None:
    # r(1) = 12, r(2) = r(3) = 7: c (8 s) leads a new platoon, which d (6 s) joins as its first member
    assert joins_of(ThresholdSizeController("12;7"), CHAIN) == [("b", "a"), ("d", "c")]
    assert joins_of(ThresholdSizeController([7.0]), CHAIN) == [("d", "c")]
    single = joins_of(ThresholdSizeController(threshold_s=12.0), CHAIN)
    assert single == joins_of(ThresholdController(12.0), CHAIN)


def test_the_table_comes_from_the_junction_unless_given() -> None:
    info = JunctionInfo("J1", D1, 1000.0, 12.0, threshold_s_by_size=(12.0, 9.0, 5.0))
    assert joins_of(ThresholdSizeController(), CHAIN, info) == [("b", "a"), ("c", "b")]
    assert joins_of(ThresholdSizeController([7.0]), CHAIN, info) == [("d", "c")]
    assert joins_of(ThresholdSizeController(), CHAIN) == joins_of(ThresholdController(), CHAIN)  # r = 10


def test_registered_and_checked() -> None:
    assert isinstance(make_controller("threshold-size", threshold_s_by_size="30,20"), ThresholdSizeController)
    with pytest.raises(ConfigError, match="threshold_s_by_size"):
        ThresholdSizeController([10.0, -1.0])
    with pytest.raises(ConfigError, match="threshold_s_by_size"):
        ThresholdSizeController("10,x")


# ---------------------------------------------------------------------- value of time
CARS = FuelModel.from_sumo("HBEFA3/PC_G_EU4")
#: passenger cars above their economical speed: fuel alone gives an interior threshold
CAR_JUNCTION = dict(
    d1_m=1000.0,
    d2_m=5000.0,
    arrival_rate_vph=490.0,
    v0_mps=25.0,
    v_cap_mps=33.0,
    gap_s=1.4,
    max_platoon_size=3,
)


@pytest.fixture(scope="module")
def analytic() -> dict[float, tuple[float, tuple[float, ...]]]:
    """value of time -> (the closed-loop threshold r*, the thresholds by position r(k))."""
    return thresholds_by_value_of_time(CARS, CAR_JUNCTION)


def test_a_value_of_time_makes_the_threshold_rule_coordinate_more(analytic) -> None:
    (r0, _), (rv, _) = analytic[0.0], analytic[0.5]
    headway = 0.5 * (r0 + rv)  # between the two optima
    chain = [("a", 0.0), ("b", headway)]
    assert joins_of(ThresholdController(r0), chain) == []
    assert joins_of(ThresholdController(rv), chain) == [("b", "a")]


def test_a_value_of_time_makes_the_size_aware_rule_coordinate_more(analytic) -> None:
    (_, t0), (_, tv) = analytic[0.0], analytic[0.5]
    h1, h2 = 0.5 * (t0[0] + tv[0]), 0.5 * (t0[1] + tv[1])
    first = [("a", 0.0), ("b", h1)]  # the first trailing position
    assert joins_of(ThresholdSizeController(t0), first) == []
    assert joins_of(ThresholdSizeController(tv), first) == [("b", "a")]
    second = [("a", 0.0), ("b", 1.0), ("c", 1.0 + h2)]  # the second
    assert joins_of(ThresholdSizeController(t0), second) == [("b", "a")]
    assert joins_of(ThresholdSizeController(tv), second) == [("b", "a"), ("c", "b")]


def test_a_value_of_time_makes_the_pairing_platoon() -> None:
    # no c0 and no drag credit: catching up only costs fuel; each second gained is worth 2 g
    fuel = dataclasses.replace(FUEL, c0=0.0)
    now = 10.0
    vehicles = [
        PairingVehicle(f"v{i}", arrival_table(1000.0 - V0 * (now - t), V0, LIMITS, fuel), THROUGH)
        for i, t in enumerate([0.0, 6.0])
    ]
    alone = solve_pairing(now, vehicles, settings(eta=0.0))
    priced = solve_pairing(now, vehicles, settings(eta=0.0, value_of_time_g_per_s=2.0))
    assert [p.vehicle_ids for p in alone.platoons] == [("v0",), ("v1",)]
    assert [p.vehicle_ids for p in priced.platoons] == [("v0", "v1")]
    leader, member = priced.platoons[0].arrival_s
    assert leader == pytest.approx(alone.platoons[0].arrival_s[0])  # the leader is not delayed


def test_a_value_of_time_makes_the_mpc_gain_time_instead_of_waiting() -> None:
    # 16 s apart with D2 = 5000 m: on fuel alone the leader waits (slowed) for the follower; priced
    # at 3 g/s every second of that wait costs more than it saves, so the follower catches up instead
    def passages(vot: float) -> tuple[list[tuple[str, str]], float, float]:
        ctrl = MpcController()
        ctrl.reset(dataclasses.replace(mpc_context(5000.0), value_of_time_g_per_s=vot))
        plant = Plant([Truck("a", "main", 1.0), Truck("b", "ramp", 17.0)])
        plant.run(ctrl, 150.0)
        joins = [
            (c.vehicle_id, c.leader_id) for _, cmds in plant.log for c in cmds if isinstance(c, JoinPlatoon)
        ]
        a, b = plant.trucks
        return joins, a.passed_s, b.passed_s

    uncoordinated_s = 1.0 + D1 / V0
    joins_0, a_0, b_0 = passages(0.0)
    joins_v, a_v, b_v = passages(3.0)
    assert joins_0 == joins_v == [("b", "a")]
    assert a_0 > uncoordinated_s + 2.0  # it waited
    assert a_v < uncoordinated_s + 0.5 and b_v < b_0 - 2.0  # it hardly waits; the follower gains
