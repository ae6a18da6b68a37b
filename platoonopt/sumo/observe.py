"""Vehicle states for one observation, read from SUMO only for the vehicles a controller looks at.

:class:`VehicleStates` is the ``Observation.vehicles`` mapping the executor hands to controllers: its
keys are all controlled vehicles in the network, and a vehicle's :class:`VehicleState` is read from
SUMO (speed, acceleration, edge, lane position; SUMO's leader within r1 for vehicles in a platoon
assignment or a coordination zone, unless the controller declares that it does not look at leaders,
``observes_leaders = False``) the first time it is looked up, then kept. A controller that only
needs the vehicles it is coordinating thus costs a few calls, one that iterates all of them gets all
of them. The mapping is only valid during the controller's ``decide`` call: afterwards the simulation
moves on, so looking up a state that was not read in time raises ``RuntimeError`` rather than
returning a later state.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping

from platoonopt.controllers.base import VehicleState
from platoonopt.sumo.backend import SumoConnection
from platoonopt.sumo.zones import ZoneMap


class VehicleStates(Mapping[str, VehicleState]):
    """Lazily read, then cached, states of the controlled vehicles in ``ids``."""

    def __init__(
        self,
        conn: SumoConnection,
        ids: tuple[str, ...],
        zones: ZoneMap,
        r1_m: float,
        platoon_info: Callable[[str], tuple[str | None, bool, bool, str | None]],
        time_s: float,
        leaders: bool = True,
    ) -> None:
        self._conn = conn
        self._ids = ids
        self._index = frozenset(ids)
        self._zones = zones
        self._r1_m = r1_m
        self._leaders = leaders
        # vehicle -> (platoon leader id, platooned, in a platoon, predecessor)
        self._platoon_info = platoon_info
        self._cache: dict[str, VehicleState] = {}
        self._live = True
        self.time_s = time_s

    def expire(self) -> None:
        """The simulation moved on: states not read so far can no longer be read."""
        self._live = False

    def __len__(self) -> int:
        return len(self._ids)

    def __iter__(self) -> Iterator[str]:
        return iter(self._ids)

    def __contains__(self, key: object) -> bool:
        return key in self._index

    def __getitem__(self, vehicle_id: str) -> VehicleState:
        state = self._cache.get(vehicle_id)
        if state is not None:
            return state
        if vehicle_id not in self._index:
            raise KeyError(vehicle_id)
        if not self._live:
            raise RuntimeError(
                f"the observation of t={self.time_s:g} s is no longer current; read states inside decide()"
            )
        state = self._cache[vehicle_id] = self._read(vehicle_id)
        return state

    def get(self, vehicle_id: str, default: VehicleState | None = None) -> VehicleState | None:
        """The state of ``vehicle_id`` (read now if not yet), ``default`` if it is not controlled."""
        state = self._cache.get(vehicle_id)
        if state is not None:
            return state
        return self[vehicle_id] if vehicle_id in self._index else default

    def _read(self, v: str) -> VehicleState:
        conn = self._conn
        edge = conn.road_id(v)
        junction_id, _, to_m, cruise_id, past_m = self._zones.where(edge, conn.lane_position_m(v))
        leader_of_platoon, platooned, in_platoon, predecessor = self._platoon_info(v)
        leader_id: str | None = None
        gap: float | None = None
        if self._leaders and (in_platoon or junction_id is not None):
            found = conn.leader(v, self._r1_m)
            if found and found[0] and found[1] <= self._r1_m:
                leader_id, gap = found[0], float(found[1])
        # VehicleState(...) without the frozen class's setattr per field (most of a read's Python
        # time): the same object, equal and of equal hash
        state = _new(VehicleState)
        state.__dict__.update(
            vehicle_id=v,
            speed_mps=conn.speed_mps(v),
            accel_mps2=conn.accel_mps2(v),
            edge_id=edge,
            junction_id=junction_id,
            dist_to_junction_m=to_m,
            cruise_junction_id=cruise_id,
            dist_past_junction_m=past_m,
            leader_id=leader_id,
            leader_gap_m=gap,
            platoon_leader_id=leader_of_platoon,
            platooned=platooned,
            predecessor_id=predecessor,
        )
        return state


_new = object.__new__


def read_all(states: Mapping[str, VehicleState]) -> dict[str, VehicleState]:
    """Every state now (for callers that need a plain dict)."""
    return {v: states[v] for v in states}
