"""The fuel ledger's arithmetic: step booking, zone intervals split at crossing times, η credits."""

from __future__ import annotations

import numpy as np
import pytest

from platoonopt.sumo.ledger import COORDINATION, CRUISE, ELSEWHERE, FuelLedger, zone_index

DT = 0.5


def _ledger(n_vehicles: int = 2, eta: float = 0.1, junctions: int = 2) -> tuple[FuelLedger, np.ndarray]:
    led = FuelLedger(DT, eta, junctions, capacity=1)  # capacity 1: growth is exercised too
    for k in range(n_vehicles):
        led.add(f"v{k}")
    return led, np.arange(n_vehicles)


def test_zone_index_two_per_junction() -> None:
    assert [zone_index(COORDINATION, 0), zone_index(CRUISE, 0), zone_index(COORDINATION, 2)] == [0, 1, 4]


def test_steps_book_rate_times_step_and_skip_insertion_step() -> None:
    led, slots = _ledger()
    led.begin_step(slots, np.array([1000.0, 2000.0]), departed=np.array([1]))  # v1 inserted now
    led.begin_step(slots, np.array([1000.0, 2000.0]))
    raw = led.vehicle_raw_g()
    assert raw.sum(axis=1) == pytest.approx([1.0, 1.0])  # v0: 2 steps of 0.5 g, v1: 1 step of 1 g
    assert raw[:, ELSEWHERE] == pytest.approx([1.0, 1.0])


def test_arrival_books_the_previous_step_once_more_and_closes_zones() -> None:
    led, slots = _ledger(1)
    led.begin_step(slots, np.array([4000.0]))
    led.enter(0, zone_index(CRUISE, 0), after_s=0.0)
    led.begin_step(slots, np.array([3000.0]))
    led.book_arrivals(np.array([0]))  # gone in the next step
    raw = led.vehicle_raw_g()[0]
    assert raw.sum() == pytest.approx(2.0 + 1.5 + 1.5)
    assert raw[CRUISE] == pytest.approx(3.0)
    assert led.junction_raw_g(CRUISE)[0] == pytest.approx(3.0)


def test_crossing_splits_the_step_at_the_crossing_time() -> None:
    led, slots = _ledger(1)
    z = zone_index(COORDINATION, 1)
    led.begin_step(slots, np.array([1000.0]))
    led.enter(0, z, after_s=0.2)  # entered 0.2 s before the end of a 0.5 s step
    for _ in range(3):
        led.begin_step(slots, np.array([1000.0]))
    led.leave(0, z, after_s=0.4)  # left 0.4 s before the end of the 4th step
    led.begin_step(slots, np.array([1000.0]))
    expected_g = (0.2 + 2 * DT + (DT - 0.4)) * 1.0  # 1000 mg/s = 1 g/s
    assert led.junction_raw_g(COORDINATION)[1] == pytest.approx(expected_g)
    raw = led.vehicle_raw_g()[0]
    assert raw[COORDINATION] == pytest.approx(expected_g)
    assert raw.sum() == pytest.approx(5 * DT)


def test_enter_twice_and_leave_outside_are_no_ops() -> None:
    led, slots = _ledger(1)
    z = zone_index(CRUISE, 0)
    led.begin_step(slots, np.array([1000.0]))
    assert led.leave(0, z) is False
    assert led.enter(0, z) is True
    assert led.enter(0, z) is False


def test_coordination_wins_where_zones_overlap() -> None:
    led, slots = _ledger(1)
    cruise_j0, coord_j1 = zone_index(CRUISE, 0), zone_index(COORDINATION, 1)
    led.begin_step(slots, np.array([1000.0]))  # 0.5 g elsewhere
    led.enter(0, cruise_j0)
    led.begin_step(slots, np.array([1000.0]))  # 0.5 g cruise only
    led.enter(0, coord_j1)
    led.begin_step(slots, np.array([1000.0]))  # 0.5 g in both
    led.leave(0, cruise_j0)
    led.begin_step(slots, np.array([1000.0]))  # 0.5 g coordination only
    led.finish()
    raw = led.vehicle_raw_g()[0]
    assert raw == pytest.approx([0.5, 1.0, 0.5])  # elsewhere, d1, d2
    assert led.junction_raw_g(CRUISE)[0] == pytest.approx(1.0)
    assert led.junction_raw_g(COORDINATION)[1] == pytest.approx(1.0)


def test_eta_credit_only_while_platooned_and_split_by_zone() -> None:
    led, slots = _ledger(2, eta=0.1)
    z = zone_index(CRUISE, 0)
    led.begin_step(slots, np.array([2000.0, 2000.0]))
    led.enter(1, z)
    led.begin_step(slots, np.array([2000.0, 2000.0]))
    led.mark_platooned(np.array([1]))  # v1 platooned in this step (inside the cruise zone)
    led.begin_step(slots, np.array([2000.0, 2000.0]))
    led.finish()
    raw, eff = led.vehicle_raw_g(), led.vehicle_effective_g()
    assert raw[0] == pytest.approx(eff[0])  # never platooned
    assert raw[1].sum() - eff[1].sum() == pytest.approx(0.1 * 1.0)
    assert raw[1, CRUISE] - eff[1, CRUISE] == pytest.approx(0.1)
    assert led.junction_raw_g(CRUISE)[0] - led.junction_effective_g(CRUISE)[0] == pytest.approx(0.1)
    both = led.vehicle_fuel_g()  # the two splits at once: the same arrays to the last bit
    assert np.array_equal(both[0], raw) and np.array_equal(both[1], eff)


def test_open_intervals_count_up_to_now() -> None:
    led, slots = _ledger(1)
    led.begin_step(slots, np.array([1000.0]))
    led.enter(0, zone_index(COORDINATION, 0), after_s=DT)  # at the start of the step
    assert led.vehicle_raw_g()[0, COORDINATION] == pytest.approx(0.5)
