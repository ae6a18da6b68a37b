"""The boundary loops' aggregation period does not change what the closed loop reads from them."""

from __future__ import annotations

import pytest

import platoonopt.sumo.boundaries as boundaries
from platoonopt.sumo.executor import run


def _run() -> tuple[dict, str]:
    result = run("single-junction", "threshold", seed=3, overrides={"duration_s": 400.0, "threshold_s": 15.0})
    summary = {k: v for k, v in result.summary.items() if not k.endswith("wall_s") and k != "wall_time_s"}
    return summary, result.events.to_csv()  # text: the NaN of events without a value compare equal


def test_a_period_of_one_step_or_a_day_gives_the_same_run(monkeypatch: pytest.MonkeyPatch) -> None:
    default = _run()
    for period_s in (0.5, 86400.0):  # one step; longer than any run (every crossing kept)
        monkeypatch.setattr(boundaries, "LOOP_PERIOD_S", period_s)
        assert _run() == default, period_s
    assert default[0]["platoons_formed"] > 0 and default[0]["detections"] > 0


def test_the_detectors_stand_ins_are_read_and_give_the_same_run(monkeypatch: pytest.MonkeyPatch) -> None:
    from platoonopt.sumo.loop import ClosedLoop

    read: list[tuple[str, ...]] = []
    stand_in_id = ClosedLoop._read_id

    def recording(self: ClosedLoop, lp: boundaries.BoundaryLoop) -> str:
        loop_id = stand_in_id(self, lp)
        if lp.detector is not None:
            read.append((loop_id, lp.detector))
        return loop_id

    monkeypatch.setattr(ClosedLoop, "_read_id", recording)
    default = _run()
    assert read and all(loop_id == f"zb_{det}" for loop_id, det in read)  # SUMO has both on one spot
    monkeypatch.setattr(ClosedLoop, "_read_id", lambda self, lp: lp.detector or lp.loop_id)
    assert _run() == default  # the scenario's own detectors, period a day
