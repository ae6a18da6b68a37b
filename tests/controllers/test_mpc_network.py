"""Network-level coordination: the cascade's geometry, the network pairing on synthetic inputs
(route value across the cascade, platoons arriving from upstream), the registry, and one short
closed-loop SUMO run on I-210."""

from __future__ import annotations

import dataclasses

import pytest

import platoonopt
from platoonopt.controllers.base import (
    JunctionInfo,
    Observation,
    VehicleState,
    controller_names,
    make_controller,
)
from platoonopt.controllers.cascade import cascade_horizon_m, corridor_positions_m, junction_offset_m
from platoonopt.controllers.downstream import follow_saving_g
from platoonopt.controllers.mpc_network import NetworkMpcController, network_settings, platoon_tails
from platoonopt.controllers.pairing import solve_pairing
from platoonopt.errors import ConfigError
from tests.controllers.test_pairing import THETA, settings, vehicles_at

# Two merges 2500 m apart, D2 = 1000 m: J1's edges run past J2 to the corridor's end.
J1 = JunctionInfo(
    "J1", 1000.0, 1000.0, 10.0, {"J1_acc": 3.0, "J2_up": 261.0, "J2_acc": 2503.0, "exit": 2761.0}
)
J2 = JunctionInfo("J2", 1000.0, 1000.0, 10.0, {"J2_acc": 3.0, "exit": 261.0})
STAY = ("J1_up", "J1_acc", "J2_up", "J2_acc", "exit")
OFF_AT_J2 = ("J1_up", "J1_acc", "J2_up", "J2_off")


def test_junctions_are_placed_along_the_corridor() -> None:
    assert junction_offset_m(J1, J2) == pytest.approx(2500.0)
    assert junction_offset_m(J2, J1) is None
    assert corridor_positions_m([J2, J1]) == {"J1": 0.0, "J2": pytest.approx(2500.0)}
    # to the end of the last junction's cruising zone
    assert cascade_horizon_m(J1, [J1, J2]) == pytest.approx(3500.0)
    assert cascade_horizon_m(J2, [J1, J2]) == pytest.approx(1000.0)


def test_a_pair_that_splits_at_the_next_off_ramp_is_worth_less_than_one_that_stays() -> None:
    per_junction = settings(d2_m=1000.0, downstream_m=J1.downstream_m)
    network = network_settings(per_junction, cascade_horizon_m(J1, [J1, J2]), 1.0)
    # per junction both pairs are worth D2; across the cascade the leaver only the road to J2_up's end
    assert follow_saving_g(STAY, OFF_AT_J2, per_junction) == follow_saving_g(STAY, STAY, per_junction)
    leaver, stayer = follow_saving_g(STAY, OFF_AT_J2, network), follow_saving_g(STAY, STAY, network)
    assert leaver == pytest.approx(-0.1 * THETA * 2503.0)
    assert stayer == pytest.approx(-0.1 * THETA * 3500.0)
    # with half weight beyond D2 the stayer is worth D2 + half the rest
    half = network_settings(per_junction, 3500.0, 0.5)
    assert follow_saving_g(STAY, STAY, half) == pytest.approx(-0.1 * THETA * (1000.0 + 0.5 * 2500.0))


def test_the_network_value_forms_a_platoon_the_per_junction_value_does_not() -> None:
    # 30 s apart: only slowing the leader pairs them; over D2 = 200 m that does not pay, over the
    # road they share to the corridor's end (20 km) it does
    now = 30.0
    vehicles = [dataclasses.replace(v, route_edges=STAY) for v in vehicles_at(now, [0.0, 30.0], 1000.0)]
    per_junction = settings(d2_m=200.0, downstream_m=J1.downstream_m)
    alone = solve_pairing(now, vehicles, per_junction)
    assert [len(p.vehicle_ids) for p in alone.platoons] == [1, 1]
    network = network_settings(per_junction, 20000.0, 1.0)
    paired = solve_pairing(now, vehicles, network)
    assert [p.vehicle_ids for p in paired.platoons] == [("v0", "v1")]


