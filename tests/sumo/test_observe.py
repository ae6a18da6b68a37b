"""Observed vehicle states on real SUMO: what the dataclass would hold, SUMO's leader only when wanted."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from platoonopt.controllers.base import Observation, VehicleState
from platoonopt.controllers.threshold import ThresholdController
from platoonopt.sumo.executor import execute
from tests.helpers.scripted import PARAMS, Scripted, joins_at_detection
from tests.helpers.sumo_net import Vehicle, merge_scenario

FIELDS = tuple(f.name for f in dataclasses.fields(VehicleState))


class _NoLeaders(Scripted):
    observes_leaders = False


def _states(tmp_path: Path, controller: Scripted) -> list[VehicleState]:
    trucks = [Vehicle("a", "main", 0.0), Vehicle("b", "main", 3.0), Vehicle("c", "ramp", 20.0)]
    built = merge_scenario(tmp_path, PARAMS, trucks)
    seen: list[VehicleState] = []

    def script(obs: Observation, memory: dict) -> list:
        seen.extend(obs.vehicles[v] for v in obs.vehicles)  # every vehicle, every tick
        return joins_at_detection(obs, {"b": "a"})

    controller.script = script
    execute(built, PARAMS, controller, seed=0, output_dir=tmp_path / controller.name)
    return seen


def test_states_are_those_the_dataclass_builds_and_leaders_are_read_only_when_wanted(
    tmp_path: Path,
) -> None:
    with_leaders = _states(tmp_path / "with", Scripted())
    assert any(s.leader_id is not None for s in with_leaders) and any(s.platooned for s in with_leaders)
    for s in with_leaders:
        assert tuple(vars(s)) == FIELDS  # every field, in order: nothing left to a class default
        built = VehicleState(**{k: getattr(s, k) for k in FIELDS})
        assert s == built and hash(s) == hash(built) and repr(s) == repr(built)
    without = _states(tmp_path / "without", _NoLeaders())
    assert len(without) == len(with_leaders)
    assert all(s.leader_id is None and s.leader_gap_m is None for s in without)
    blank = {"leader_id": None, "leader_gap_m": None}
    assert [dataclasses.replace(s, **blank) for s in with_leaders] == without  # nothing else differs


def test_the_threshold_rule_declares_it_looks_at_no_leader() -> None:
    assert ThresholdController.observes_leaders is False
