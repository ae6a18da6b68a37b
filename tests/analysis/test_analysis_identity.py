"""The offline analysis of ``compare i210`` gives the same floats, to the last bit, as recorded.

``tests/data/analysis_speed_i210.json`` holds, as ``repr`` floats, every result of
``benchmarks/analysis_speed.py``: i210's closed-loop thresholds and thresholds by size, the pair
model's Poisson optima at its truck rates, four junctions with interior optima and the clairvoyant
and network bounds of seed 0's demand. The values were recorded from the code as of commit 7492d0d,
before the analysis was made faster; any change of a result, however small, fails here.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest

from benchmarks.analysis_speed import (
    RECORDED,
    as_recorded,
    bound_inputs,
    bounds_part,
    differences,
    interior_part,
    poisson_part,
    scenario,
    thresholds_part,
)


@pytest.fixture(scope="module")
def recorded() -> dict:
    return json.loads(RECORDED.read_text())


@pytest.fixture(scope="module")
def i210():
    return scenario()


def test_i210_thresholds_and_poisson_optima_are_bit_identical(recorded, i210) -> None:
    closed = thresholds_part(i210)
    assert differences(as_recorded(closed), recorded["thresholds"]) == []
    rates = {jid: j["truck_rate_vph"] for jid, j in closed.items()}
    assert differences(as_recorded(poisson_part(i210, rates)), recorded["poisson"]) == []


def test_interior_optima_are_bit_identical(recorded) -> None:
    assert differences(as_recorded(interior_part()), recorded["interior"]) == []


def test_bounds_are_bit_identical(recorded, i210) -> None:
    with tempfile.TemporaryDirectory(prefix="platoonopt-identity-") as tmp:
        got = bounds_part(bound_inputs(i210, Path(tmp)))
    assert differences(as_recorded(got), recorded["bounds"]) == []