def test_an_intact_upstream_platoon_is_kept_and_a_lone_truck_joins_it() -> None:
    # v0 -> v1 arrive platooned at the gap (v1 committed to v0); v2 comes 4 s later, alone
    now = 10.0
    vehicles = vehicles_at(now, [0.0, 1.0, 5.0], 1000.0)
    vehicles[1] = dataclasses.replace(vehicles[1], committed_to="v0")
    s = network_settings(settings(d2_m=1000.0, downstream_m={}), 3500.0, 1.0)
    result = solve_pairing(now, vehicles, s)
    assert [p.vehicle_ids for p in result.platoons] == [("v0", "v1", "v2")]
    assert abs(result.platoons[0].delta_f1_g[1]) < 0.5  # kept: no maneuver (one grid step)


def test_a_tail_not_yet_detected_counts_toward_the_platoon_and_its_slots() -> None:
    # v0 leads a platoon whose two followers are not detected yet; v1 comes 3 s (three gaps) later
    now = 10.0
    vehicles = vehicles_at(now, [0.0, 3.0], 1000.0)
    vehicles[0] = dataclasses.replace(vehicles[0], tail=2)
    result = solve_pairing(now, vehicles, settings(max_platoon_size=10))
    (platoon,) = result.platoons
    assert platoon.vehicle_ids == ("v0", "v1")
    assert platoon.arrival_s[1] - platoon.arrival_s[0] == pytest.approx(3.0)  # behind the tail
    assert abs(platoon.delta_f1_g[1]) < 0.5  # its own arrival: no catch-up
    # without the tail v1 would catch up to one gap behind v0
    plain = solve_pairing(now, vehicles_at(now, [0.0, 3.0], 1000.0), settings(max_platoon_size=10))
    assert plain.platoons[0].arrival_s[1] - plain.platoons[0].arrival_s[0] == pytest.approx(1.0)
    # with room for three, v0 and its tail fill the platoon
    full = solve_pairing(now, vehicles, settings(max_platoon_size=3))
    assert [p.vehicle_ids for p in full.platoons] == [("v0",), ("v1",)]


def test_tails_follow_the_executors_links_out_of_the_zone() -> None:
    def state(vid: str, pred: str | None, in_zone: bool) -> VehicleState:
        zone = dict(junction_id="J2", dist_to_junction_m=900.0) if in_zone else {}
        return VehicleState(vid, 13.4, 0.0, "e", predecessor_id=pred, **zone)

    vehicles = {
        "a": state("a", None, True),
        "b": state("b", "a", True),
        "c": state("c", "b", False),
        "d": state("d", "c", False),
        "x": state("x", None, True),
    }
    obs = Observation(100.0, vehicles=vehicles)
    assert platoon_tails(obs, {"a", "b", "x"}, limit=10) == {"b": 2}
    assert platoon_tails(obs, {"a", "b", "x"}, limit=1) == {"b": 1}


def test_registered_by_name_with_checked_parameters() -> None:
    assert "mpc-network" in controller_names()
    ctrl = make_controller("mpc-network", cascade_share=0.5, late_join_s=30.0)
    assert isinstance(ctrl, NetworkMpcController) and ctrl.name == "mpc-network"
    assert ctrl.cascade_share == 0.5 and ctrl.late_join_s == 30.0
    with pytest.raises(ConfigError, match="cascade_share"):
        make_controller("mpc-network", cascade_share=1.5)


def test_closed_loop_on_i210() -> None:
    result = platoonopt.run("i210", "mpc-network", seed=0, overrides={"duration_s": 240.0, "drain_s": 0.0})
    s = result.summary
    assert s["controller_pairings"] > 0 and s["controller_pairing_failures"] == 0 and s["platoons_formed"] > 0
    assert s["collisions"] == 0
    again = platoonopt.run("i210", "mpc-network", seed=0, overrides={"duration_s": 240.0, "drain_s": 0.0})
    assert again.summary["total_fuel_g"] == s["total_fuel_g"]
