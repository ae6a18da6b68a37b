"""The network bound: hindsight pairing across a cascade of two junctions, every platooned metre once."""

from __future__ import annotations

import pandas as pd
import pytest

from platoonopt.experiments.bound import clairvoyant_bound
from platoonopt.experiments.network_bound import network_bound
from tests.controllers.test_mpc_network import J1, J2, OFF_AT_J2, STAY
from tests.experiments.test_bound import FUEL, SETTINGS, V0

THETA = FUEL.theta_g_per_m(V0)
SAVING = 0.1 * THETA  # g per platooned metre


def detections(routes: dict[str, tuple[str, ...]], at_j1: dict[str, float]) -> pd.DataFrame:
    """Each vehicle detected at J1 and, if its route reaches J2, 2500 m later at V0 at J2."""
    rows = []
    for vid, t in at_j1.items():
        rows.append((vid, "J1", "main", t, V0, routes[vid]))
        if "J2_acc" in routes[vid]:
            rows.append((vid, "J2", "main", t + 2500.0 / V0, V0, routes[vid]))
    return pd.DataFrame(
        rows, columns=["vehicle_id", "junction_id", "branch", "time_s", "speed_mps", "route_edges"]
    )


def test_a_pair_through_both_junctions_is_credited_once_over_the_shared_road() -> None:
    det = detections({"a": STAY, "b": STAY}, {"a": 0.0, "b": 1.0})
    per_junction = clairvoyant_bound(det, [J1, J2], FUEL, SETTINGS)
    network = network_bound(det, [J1, J2], FUEL, SETTINGS)
    # per junction: D2 at J1 and again D2 at J2; network: the 3500 m to J2's cruising-zone end, once
    assert per_junction.delta_f2_g == pytest.approx(-2 * SAVING * 1000.0)
    assert network.delta_f2_g == pytest.approx(-SAVING * 3500.0)
    assert network.junctions.set_index("junction_id").loc["J2", "delta_f2_g"] == pytest.approx(0.0)
    assert network.fuel_bound_g(10_000.0) < per_junction.fuel_bound_g(10_000.0)


def test_a_pair_that_splits_at_the_next_off_ramp_is_credited_to_the_diverge() -> None:
    det = detections({"a": STAY, "b": OFF_AT_J2}, {"a": 0.0, "b": 1.0})
    network = network_bound(det, [J1, J2], FUEL, SETTINGS)
    assert network.delta_f2_g == pytest.approx(-SAVING * 2503.0)
    assert set(network.platoons["junction_id"]) == {"J1", "J2"}


def test_one_junction_is_the_per_junction_bound() -> None:
    det = detections({"a": STAY, "b": STAY, "c": STAY}, {"a": 0.0, "b": 1.0, "c": 9.0})
    det = det[det["junction_id"] == "J2"]
    assert network_bound(det, [J2], FUEL, SETTINGS).delta_g == pytest.approx(
        clairvoyant_bound(det, [J2], FUEL, SETTINGS).delta_g
    )
