"""One closed-loop simulation: step SUMO, book fuel, detect, observe, decide, apply commands.

Per SUMO step (``step_length_s``): one ``getIDList`` and one ``getFuelConsumption`` per vehicle
(mapped over the id tuple with libsumo's compiled getter) into the fuel ledger; one
``getLastStepVehicleIDs`` per zone edge (plus lane positions on edges a zone covers in part) for the
zone split; one ``getVehicleData`` per D1 detector for detection events (first passage of each CAV
per junction, time interpolated within the step by SUMO); the platoon manager's role switches; a
road check of the CAVs between a detector and their junction, for junction passages. Every
``control_period_s`` the controller gets an :class:`~platoonopt.controllers.base.Observation` and its
commands are applied here, and only here.

Commands: ``SetSpeed`` sets speed mode 95 (SUMO's default 31 plus "disregard the lane speed limit",
so a catching-up truck may exceed lane limit × speedFactor; its vType ``maxSpeed`` = V̂f still caps
it) and ``setSpeed(min(speed, v_cap_mps))``; a speed command to a member already switched to the
CACC follower type is ignored (the CACC model drives it). ``ReleaseSpeed`` sets ``setSpeed(-1)`` and
mode 31. ``JoinPlatoon`` / ``LeavePlatoon`` go to the :class:`~platoonopt.sumo.platoons.PlatoonManager`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from platoonopt.controllers.base import (
    Command,
    Controller,
    DetectionEvent,
    JoinPlatoon,
    JunctionPassage,
    LeavePlatoon,
    Observation,
    ReleaseSpeed,
    SetSpeed,
)
from platoonopt.errors import ConfigError
from platoonopt.layout import BuiltScenario, JunctionLayout
from platoonopt.params import RunParams
from platoonopt.sumo.backend import SPEED_MODE_COMMANDED, SPEED_MODE_DEFAULT, SumoConnection
from platoonopt.sumo.events import EventLog
from platoonopt.sumo.ledger import FuelLedger
from platoonopt.sumo.observe import VehicleStates
from platoonopt.sumo.platoons import PlatoonManager, Role
from platoonopt.sumo.zones import ZoneMap


@dataclass
class _Pending:
    """A detected CAV on its way to the junction."""

    junction_index: int
    branch: str
    approach_edge: str
    on_approach: bool = False


class ClosedLoop:
    """Runs one SUMO simulation under one controller; read the results off its attributes."""

    def __init__(
        self,
        conn: SumoConnection,
        built: BuiltScenario,
        params: RunParams,
        controller: Controller,
        *,
        progress: Callable[[float, float], None] | None = None,
    ) -> None:
        self.conn = conn
        self.built = built
        self.params = params
        self.controller = controller
        self.progress = progress
        self.dt_s = params.step_length_s
        self.steps_per_control = int(round(params.control_period_s / params.step_length_s))
        self.junctions: tuple[JunctionLayout, ...] = built.junctions
        self.events = EventLog()
        self.ledger = FuelLedger(self.dt_s, params.eta, len(self.junctions))
        lane = conn.lane
        self.zones = ZoneMap(self.junctions, lane.getLength, lane.getLinks, conn.edge.getLaneNumber)
        self.cav_types = frozenset({built.cav_type_id, built.cacc_type_id})
        self.platoons = PlatoonManager(
            conn,
            self.events,
            cav_type_id=built.cav_type_id,
            cacc_type_id=built.cacc_type_id,
            r1_m=params.r1_m,
            r2_m=params.r2_m,
            max_size=params.max_platoon_size,
            step_length_s=self.dt_s,
            release_speed=self._release_speed,
            v_cap_mps=params.v_cap_mps,
        )
        # per vehicle (by ledger slot)
        self.type_ids: list[str] = []
        self.depart_s: list[float] = []
        self.arrival_s: dict[int, float] = {}
        # controlled vehicles in the network: id -> route (edge ids)
        self.cav_routes: dict[str, tuple[str, ...]] = {}
        self.all_cav_routes: dict[str, tuple[str, ...]] = {}
        self._detected: set[tuple[str, int]] = set()
        self._pending: dict[str, list[_Pending]] = {}
        self._commanded: dict[str, float] = {}
        self._detections: list[DetectionEvent] = []
        self._passages: list[JunctionPassage] = []
        self._exited: list[str] = []
        self._detectors = [
            (j, branch, det)
            for j, jl in enumerate(self.junctions)
            for branch, dets in jl.detectors.items()
            for det in dets
        ]
        self.collisions = 0
        self.colliding_vehicles = 0
        self.teleports = 0
        self.steps = 0
        self.time_s = 0.0
        self.detections_per_junction = np.zeros((len(self.junctions), 2), dtype=int)  # main, ramp
        self.passages_per_junction = np.zeros(len(self.junctions), dtype=int)

    # ---------------------------------------------------------------- the loop
    def run(self, end_s: float) -> None:
        """Step until ``end_s`` (or until no vehicle is left to come)."""
        sim = self.conn.simulation
        report_every = max(1, int(round(10.0 / self.dt_s)))
        while self.time_s < end_s - 1e-9 and (self.steps == 0 or sim.getMinExpectedNumber() > 0):
            self.step()
            if self.steps % self.steps_per_control == 0:
                self.control()
            if self.progress is not None and self.steps % report_every == 0:
                self.progress(self.time_s, end_s)
        if self.progress is not None:
            self.progress(self.time_s, end_s)

    def step(self) -> None:
        conn, ledger, sim = self.conn, self.ledger, self.conn.simulation
        conn.step()
        self.steps += 1
        t = self.time_s = sim.getTime()
        departed = sim.getDepartedIDList()
        for v in departed:
            self._on_depart(v, t)
        arrived = sim.getArrivedIDList()
        if arrived:
            ledger.book_arrivals(ledger.slots(arrived))
            for v in arrived:
                self._on_arrive(v, t)
        ids = conn.vehicle.getIDList()
        slots = ledger.slots(ids)
        ledger.begin_step(slots, np.fromiter(map(conn.fuel_mg_s, ids), dtype=float, count=len(ids)))
        if departed:
            ledger.skip_departures(ledger.slots(departed))
        if self.platoons.has_followers:
            platooned = self.platoons.update(t, self.cav_routes)
            if platooned:
                ledger.mark_platooned(ledger.slots(platooned))
        self._book_zones()
        ledger.end_step(slots)
        self._read_detectors(t)
        if self._pending:
            self._check_passages(t)
        collisions = sim.getCollisions()
        if collisions:
            self.collisions += len(collisions)
            self.colliding_vehicles += sim.getCollidingVehiclesNumber()
        self.teleports += sim.getStartingTeleportNumber()

    def _book_zones(self) -> None:
        conn, ledger, zones = self.conn, self.ledger, self.zones
        for edge in zones.edges:
            ids = conn.edge_vehicle_ids(edge)
            if not ids:
                continue
            slots = ledger.slots(ids)
            pos = None
            if zones.needs_position[edge]:
                pos = np.fromiter(map(conn.lane_position_m, ids), dtype=float, count=len(ids))
            for piece in zones.pieces_by_edge[edge]:
                if piece.full or pos is None:
                    inside = slots
                else:
                    seg = piece.segment
                    inside = slots[(pos >= seg.start_m) & (pos <= seg.end_m)]
                ledger.set_members(piece.z, inside)
        # split the steps in which vehicles crossed a zone boundary by the distance on each side
        step_m = self.dt_s
        for z, entered, left in ledger.crossings():
            for slots, entering in ((entered, True), (left, False)):
                if not slots.size:
                    continue
                fraction = np.empty(slots.size)
                for k, slot in enumerate(slots):
                    v = ledger.ids[slot]
                    moved = conn.speed_mps(v) * step_m
                    edge, pos = conn.road_id(v), conn.lane_position_m(v)
                    if moved <= 1e-9:
                        fraction[k] = 1.0 if entering else 0.0
                    elif entering:
                        into = zones.distance_into_m(z, edge, pos)
                        fraction[k] = 1.0 if into is None else into / moved
                    else:
                        fraction[k] = 1.0 - zones.distance_beyond_m(z, edge, pos) / moved
                ledger.set_inside_fraction(z, slots, fraction)

    def _on_depart(self, v: str, t: float) -> None:
        slot = self.ledger.add(v)
        type_id = self.conn.vehicle.getTypeID(v)
        self.type_ids.append(type_id)
        self.depart_s.append(t)
        assert slot == len(self.type_ids) - 1
        if type_id in self.cav_types:
            route = tuple(self.conn.vehicle.getRoute(v))
            self.cav_routes[v] = route
            self.all_cav_routes[v] = route

    def _on_arrive(self, v: str, t: float) -> None:
        slot = self.ledger.slot_of.get(v)
        if slot is None:
            return
        self.arrival_s[slot] = t
        if v in self.cav_routes:
            del self.cav_routes[v]
            self.platoons.on_exit(t, v)
            self._pending.pop(v, None)
            self._commanded.pop(v, None)
            self._exited.append(v)

    def _read_detectors(self, t: float) -> None:
        get_data = self.conn.inductionloop.getVehicleData
        for j, branch, det in self._detectors:
            for row in get_data(det):
                v = row[0]
                if v not in self.cav_routes or (v, j) in self._detected:
                    continue
                self._detected.add((v, j))
                self._on_detection(v, j, branch, float(row[2]) if row[2] >= 0 else t)

    def _on_detection(self, v: str, j: int, branch: str, entry_s: float) -> None:
        layout = self.junctions[j]
        route = self.cav_routes[v]
        index = self.conn.vehicle.getRouteIndex(v)
        remaining = route[max(index, 0) :]
        speed = self.conn.speed_mps(v)
        dist = layout.coordination_zone[branch][0].offset_m  # the detector sits at the zone's start
        event = DetectionEvent(v, layout.junction_id, branch, entry_s, speed, dist, remaining)
        self._detections.append(event)
        self.detections_per_junction[j, 0 if branch == "main" else 1] += 1
        self.events.add(entry_s, "detection", v, junction_id=layout.junction_id, branch=branch, value=speed)
        approach = layout.approach_edges[branch]
        if approach in remaining and layout.merge_edge in remaining:
            self._pending.setdefault(v, []).append(_Pending(j, branch, approach))

    def _check_passages(self, t: float) -> None:
        conn = self.conn
        for v in list(self._pending):
            road = conn.road_id(v)
            waiting = []
            for p in self._pending[v]:
                if road == p.approach_edge:
                    p.on_approach = True
                    waiting.append(p)
                elif p.on_approach:
                    self._on_passage(v, p, road, t)
                elif road.startswith(":") or self.zones.locate(road, conn.lane_position_m(v)).junction_id:
                    waiting.append(p)  # still upstream in the zone
                else:
                    layout = self.junctions[p.junction_index]
                    self.events.add(
                        t, "left_zone", v, junction_id=layout.junction_id, branch=p.branch, detail=road
                    )
            if waiting:
                self._pending[v] = waiting
            else:
                del self._pending[v]

    def _on_passage(self, v: str, p: _Pending, road: str, t: float) -> None:
        layout = self.junctions[p.junction_index]
        past = self.zones.locate(road, self.conn.lane_position_m(v)).dist_past_junction_m or 0.0
        speed = self.conn.speed_mps(v)
        crossed = t - min(past / speed, self.dt_s) if speed > 0.1 else t
        self._passages.append(JunctionPassage(v, layout.junction_id, p.branch, crossed))  # type: ignore[arg-type]
        self.passages_per_junction[p.junction_index] += 1
        self.events.add(crossed, "passage", v, junction_id=layout.junction_id, branch=p.branch, value=speed)

    # ---------------------------------------------------------------- control
    def control(self) -> None:
        t = self.time_s
        states = VehicleStates(
            self.conn, tuple(self.cav_routes), self.zones, self.params.r1_m, self._platoon_info, t
        )
        obs = Observation(
            time_s=t,
            detections=tuple(self._detections),
            passages=tuple(self._passages),
            vehicles=states,
            exited=tuple(self._exited),
        )
        self._detections.clear()
        self._passages.clear()
        self._exited.clear()
        commands = self.controller.decide(obs)
        states.expire()
        if commands:
            self.apply(t, commands)

    def _platoon_info(self, v: str) -> tuple[str | None, bool, bool]:
        pm = self.platoons
        return pm.platoon_leader(v), pm.is_platooned(v), pm.in_platoon(v)

    def apply(self, t: float, commands: Sequence[Command]) -> None:
        """Turn controller commands into SUMO calls (the only place that does)."""
        vehicle = self.conn.vehicle
        for cmd in commands:
            if isinstance(cmd, SetSpeed):
                v = cmd.vehicle_id
                if v not in self.cav_routes or self.platoons.role(v) is Role.FOLLOWER:
                    continue
                speed = min(max(float(cmd.speed_mps), 0.0), self.params.v_cap_mps)
                previous = self._commanded.get(v)
                if previous is None:
                    vehicle.setSpeedMode(v, SPEED_MODE_COMMANDED)
                    self.events.add(t, "speed_command", v, value=speed)
                if previous is None or abs(previous - speed) > 1e-9:
                    vehicle.setSpeed(v, speed)
                    self._commanded[v] = speed
            elif isinstance(cmd, ReleaseSpeed):
                self._release_speed(t, cmd.vehicle_id)
            elif isinstance(cmd, JoinPlatoon):
                self.platoons.join(t, cmd.vehicle_id, cmd.leader_id, cmd.junction_id, self.cav_routes)
            elif isinstance(cmd, LeavePlatoon):
                self.platoons.leave(t, cmd.vehicle_id)
            else:
                raise ConfigError(
                    "controller", f"{self.controller.name!r} returned an unknown command {cmd!r}"
                )

    def _release_speed(self, t: float, v: str) -> None:
        if self._commanded.pop(v, None) is None or v not in self.cav_routes:
            return
        self.conn.vehicle.setSpeed(v, -1)
        self.conn.vehicle.setSpeedMode(v, SPEED_MODE_DEFAULT)
        self.events.add(t, "speed_release", v)
