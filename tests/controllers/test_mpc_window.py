"""Windowed re-pairing: the window's vehicles and boundary on synthetic plans, and in closed loop."""

from __future__ import annotations

import dataclasses

import pytest

from platoonopt.controllers.maneuver import arrival_table
from platoonopt.controllers.mpc import MpcController
from platoonopt.controllers.mpc_window import window_vehicles
from platoonopt.controllers.pairing import PairingVehicle, solve_pairing
from platoonopt.controllers.replan import Track
from platoonopt.errors import ConfigError

from .test_mpc import Truck, run
from .test_pairing import FUEL, LIMITS, THROUGH, V0, settings


def _vehicles(now_s: float, detected_s: dict[str, float], d1_m: float = 1000.0) -> list[PairingVehicle]:
    """Vehicles detected at D1 at ``detected_s`` (their FIFO rank) and cruising at V0 since."""
    return [
        PairingVehicle(vid, arrival_table(d1_m - V0 * (now_s - t), V0, LIMITS, FUEL), THROUGH, order_s=t)
        for vid, t in detected_s.items()
    ]


def _tracks(result, kind: str = "profile") -> dict[str, Track]:
    """Tracks holding each planned vehicle to its slot and predecessor in ``result``."""
    out = {}
    for p in result.platoons:
        for k, vid in enumerate(p.vehicle_ids):
            pred = p.vehicle_ids[k - 1] if k else None
            out[vid] = Track(kind, 0.0, 0.0, V0, p.arrival_s[k], pred)
    return out


def _track(arrival_s: float, pred: str | None, kind: str = "profile") -> Track:
    return Track(kind, 0.0, 0.0, V0, arrival_s, pred)


def test_the_window_is_the_last_platoons_and_the_new_vehicles_behind_a_boundary_anchor() -> None:
    vehicles = _vehicles(20.0, {"a": 0.0, "b": 2.0, "c": 8.0, "d": 10.0, "e": 19.0})
    tracks = {
        "a": _track(80.0, None),
        "b": _track(81.0, "a"),
        "c": _track(88.0, None),
        "d": _track(89.0, "c"),
    }
    window, fixed = window_vehicles(vehicles, tracks, {"e"}, 1)
    assert fixed == ("a", "b")
    assert [v.vehicle_id for v in window] == ["b", "c", "d", "e"]
    boundary = window[0]
    assert boundary.passed_at_s == 80.0 + 1.0 and boundary.table is None
    assert boundary.members_ahead == 1  # a drives ahead of b in its platoon
    # a window covering every planned platoon is the whole zone: re-pair it all
    assert window_vehicles(vehicles, tracks, {"e"}, 2) is None
    assert window_vehicles(vehicles, tracks, {"e"}, 0) is None
    assert window_vehicles(vehicles, tracks, set(), 1) is None


def test_the_boundary_must_hold_and_new_vehicles_come_last() -> None:
    vehicles = _vehicles(20.0, {"a": 0.0, "c": 8.0, "e": 19.0})
    tracks = {"a": _track(80.0, None), "c": _track(88.0, None)}
    assert window_vehicles(vehicles, {**tracks, "a": _track(80.0, None, "chase")}, {"e"}, 1) is None
    assert window_vehicles(vehicles, tracks, {"c"}, 1) is None  # a new vehicle ahead of a planned one
    assert window_vehicles(vehicles, {"a": tracks["a"]}, {"e"}, 1) is None  # a vehicle without a plan
    unranked = [dataclasses.replace(v, order_s=None) for v in vehicles]
    assert window_vehicles(unranked, tracks, {"e"}, 1) is None


def test_a_boundary_in_the_anchor_s_platoon_counts_the_anchor_s_members() -> None:
    anchor = PairingVehicle("p", None, THROUGH, passed_at_s=19.0, members_ahead=2)
    vehicles = [anchor, *_vehicles(20.0, {"a": 0.0, "b": 2.0, "c": 8.0, "e": 19.0})]
    tracks = {"a": _track(80.0, "p"), "b": _track(81.0, "a"), "c": _track(88.0, None)}
    window, fixed = window_vehicles(vehicles, tracks, {"e"}, 1)
    assert fixed == ("a", "b") and window[0].vehicle_id == "b"
    assert window[0].members_ahead == 2 + 2  # two ahead of p, then p and a


def test_the_window_finds_the_full_re_pairing_when_that_keeps_the_plans_ahead() -> None:
    now, s = 20.0, settings(max_platoon_size=3)
    zone = {"a": 0.0, "b": 3.0, "c": 6.0, "d": 10.0, "f": 14.0}
    before = solve_pairing(now, _vehicles(now, zone), s)
    later = now + 10.0
    grown = _vehicles(later, {**zone, "g": 29.0})
    full = solve_pairing(later, grown, s)
    tracks = _tracks(before)
    window, fixed = window_vehicles(grown, tracks, {"g"}, 1)
    windowed = solve_pairing(later, window, s)
    full_slots = {
        vid: (p.arrival_s[k], p.vehicle_ids[k - 1] if k else None)
        for vid, (p, k) in full.assignments().items()
    }
    for vid in fixed:  # the full re-pairing keeps the plans ahead of the window ...
        assert full_slots[vid] == pytest.approx((tracks[vid].arrival_s, tracks[vid].predecessor_id))
    for vid, (p, k) in windowed.assignments().items():  # ... and the window finds the rest of it
        if vid in fixed:
            continue
        pred = p.vehicle_ids[k - 1] if k else None
        assert (p.arrival_s[k], pred) == pytest.approx(full_slots[vid])
    assert len(windowed.assignments()) - 1 + len(fixed) == len(full.assignments())


def test_a_window_covering_the_zone_re_pairs_as_the_full_pairing_in_closed_loop() -> None:
    trucks = lambda: [  # noqa: E731
        Truck("a", "main", 1.0),
        Truck("b", "ramp", 4.0),
        Truck("c", "main", 12.0),
        Truck("d", "ramp", 15.0),
        Truck("e", "main", 22.0),
    ]
    out = {}
    for window in (0, 1, 100):
        ctrl, plant = run(
            trucks(), until_s=160.0, platoon_gap_s=1.0, max_platoon_size=2, repair_window=window
        )
        out[window] = ([t.passed_s for t in plant.trucks], ctrl.stats())
    assert out[100][0] == out[0][0]  # the window covers every zone: the full re-pairing, same passages
    assert out[100][1]["window_pairings"] == 0 == out[0][1]["window_pairings"]
    assert out[1][1]["window_pairings"] > 0
    assert all(t is not None for t in out[1][0])
    assert out[1][1]["failures"] == 0 and out[1][1]["fallbacks"] == 0


def test_repair_window_is_validated() -> None:
    assert MpcController().repair_window == 0  # whole-zone re-pairing unless asked
    with pytest.raises(ConfigError, match="repair_window"):
        MpcController(repair_window=-1)
