"""Which vehicles can be inside a coordination zone now: the MPC reads only their states.

``Observation.vehicles`` holds every controlled vehicle in the network, and the executor reads a
vehicle's state from SUMO the first time it is looked up (:mod:`platoonopt.sumo.observe`); reading all
of them every control period costs more than the rest of a period without a re-plan. A vehicle enters
a coordination zone by passing its detector (a :class:`~platoonopt.controllers.base.DetectionEvent`)
or by entering the network inside it, so :class:`ZoneWatch` reads

- every vehicle the first time it appears in the observation,
- every vehicle detected at a junction until it passes that junction or leaves the network, and
- every vehicle whose last read state lay inside a coordination zone, until a read shows it outside,

and returns the zones from those states: the same vehicles as a scan of all states, at the cost of
the vehicles near the junctions.
"""

from __future__ import annotations

from platoonopt.controllers.base import Observation, VehicleState


class ZoneWatch:
    """The controlled vehicles inside each coordination zone, read from the vehicles that can be there."""

    def __init__(self) -> None:
        self._known: set[str] = set()  # vehicles seen in an observation (read once at first sight)
        self._detected: dict[str, str] = {}  # vehicle -> junction it was detected at, not yet passed
        self._inside: set[str] = set()  # vehicles whose last read state lay in a coordination zone

    def zones(self, obs: Observation) -> dict[str, list[VehicleState]]:
        """Junction id -> the states of the controlled vehicles inside its coordination zone."""
        detected = self._detected
        for event in obs.detections:
            detected[event.vehicle_id] = event.junction_id
        for passage in obs.passages:
            if detected.get(passage.vehicle_id) == passage.junction_id:
                del detected[passage.vehicle_id]
        for vid in obs.exited:
            detected.pop(vid, None)
            self._inside.discard(vid)
            self._known.discard(vid)
        vehicles = obs.vehicles
        known = self._known
        watched = set(detected) | self._inside
        for vid in vehicles:
            if vid not in known:
                known.add(vid)
                watched.add(vid)
        zones: dict[str, list[VehicleState]] = {}
        inside: set[str] = set()
        for vid in watched:
            state = vehicles.get(vid)
            if state is None:
                continue
            if state.junction_id is not None and state.dist_to_junction_m is not None:
                zones.setdefault(state.junction_id, []).append(state)
                inside.add(vid)
        self._inside = inside
        return zones
