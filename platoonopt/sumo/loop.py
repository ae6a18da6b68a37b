"""One closed-loop simulation: step SUMO, book fuel, detect, observe, decide, apply commands.

Per SUMO step (``step_length_s``): one ``getFuelConsumption`` per vehicle, mapped over the tuple of
vehicles in the network (kept from SUMO's departed/arrived lists, so no ``getIDList``) with
libsumo's compiled getter, into the fuel ledger; one ``getLastStepVehicleNumber`` per zone boundary
loop (:mod:`platoonopt.sumo.boundaries`, the D1 detectors among them) and, for the few loops with a
vehicle on them, ``getVehicleData`` (SUMO collects the same vehicles for both), which gives SUMO's
interpolated crossing times for the zone split, the detection events (first passage of each CAV per
junction) and the junction passages (a CAV crossing the end of an approach edge); the platoon
manager's role switches. Every ``control_period_s`` the controller gets an
:class:`~platoonopt.controllers.base.Observation`; its commands are applied by
:class:`~platoonopt.sumo.commands.CommandApplier`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from itertools import compress

import numpy as np

from platoonopt.controllers.base import Command, Controller, DetectionEvent, JunctionPassage, Observation
from platoonopt.params import RunParams
from platoonopt.scenario.built import BuiltScenario, JunctionLayout
from platoonopt.sumo.backend import SumoConnection
from platoonopt.sumo.boundaries import BoundaryLoop
from platoonopt.sumo.commands import CommandApplier
from platoonopt.sumo.events import EventLog
from platoonopt.sumo.gui import GuiView, truck_roles
from platoonopt.sumo.incidents import IncidentLog
from platoonopt.sumo.ledger import FuelLedger
from platoonopt.sumo.observe import VehicleStates
from platoonopt.sumo.platoons import PlatoonManager
from platoonopt.sumo.zones import ZoneMap


class ClosedLoop:
    """Runs one SUMO simulation under one controller; read the results off its attributes."""

    def __init__(
        self,
        conn: SumoConnection,
        built: BuiltScenario,
        params: RunParams,
        controller: Controller,
        loops: Sequence[BoundaryLoop],
        *,
        progress: Callable[[float, float], None] | None = None,
    ) -> None:
        self.conn = conn
        self.built = built
        self.params = params
        self.controller = controller
        self.progress = progress
        #: the live sumo-gui view (:class:`~platoonopt.sumo.gui.GuiView`), when watching the run
        self.view: GuiView | None = None
        self.dt_s = params.step_length_s
        self.steps_per_control = int(round(params.control_period_s / params.step_length_s))
        self.junctions: tuple[JunctionLayout, ...] = built.junctions
        self.events = EventLog()
        self.incidents = IncidentLog()
        self.electric = params.powertrain == "electric"
        # electric trucks: SUMO simulates drafting (drag-reduced band types), so no η credit
        self.ledger = FuelLedger(self.dt_s, 0.0 if self.electric else params.eta, len(self.junctions))
        lane = conn.lane
        self.zones = ZoneMap(self.junctions, lane.getLength, lane.getLinks, conn.edge.getLaneNumber)
        self.cav_types = frozenset({built.cav_type_id, built.cacc_type_id})
        self.commands = CommandApplier(conn, self.events, params.v_cap_mps)
        # SUMO's leader (VehicleState.leader_id, leader_gap_m) is read unless the controller declares
        # it does not look at it
        self._observes_leaders = bool(getattr(controller, "observes_leaders", True))
        self.platoons = PlatoonManager(
            conn,
            self.events,
            cav_type_id=built.cav_type_id,
            cacc_type_id=built.cacc_type_id,
            r1_m=params.r1_m,
            r2_m=params.r2_m,
            max_size=params.max_platoon_size,
            step_length_s=self.dt_s,
            release_speed=self.commands.release,
            v_cap_mps=params.v_cap_mps,
            drafting=self.electric,
        )
        self.commands.platoons = self.platoons
        self._d1 = {
            det: (j, branch)
            for j, jl in enumerate(self.junctions)
            for branch, dets in jl.detectors.items()
            for det in dets
        }
        read_ids = [self._read_id(lp) for lp in loops]
        for lp, loop_id in zip(loops, read_ids, strict=True):
            if lp.detector is not None and lp.detector in self._d1:
                self._d1[loop_id] = self._d1[lp.detector]
        self._loops = [
            (loop_id, tuple(lp.roles), lp.passage) for lp, loop_id in zip(loops, read_ids, strict=True)
        ]
        self._loop_ids = tuple(read_ids)
        self._loop_range = range(len(self._loop_ids))
        # per vehicle (by ledger slot)
        self.type_ids: list[str] = []
        self.depart_s: list[float] = []
        self.arrival_s: dict[int, float] = {}
        self._alive: dict[str, int] = {}  # vehicles in the network -> slot
        self._ids: tuple[str, ...] = ()
        self._slots = np.zeros(0, dtype=np.intp)
        # controlled vehicles in the network: id -> route (edge ids)
        self.cav_routes: dict[str, tuple[str, ...]] = {}
        self._detected: set[tuple[str, int]] = set()
        self._passed: set[tuple[str, int]] = set()
        self._detections: list[DetectionEvent] = []
        self._passages: list[JunctionPassage] = []
        self._exited: list[str] = []
        self.collisions = 0
        self.colliding_vehicles = 0
        self.teleports = 0
        self.steps = 0
        self.time_s = 0.0
        self.controller_wall_s = 0.0
        self.detections_per_junction = np.zeros((len(self.junctions), 2), dtype=int)  # main, ramp
        self.passages_per_junction = np.zeros(len(self.junctions), dtype=int)

    # ---------------------------------------------------------------- the loop
    def run(self, end_s: float) -> None:
        """Step until ``end_s`` (or until no vehicle is left to come), then close the zone books."""
        for observation in self.control_points(end_s):
            self.decide_and_apply(observation)
            if self.view is not None and self.view.update(self.time_s, truck_roles(self)):
                break
        self.finish(end_s)

    def control_points(self, end_s: float) -> Iterator[Observation]:
        """Step SUMO as :meth:`run` does, yielding the observation of every control instant.

        The caller decides on each observation and applies the commands (:meth:`apply`) before it
        asks for the next one; :meth:`run` does it with the controller, a learning environment with
        its agent's actions (:mod:`platoonopt.envs`). Call :meth:`finish` after the last one.
        """
        sim = self.conn.simulation
        report_every = max(1, int(round(10.0 / self.dt_s)))
        while self.time_s < end_s - 1e-9 and (self.steps == 0 or sim.getMinExpectedNumber() > 0):
            self.step()
            if self.steps % self.steps_per_control == 0:
                yield self.observe()
            if self.progress is not None and self.steps % report_every == 0:
                self.progress(self.time_s, end_s)

    def finish(self, end_s: float) -> None:
        """Close the zone books (and the view) at the end of the run."""
        self.ledger.finish()
        if self.view is not None:
            self.view.finish()
        if self.progress is not None:
            self.progress(self.time_s, end_s)

    def step(self) -> None:
        conn, ledger, sim = self.conn, self.ledger, self.conn.simulation
        conn.step()
        self.steps += 1
        t = self.time_s = sim.getTime()
        changed = False
        departed = sim.getDepartedIDList()
        arrived = sim.getArrivedIDList()
        if departed:
            gone = set(arrived)
            for v in departed:
                self._on_depart(v, gone)
            departed = tuple(v for v in departed if v not in gone)
            changed = True
        if arrived:
            ledger.book_arrivals(ledger.slots(arrived))
            for v in arrived:
                self._on_arrive(v, t)
            changed = True
        if changed:
            self._ids = tuple(self._alive)
            self._slots = np.fromiter(self._alive.values(), dtype=np.intp, count=len(self._alive))
        ids = self._ids
        rates = np.fromiter(map(conn.fuel_mg_s, ids), dtype=float, count=len(ids))
        ledger.begin_step(self._slots, rates, ledger.slots(departed) if departed else None)
        if self.electric:
            wh_s = np.fromiter(map(conn.electricity_wh_s, ids), dtype=float, count=len(ids))
            ledger.book_energy(self._slots, wh_s, ledger.slots(departed) if departed else None)
        if self.platoons.has_followers:
            platooned = self.platoons.update(t, self.cav_routes)
            if platooned:
                ledger.mark_platooned(ledger.slots(platooned))
        if departed:
            self._open_zones_at_departure(departed)
        self._read_loops(t)
        teleported = sim.getStartingTeleportIDList() if sim.getStartingTeleportNumber() else ()
        for v in teleported:
            self.teleports += 1
            ledger.close_all(ledger.slot_of[v])
        collisions = sim.getCollisions()
        if collisions:
            self.collisions += len(collisions)
            self.colliding_vehicles += sim.getCollidingVehiclesNumber()
        if collisions or teleported:
            self.incidents.record_step(t - self.dt_s, collisions, teleported)

    def _read_id(self, lp: BoundaryLoop) -> str:
        """The loop to read for ``lp``: a stand-in for a scenario detector only where SUMO has both
        on the same lane at the same position (they then see the same crossings)."""
        det = lp.detector
        if det is None:
            return lp.loop_id
        il = self.conn.inductionloop
        same = il.getLaneID(lp.loop_id) == il.getLaneID(det) and il.getPosition(lp.loop_id) == il.getPosition(
            det
        )
        return lp.loop_id if same else det

    def _on_depart(self, v: str, gone: set[str]) -> None:
        slot = self.ledger.add(v)
        self.depart_s.append(self.time_s)
        if v in gone:  # inserted and removed within one step: nothing to read
            self.type_ids.append("")
            return
        self._alive[v] = slot
        type_id = self.conn.vehicle.getTypeID(v)
        self.type_ids.append(type_id)
        if type_id in self.cav_types:
            self.cav_routes[v] = tuple(self.conn.vehicle.getRoute(v))

    def _open_zones_at_departure(self, departed: Sequence[str]) -> None:
        """Vehicles inserted inside a zone are in it from the start."""
        conn, ledger = self.conn, self.ledger
        for v in departed:
            edge = conn.road_id(v)
            if edge not in self.zones.pieces_by_edge:
                continue
            for z in self.zones.zones_at(edge, conn.lane_position_m(v)):
                ledger.enter(ledger.slot_of[v], z)

    def _on_arrive(self, v: str, t: float) -> None:
        self._alive.pop(v, None)
        slot = self.ledger.slot_of.get(v)
        if slot is None:
            return
        self.arrival_s[slot] = t
        if v in self.cav_routes:
            del self.cav_routes[v]
            self.platoons.on_exit(t, v)
            self.commands.forget(v)
            self._exited.append(v)

    def _read_loops(self, t: float) -> None:
        ledger = self.ledger
        since = t - self.dt_s - 1e-9
        # a count per loop (mapped, compiled); the data only of the few loops with a vehicle on them
        counts = list(map(self.conn.loop_vehicle_number, self._loop_ids))
        get_data = self.conn.loop_vehicle_data
        for k in compress(self._loop_range, counts):
            loop_id, roles, passage = self._loops[k]
            for row in get_data(loop_id):
                entry = row[2] if row[2] >= 0 else t
                if entry <= since:
                    continue  # still on the loop since an earlier step
                v = row[0]
                slot = ledger.slot_of.get(v)
                if slot is None or v not in self._alive:
                    continue
                after_s = t - entry
                for zone, sign in roles:
                    if sign > 0:
                        ledger.enter(slot, zone, after_s)
                    elif ledger.leave(slot, zone, after_s) and v in self.cav_routes and passage is None:
                        j = zone // 2
                        self.events.add(entry, "left_zone", v, junction_id=self.junctions[j].junction_id)
                if v in self.cav_routes:
                    d1 = self._d1.get(loop_id)
                    if d1 is not None and (v, d1[0]) not in self._detected:
                        self._detected.add((v, d1[0]))
                        self._on_detection(v, d1[0], d1[1], entry)
                    if passage is not None and (v, passage[0]) not in self._passed:
                        self._passed.add((v, passage[0]))
                        self._on_passage(v, passage[0], passage[1], entry)

    def _on_detection(self, v: str, j: int, branch: str, entry_s: float) -> None:
        layout = self.junctions[j]
        route = self.cav_routes[v]
        index = self.conn.vehicle.getRouteIndex(v)
        remaining = route[max(index, 0) :]
        speed = self.conn.speed_mps(v)
        dist = layout.coordination_zone[branch][0].offset_m  # the detector sits at the zone's start
        self._detections.append(
            DetectionEvent(v, layout.junction_id, branch, entry_s, speed, dist, remaining)
        )
        self.detections_per_junction[j, 0 if branch == "main" else 1] += 1
        self.events.add(entry_s, "detection", v, junction_id=layout.junction_id, branch=branch, value=speed)

    def _on_passage(self, v: str, j: int, branch: str, entry_s: float) -> None:
        layout = self.junctions[j]
        speed = self.conn.speed_mps(v)
        self._passages.append(JunctionPassage(v, layout.junction_id, branch, entry_s))  # type: ignore[arg-type]
        self.passages_per_junction[j] += 1
        self.events.add(entry_s, "passage", v, junction_id=layout.junction_id, branch=branch, value=speed)

    # ---------------------------------------------------------------- control
    def control(self) -> None:
        """One control instant: observe, let the controller decide, apply its commands."""
        self.decide_and_apply(self.observe())

    def observe(self) -> Observation:
        """The controller's observation now; detections, passages and exits since the last one."""
        t = self.time_s
        if self.platoons.drafting is not None:
            self.platoons.apply_drafting()
        states = VehicleStates(
            self.conn,
            tuple(self.cav_routes),
            self.zones,
            self.params.r1_m,
            self._platoon_info,
            t,
            leaders=self._observes_leaders,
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
        return obs

    def decide_and_apply(self, obs: Observation) -> None:
        """The controller's commands for ``obs``, applied (its wall time counted)."""
        wall0 = time.perf_counter()
        commands = self.controller.decide(obs)
        self.controller_wall_s += time.perf_counter() - wall0
        self.apply(obs, commands)

    def apply(self, obs: Observation, commands: Sequence[Command]) -> None:
        """Apply ``commands`` decided on ``obs`` (the current observation, which then expires)."""
        if isinstance(obs.vehicles, VehicleStates):
            obs.vehicles.expire()
        if commands:
            self.commands.apply(
                self.time_s, commands, self.cav_routes, getattr(self.controller, "name", "controller")
            )

    def _platoon_info(self, v: str) -> tuple[str | None, bool, bool, str | None]:
        return self.platoons.info(v)
