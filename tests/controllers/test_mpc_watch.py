"""ZoneWatch: the zones from the states of the vehicles that can be in one, as a scan of all states."""

from platoonopt.controllers.base import DetectionEvent, JunctionPassage, Observation, VehicleState
from platoonopt.controllers.mpc_watch import ZoneWatch


class CountingStates(dict):
    """A plain mapping of states that records which vehicles were looked up."""

    def __init__(self, states: dict[str, VehicleState]) -> None:
        super().__init__(states)
        self.read: set[str] = set()

    def __getitem__(self, key: str) -> VehicleState:
        self.read.add(key)
        return super().__getitem__(key)

    def get(self, key: str, default=None):
        return self[key] if key in self else default


def state(vid: str, junction: str | None, dist_m: float | None) -> VehicleState:
    return VehicleState(vid, 13.4, 0.0, "e", junction, dist_m)


def scan(states: dict[str, VehicleState]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for s in states.values():
        if s.junction_id is not None and s.dist_to_junction_m is not None:
            out.setdefault(s.junction_id, set()).add(s.vehicle_id)
    return out


def as_sets(zones: dict[str, list[VehicleState]]) -> dict[str, set[str]]:
    return {j: {s.vehicle_id for s in states} for j, states in zones.items()}


def test_zones_match_a_scan_and_skip_vehicles_outside_every_zone():
    watch = ZoneWatch()
    # t=1: "a" upstream of every zone, "b" inserted inside J1's zone (never detected)
    first = CountingStates({"a": state("a", None, None), "b": state("b", "J1", 400.0)})
    assert as_sets(watch.zones(Observation(1.0, vehicles=first))) == scan(first) == {"J1": {"b"}}
    # t=2: "a" still outside: not read again; "b" read, it was inside
    second = CountingStates({"a": state("a", None, None), "b": state("b", "J1", 387.0)})
    assert as_sets(watch.zones(Observation(2.0, vehicles=second))) == scan(second)
    assert second.read == {"b"}
    # t=3: "a" detected at J1 and inside; "b" passed J1
    third = CountingStates({"a": state("a", "J1", 1000.0), "b": state("b", None, None)})
    obs = Observation(
        3.0,
        detections=(DetectionEvent("a", "J1", "main", 3.0, 13.4, 1000.0),),
        passages=(JunctionPassage("b", "J1", "main", 2.5),),
        vehicles=third,
    )
    assert as_sets(watch.zones(obs)) == scan(third) == {"J1": {"a"}}
    # t=4: "b" past the junction and outside every zone: no longer read
    fourth = CountingStates({"a": state("a", "J1", 987.0), "b": state("b", None, None)})
    assert as_sets(watch.zones(Observation(4.0, vehicles=fourth))) == scan(fourth)
    assert fourth.read == {"a"}


def test_a_detected_vehicle_is_read_until_it_passes_and_exits_are_forgotten():
    watch = ZoneWatch()
    watch.zones(Observation(1.0, vehicles=CountingStates({"a": state("a", None, None)})))
    # detected, but its state is not yet inside the zone: it is read on until it passes
    det = (DetectionEvent("a", "J1", "main", 2.0, 13.4, 1000.0),)
    states = CountingStates({"a": state("a", None, None)})
    assert watch.zones(Observation(2.0, detections=det, vehicles=states)) == {}
    states = CountingStates({"a": state("a", "J1", 990.0)})
    assert as_sets(watch.zones(Observation(3.0, vehicles=states))) == {"J1": {"a"}}
    gone = CountingStates({})
    assert watch.zones(Observation(4.0, vehicles=gone, exited=("a",))) == {}
    assert gone.read == set()
