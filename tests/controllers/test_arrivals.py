"""ArrivalTabulator against arrival_table: the same tables, for single vehicles and whole zones."""

from __future__ import annotations

import numpy as np
import pytest

from platoonopt.controllers.arrivals import ArrivalTabulator, family_tables
from platoonopt.controllers.maneuver import ManeuverLimits, arrival_table
from platoonopt.errors import ConfigError
from platoonopt.fuel import FuelModel

V0, V_CAP, V_MIN = 13.4112, 17.8816, 8.9408


@pytest.mark.parametrize("decel_mps2", [0.06, 0.9])  # gentle (on the polynomial) and hard (fuel cut)
@pytest.mark.parametrize("emission_class", ["HBEFA3/HDV_D_EU6", "HBEFA3/PC_G_EU4"])
def test_tables_equal_arrival_table(decel_mps2: float, emission_class: str) -> None:
    fuel = FuelModel.from_sumo(emission_class)
    limits = ManeuverLimits(V_MIN, V_CAP, 0.45, decel_mps2, V0)
    tab = ArrivalTabulator(limits, fuel)
    rng = np.random.default_rng(7)
    dists = np.concatenate([rng.uniform(0, 1100, 30), [0.0, 5.0, 40.0, 1000.0]])
    speeds = np.concatenate([rng.uniform(0, V_CAP, 30), [V0, V_MIN, V_CAP, V0]])
    speeds[::5] = V0  # start speeds on the grid (a duplicate cruise speed)
    for ref, got in zip(
        [arrival_table(d, v, limits, fuel) for d, v in zip(dists, speeds, strict=True)],
        tab.tables(list(dists), list(speeds)),
        strict=True,
    ):
        np.testing.assert_array_equal(got.cruise_speed_mps, ref.cruise_speed_mps)
        np.testing.assert_allclose(got.duration_s, ref.duration_s, rtol=0, atol=1e-9)
        np.testing.assert_allclose(got.fuel_g, ref.fuel_g, rtol=0, atol=1e-9)
        assert got.baseline_duration_s == pytest.approx(ref.baseline_duration_s, abs=1e-9)
        assert got.baseline_fuel_g == pytest.approx(ref.baseline_fuel_g, abs=1e-9)
    one = tab.table(500.0, 15.0)
    np.testing.assert_allclose(one.fuel_g, arrival_table(500.0, 15.0, limits, fuel).fuel_g, rtol=0, atol=1e-9)


def test_empty_zone_and_bad_inputs() -> None:
    tab = ArrivalTabulator(
        ManeuverLimits(V_MIN, V_CAP, 0.45, 0.9, V0), FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
    )
    assert tab.tables([], []) == []
    with pytest.raises(ConfigError, match="dist_m"):
        tab.tables([100.0, -1.0], [V0, V0])
    with pytest.raises(ConfigError, match="speed_mps"):
        tab.tables([100.0], [float("nan")])


def _same(a, b) -> None:
    """Two arrival tables equal to the bit."""
    for name in ("duration_s", "fuel_g", "cruise_speed_mps"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes()
    assert (a.baseline_duration_s, a.baseline_fuel_g) == (b.baseline_duration_s, b.baseline_fuel_g)


def test_family_tables_equal_each_tabulators_tables_to_the_bit() -> None:
    fuel = FuelModel.from_sumo("HBEFA3/HDV_D_EU6")
    tabs = [ArrivalTabulator(ManeuverLimits(V_MIN, V_CAP, 0.45, d, V0), fuel) for d in (0.06, 0.9)]
    rng = np.random.default_rng(3)
    dists = list(np.concatenate([rng.uniform(0, 1100, 25), [0.0, 3.0, 40.0]]))
    speeds = list(np.concatenate([rng.uniform(0, V_CAP, 25), [V0, V_CAP, 2.0]]))
    speeds[::4] = [V0] * len(speeds[::4])
    together = family_tables(tabs, dists, speeds)
    for tab, tables in zip(tabs, together, strict=True):
        for got, ref in zip(tables, tab.tables(dists, speeds), strict=True):
            _same(got, ref)
    other = ArrivalTabulator(ManeuverLimits(V_MIN, V_CAP, 0.3, 0.9, V0), fuel)  # another acceleration
    for got, ref in zip(
        family_tables([tabs[0], other], dists, speeds)[1], other.tables(dists, speeds), strict=True
    ):
        _same(got, ref)
    assert family_tables(tabs, [], []) == [[], []]
