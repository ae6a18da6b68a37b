"""CommandLedger's links taken at their first look-up in a period: the links an every-period
sync of all joined vehicles gives, wherever they are read."""

from __future__ import annotations

from platoonopt.controllers.base import JoinPlatoon, LeavePlatoon, Observation, VehicleState
from platoonopt.controllers.mpc_links import CommandLedger


def _obs(t: float, preds: dict[str, str | None]) -> Observation:
    states = {v: VehicleState(v, 13.0, 0.0, "e", predecessor_id=p) for v, p in preds.items()}
    return Observation(t, vehicles=states)


def test_links_follow_the_executor_where_read() -> None:
    ledger = CommandLedger(None)
    out: list = []
    ledger.sync(_obs(0.0, {"a": None, "b": None, "c": None}))
    ledger.set_membership("b", "a", "J", out)
    ledger.set_membership("c", "b", "J", out)
    assert [type(c) for c in out] == [JoinPlatoon, JoinPlatoon]
    # the executor split c off and moved b behind x (x joined in front of it): both seen when read
    ledger.sync(_obs(1.0, {"a": None, "b": "x", "c": None, "x": "a"}))
    assert ledger.joined.get("b") == "x"
    assert "c" not in ledger.joined
    # an entry not read for periods is what the last period makes of it
    ledger.sync(_obs(2.0, {"a": None, "b": None, "x": "a"}))
    ledger.sync(_obs(3.0, {"a": None, "b": "a", "x": "a"}))  # never happens without a join of b's
    ledger.sync(_obs(4.0, {"a": None, "b": None, "x": "a"}))
    assert ledger.joined.get("b") is None
    out.clear()
    ledger.set_membership("b", None, "J", out)
    assert out == []  # already alone: nothing to send
    ledger.set_membership("b", "a", "J", out)
    ledger.sync(_obs(5.0, {"a": None, "b": "a"}))
    assert ledger.joined.get("b") == "a"
    ledger.set_membership("b", None, "J", out)
    assert isinstance(out[-1], LeavePlatoon) and "b" not in ledger.joined
    ledger.forget("b")
    assert ledger.joined.pop("gone", None) is None


def test_links_copy_without_the_observation() -> None:
    import copy
    import pickle

    ledger = CommandLedger(None)
    ledger.sync(_obs(0.0, {"a": None, "b": None}))
    ledger.set_membership("b", "a", "J", [])
    for twin in (copy.deepcopy(ledger.joined), pickle.loads(pickle.dumps(ledger.joined))):
        assert dict(twin) == {"b": "a"} and twin._obs is None
