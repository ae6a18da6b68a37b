"""The optimizing controller: optimal pairing and QP speed profiles, re-planned in a receding horizon.

A plan of a junction is made from the measured states: the controlled vehicles inside its
coordination zone are paired optimally (:mod:`platoonopt.controllers.pairing`), each vehicle that must
change its arrival gets a QP speed profile to its planned junction passage
(:mod:`platoonopt.controllers.qp`), and its first move -- the profile's speed one control period
ahead -- is commanded. :meth:`MpcController.decide` (each control period) re-plans a junction when
something the pairing reads changed -- a detection, a passage off its planned time, a link the
executor changed, a vehicle leaving the zone -- or a vehicle strayed from its plan by more than
``replan_tol_m`` / ``replan_tol_mps``; otherwise the plan is kept and followed, a member off its
profile gets a new QP profile to the same slot, and a member whose slot a re-pairing keeps keeps its
profile (:mod:`platoonopt.controllers.replan`; ``replan_tol_m=0`` re-plans every period).
``JoinPlatoon`` puts each trailing member behind its predecessor in the plan;
a changed plan sends ``LeavePlatoon``/``JoinPlatoon``. A trailing member the pairing lets join late
(it cannot reach its slot; see ``late_join_s`` in :mod:`~platoonopt.controllers.pairing`) chases at
V̂f instead of following a QP profile. After the junction every trailing member closes on its
predecessor with the same law as the threshold rule (:mod:`platoonopt.controllers.closing`) until it
is platooned; other vehicles' speed commands are released there.

Planning deceleration. SUMO burns no fuel below its coasting deceleration, and ``setSpeed``-like
commands reach a commanded speed within one SUMO step, so a planned deceleration a is driven as
a·control_period/step. Gentle decelerations (90 % of the gentlest coasting threshold over
[v_min, V̂f], scaled by step/period) stay on the fuel polynomial, where the QP's surrogate holds;
with ``hard_braking`` (the default) the pairing prices the cheaper of the gentle and the hard
(up to decel, fuel cut) maneuver at every arrival time and the QP may brake at decel: gentle
braking alone leaves a follower little room to catch up, and the QP then often finds no profile
(measurements: ``docs/design/mpc.md``).
Re-planning stops ``hold_s`` before the junction: there the terminal speed dominates and the QP is
often infeasible.

Late joins. Since a CACC follower closes its gap within r1 in proportion to it
(:mod:`platoonopt.sumo.cacc`), joining late pays over long lags: ``late_join_s`` and
``anchor_window_s`` (how long after its passage a vehicle can still be the predecessor of planned
members) default to 60 s, and a late member may chase past the end of the shared road
(``chase_beyond_platoon``); ``docs/design/mpc.md`` has the fuel measured for each setting.

Cost model. Pairing, maneuver tables and the QP price ``context.fuel_model``, any
:class:`~platoonopt.consumption.CostModel`: the HBEFA fuel model, or in electric mode the electric
truck's battery energy, whose pairing also charges each member the join cost of the CACC closing
excursion (see ``join_gap_m`` for when members join there).

Fallback. A failed pairing or QP solve hands the vehicle to the paper's threshold rule: a
:class:`~platoonopt.controllers.threshold.ThresholdController` observes the same observations
(detections, passages, exits) and steers a vehicle only when it is handed one; its commands for
that vehicle are used. Counters and decision latencies are exposed by :meth:`MpcController.stats`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from platoonopt.controllers.arrivals import ArrivalTabulator
from platoonopt.controllers.base import (
    Command,
    ControlContext,
    JoinPlatoon,
    LeavePlatoon,
    Observation,
    ReleaseSpeed,
    SetSpeed,
    VehicleState,
    register_controller,
)
from platoonopt.controllers.closing import close_step
from platoonopt.controllers.maneuver import ArrivalTable, ManeuverLimits, envelope
from platoonopt.controllers.pairing import (
    InfeasiblePairing,
    PairingResult,
    PairingSettings,
    PairingVehicle,
    solve_pairing,
)
from platoonopt.controllers.qp import FuelSurrogate, ProfileLimits, SpeedProfileQP
from platoonopt.controllers.replan import JunctionPlan, PlanKey, Track
from platoonopt.controllers.threshold import ThresholdController
from platoonopt.errors import check_bool, check_range
from platoonopt.params import BOUNDS, RunParams

_DEFAULTS = RunParams()
#: With the electric truck a member planned behind a predecessor joins it (and may switch to CACC)
#: only within this time gap (s, at V0) or at the junction: see ``join_gap_m``.
ELECTRIC_JOIN_GAP_S = 3.0


@dataclass(frozen=True)
class _Member:
    """One planned member of a platoon: its state, arrival table and the planned time to arrival."""

    vehicle_id: str
    predecessor_id: str | None
    state: VehicleState
    table: ArrivalTable
    duration_s: float
    late: bool  # it cannot reach its slot and joins late by chasing


@dataclass
class _Passed:
    """The last controlled vehicle past a junction."""

    vehicle_id: str
    time_s: float
    route_edges: tuple[str, ...]


class MpcController:
    """Optimal pairing + QP speed profiles in closed loop, with the threshold rule as fallback.

    Args:
        v_min_mps: lowest speed a waiting platoon leader may be slowed to.
        platoon_gap_s: arrival spacing of consecutive members at the junction.
        max_platoon_size: largest platoon, leader included.
        n_steps: QP horizon length (steps of T/N, T the time left to the planned passage).
        jerk_mps3: jerk limit of the planned profiles.
        grid_step_s: time resolution of meeting times in the pairing.
        threshold_s: threshold r of the fallback rule (``None``: each junction's own).
        anchor_window_s: how long a vehicle past the junction can still be joined by planned members.
        keep_bonus_g: pairing credit (g) for keeping a link already commanded (hysteresis).
        late_join_s: largest lag (s) behind its slot at which a member may join by chasing (0: off).
        closing_time_s: time constant of closing the spacing after the junction.
        hard_braking: plan decelerations up to the trucks' decel (SUMO counts no fuel below the
            coasting cut) besides the gentle ones on the fuel polynomial; False keeps only the gentle.
        hold_s: planned time to the junction below which a commanded vehicle keeps its command
            instead of being re-planned (a profile that short is dominated by the terminal speed).
        chase_beyond_platoon: let a late member chase past the end of the road it shares with its
            predecessor (the chase then pays through speed alone, where fuel per metre falls with
            speed); False requires every late join to end in a platoon.
        join_gap_m: a planned member is told to join its predecessor only once it drives at most this
            far behind it (SUMO's leader gap) or when it passes the junction; until then its own profile
            brings it in. ``None``: join as soon as planned, except with a cost model in Wh (the electric
            truck), where it is :data:`ELECTRIC_JOIN_GAP_S` at V0: a joined member within r1 closes by the
            CACC law at up to V̂f, and every such speed excursion loses the recuperation share of its
            kinetic energy (``docs/design/drafting-in-sumo.md``).
    """

    name = "mpc"

    def __init__(
        self,
        v_min_mps: float = _DEFAULTS.v_min_mps,
        platoon_gap_s: float = _DEFAULTS.platoon_gap_s,
        max_platoon_size: int = _DEFAULTS.max_platoon_size,
        n_steps: int = 30,
        jerk_mps3: float = 1.0,
        grid_step_s: float = 0.1,
        threshold_s: float | None = None,
        anchor_window_s: float = 60.0,
        keep_bonus_g: float = 5.0,
        late_join_s: float = 60.0,
        closing_time_s: float = 5.0,
        hard_braking: bool = True,
        hold_s: float = 4.0,
        chase_beyond_platoon: bool = True,
        join_gap_m: float | None = None,
        replan_tol_m: float = 2.0,
        replan_tol_mps: float = 0.5,
    ) -> None:
        b = BOUNDS["v_min_mps"]
        self.v_min_mps = check_range("v_min_mps", v_min_mps, b.lo, b.hi, lo_open=True)
        b = BOUNDS["platoon_gap_s"]
        self.platoon_gap_s = check_range("platoon_gap_s", platoon_gap_s, b.lo, b.hi)
        b = BOUNDS["max_platoon_size"]
        self.max_platoon_size = int(check_range("max_platoon_size", max_platoon_size, b.lo, b.hi))
        self.n_steps = int(check_range("n_steps", n_steps, 2, 500))
        self.jerk_mps3 = check_range("jerk_mps3", jerk_mps3, 0, 100, lo_open=True)
        self.grid_step_s = check_range("grid_step_s", grid_step_s, 0.01, 5.0)
        self.anchor_window_s = check_range("anchor_window_s", anchor_window_s, 0, 600)
        self.keep_bonus_g = check_range("keep_bonus_g", keep_bonus_g, 0, 1e6)
        self.hard_braking = check_bool("hard_braking", hard_braking)
        self.hold_s = check_range("hold_s", hold_s, 0, 60)
        self.chase_beyond_platoon = check_bool("chase_beyond_platoon", chase_beyond_platoon)
        self.late_join_s = check_range("late_join_s", late_join_s, 0, 600)
        self.replan_tol_m = check_range("replan_tol_m", replan_tol_m, 0, 1000)
        self.replan_tol_mps = check_range("replan_tol_mps", replan_tol_mps, 0, 100)
        self.closing_time_s = check_range("closing_time_s", closing_time_s, 0, 600, lo_open=True)
        self.join_gap_m = None if join_gap_m is None else check_range("join_gap_m", join_gap_m, 0, 1000)
        self._fallback = ThresholdController(threshold_s, self.platoon_gap_s, self.max_platoon_size)
        self._ctx: ControlContext | None = None

    # ------------------------------------------------------------------ protocol
    def reset(self, context: ControlContext) -> None:
        from platoonopt.fuel import FuelModel

        self._ctx = context
        fuel = context.fuel_model or FuelModel.from_sumo(_DEFAULTS.cav_emission_class)
        self._fuel = fuel
        v_min = min(self.v_min_mps, context.v0_mps)
        self.gentle_decel_mps2 = planning_decel_mps2(fuel, context, v_min)
        self.planning_decel_mps2 = context.decel_mps2 if self.hard_braking else self.gentle_decel_mps2
        # the pairing's windows use 90 % of the acceleration, leaving the jerk-limited QP some slack
        self._maneuvers = tuple(
            ManeuverLimits(v_min, context.v_cap_mps, 0.9 * context.accel_mps2, 0.9 * decel, context.v0_mps)
            for decel in dict.fromkeys((self.gentle_decel_mps2, self.planning_decel_mps2))
        )
        self._tabulators = tuple(ArrivalTabulator(m, fuel) for m in self._maneuvers)
        limits = ProfileLimits(
            v_min, context.v_cap_mps, context.accel_mps2, self.planning_decel_mps2, self.jerk_mps3
        )
        self.surrogate = FuelSurrogate.fit(fuel, limits)
        self._qp = SpeedProfileQP(self.surrogate, limits, self.n_steps)
        self._settings = {
            j.junction_id: PairingSettings.for_junction(
                fuel,
                j.d2_m,
                j.downstream_m,
                gap_s=self.platoon_gap_s,
                max_platoon_size=self.max_platoon_size,
                eta=context.eta,
                v0_mps=context.v0_mps,
                v_cap_mps=context.v_cap_mps,
                grid_step_s=self.grid_step_s,
                keep_bonus_g=self.keep_bonus_g,
                late_join_s=self.late_join_s,
                chase_beyond_platoon=self.chase_beyond_platoon,
                value_of_time_g_per_s=context.value_of_time_g_per_s,
            )
            for j in context.junctions
        }
        self._fallback.reset(context)
        self._routes: dict[str, tuple[str, ...]] = {}
        self._detected: dict[str, float] = {}  # vehicle -> detection time (its FIFO rank)
        self._passed: dict[str, _Passed] = {}
        self._joined: dict[str, str] = {}  # vehicle -> predecessor we told the executor
        self._speed_set: set[str] = set()
        self._fb_join: dict[str, str | None] = {}
        self._plan_pred: dict[str, str | None] = {}
        self._chasing: set[str] = set()  # late members chasing their predecessor at V̂f
        self._deferred: dict[str, tuple[str, str]] = {}  # member -> (planned predecessor, junction)
        self._join_gap_m = self.join_gap_m
        if self._join_gap_m is None and getattr(fuel, "cost_unit", "g") == "Wh":
            self._join_gap_m = ELECTRIC_JOIN_GAP_S * context.v0_mps
        self._closing: dict[str, tuple[str, bool]] = {}  # follower past its junction -> (junction, seen zone)
        self._counts = dict(
            decisions=0,
            pairings=0,
            pairing_failures=0,
            solves=0,
            failures=0,
            fallbacks=0,
            late_joins=0,
            plans_kept=0,
            profiles_kept=0,
        )
        self._plans: dict[str, JunctionPlan] = {}
        self._latency_s: list[float] = []
        self._qp_s: list[float] = []

    def decide(self, observation: Observation) -> Sequence[Command]:
        start = time.perf_counter()
        ctx = self._context()
        # the fallback rule sees every observation; it steers a vehicle only when handed one
        self._observation = observation
        fb_commands = self._fallback.observe(observation)
        self._note_fallback_links(fb_commands)
        commands: list[Command] = []
        self._sync_links(observation)
        for event in observation.detections:
            self._routes[event.vehicle_id] = tuple(event.route_edges)
            self._detected[event.vehicle_id] = event.time_s
        for passage in sorted(observation.passages, key=lambda p: (p.time_s, p.vehicle_id)):
            self._on_passage(passage.vehicle_id, passage.junction_id, passage.time_s, commands)
        for vid in observation.exited:
            for store in (
                self._routes,
                self._detected,
                self._joined,
                self._fb_join,
                self._plan_pred,
                self._closing,
                self._deferred,
            ):
                store.pop(vid, None)
            self._speed_set.discard(vid)
            self._chasing.discard(vid)
            self._qp.forget(vid)
        zones: dict[str, list[VehicleState]] = {}
        for s in observation.vehicles.values():
            if s.junction_id is not None and s.dist_to_junction_m is not None:
                zones.setdefault(s.junction_id, []).append(s)
        for info in ctx.junctions:
            zone = sorted(zones.get(info.junction_id, ()), key=lambda s: s.vehicle_id)
            if zone:
                self._plan_junction(info.junction_id, zone, observation, fb_commands, commands)
            else:
                self._plans.pop(info.junction_id, None)
        for vid in sorted(self._closing):
            self._close(vid, observation, commands)
        for vid in sorted(self._speed_set - set(self._closing)):
            state = observation.vehicles.get(vid)
            if state is not None and state.dist_to_junction_m is None:
                # left a coordination zone without passing its junction (an off-ramp on the way)
                self._release(vid, commands)
                self._chasing.discard(vid)
        self._counts["decisions"] += 1
        self._latency_s.append(time.perf_counter() - start)
        return commands

    def stats(self) -> dict[str, object]:
        """Solver counters and decision latency (ms) of the current run."""
        lat = np.asarray(self._latency_s) * 1e3
        qp = np.asarray(self._qp_s) * 1e3
        out: dict[str, object] = dict(self._counts)
        out["latency_ms_median"] = float(np.median(lat)) if lat.size else float("nan")
        out["latency_ms_p99"] = float(np.percentile(lat, 99)) if lat.size else float("nan")
        out["qp_ms_median"] = float(np.median(qp)) if qp.size else float("nan")
        out["latency_ms"] = lat.tolist()
        return out

    # ------------------------------------------------------------------ planning
    def _context(self) -> ControlContext:
        if self._ctx is None:
            raise RuntimeError("MpcController.reset(context) must be called before decide()")
        return self._ctx

    def _sync_links(self, obs: Observation) -> None:
        """Take the links as the executor keeps them (it splits platoons itself, or refuses a join)."""
        for vid in sorted(self._joined):
            state = obs.vehicles.get(vid)
            if state is not None and state.predecessor_id != self._joined[vid]:
                if state.predecessor_id is None:
                    del self._joined[vid]
                else:
                    self._joined[vid] = state.predecessor_id

    def _on_passage(self, vid: str, jid: str, time_s: float, commands: list[Command]) -> None:
        planned = self._deferred.pop(vid, None)
        if planned is not None and planned[1] == jid:  # a deferred join: the member is at its slot
            self._set_membership(vid, planned[0], jid, commands)
        pred = self._joined.get(vid)
        self._passed[jid] = _Passed(vid, time_s, self._routes.get(vid, ()))
        self._chasing.discard(vid)
        if pred is not None:
            self._closing[vid] = (jid, False)  # it closes on its predecessor from here on
        elif vid in self._speed_set:
            commands.append(ReleaseSpeed(vid))
            self._speed_set.discard(vid)

    def _close(self, vid: str, obs: Observation, out: list[Command]) -> None:
        ctx = self._context()
        state = obs.vehicles.get(vid)
        pred = self._joined.get(vid)
        if state is None:
            return
        if state.dist_to_junction_m is not None:  # in the next coordination zone: its pairing decides
            del self._closing[vid]
            return
        jid, seen = self._closing[vid]
        if state.cruise_junction_id == jid and state.dist_past_junction_m is not None:
            self._closing[vid] = (jid, True)
        elif not seen:
            return  # inside the junction itself, between the zones: keep the last command
        step = close_step(
            state, obs.vehicles.get(pred) if pred else None, jid, self.platoon_gap_s, self.closing_time_s, ctx
        )
        if step.action == "hold":
            out.append(SetSpeed(vid, step.speed_mps))
            self._speed_set.add(vid)
            return
        del self._closing[vid]
        self._release(vid, out)
        if step.action == "leave" and pred is not None:
            out.append(LeavePlatoon(vid))
            self._joined.pop(vid, None)

    def _plan_junction(
        self, jid: str, zone: list[VehicleState], obs: Observation, fb: list[Command], out: list[Command]
    ) -> None:
        """Keep ``jid``'s plan if it holds, else pair its zone's vehicles and command each planned member."""
        anchor = self._anchor(jid, obs)
        key = self._plan_key(zone, anchor)
        previous = self._kept_plan(jid, key, zone, obs)
        if previous is not None:
            self._counts["plans_kept"] += 1
            self._follow_plan(previous, zone, jid, obs.time_s, out)
            # the links as they are after this period's commands (a deferred join made now)
            self._plans[jid] = dataclasses.replace(previous, key=self._plan_key(zone, anchor))
            return
        previous = self._plans.get(jid)
        vehicles, tables = self._pairing_vehicles(jid, zone, obs, anchor)
        plan = self._solve_pairing(jid, vehicles, obs.time_s)
        if plan is None:
            self._counts["pairing_failures"] += 1
            for s in zone:
                self._use_fallback(s.vehicle_id, jid, fb, out)
            self._plans.pop(jid, None)
            return
        states = {s.vehicle_id: s for s in zone}
        tracks: dict[str, Track | None] = {}
        for platoon in plan.platoons:
            for k, vid in enumerate(platoon.vehicle_ids):
                if k == 0 and platoon.anchored:
                    continue
                pred = platoon.vehicle_ids[k - 1] if k > 0 else None
                duration = tables[vid].clip(platoon.arrival_s[k] - obs.time_s)
                member = _Member(vid, pred, states[vid], tables[vid], duration, platoon.lag_s(k) > 0)
                tracks[vid] = self._command_member(member, k == 0, jid, obs.time_s, previous, fb, out)
        reusable = all(t is not None for t in tracks.values())
        self._plans[jid] = JunctionPlan(
            self._plan_key(zone, anchor),
            obs.time_s,
            {vid: t for vid, t in tracks.items() if t is not None},
            reusable,
        )

    def _kept_plan(
        self, jid: str, key: PlanKey, zone: list[VehicleState], obs: Observation
    ) -> JunctionPlan | None:
        """``jid``'s previous plan if it still holds (vehicles that passed on time dropped from it,
        members off their profiles re-solved to the same slot); ``None``: re-plan the junction."""
        previous = self._plans.get(jid)
        if previous is None:
            return None
        ctx = self._context()
        passed = {p.vehicle_id: p.time_s for p in obs.passages if p.junction_id == jid}
        tol_s = max(self.replan_tol_m / ctx.v0_mps, self._settings[jid].step_s)
        plan = previous.after_leaving(set(key.vehicle_ids), passed, key.anchor, tol_s)
        if plan is None or not plan.matches(key, self.replan_tol_m, self.replan_tol_mps):
            return None
        return plan.refreshed(
            zone,
            obs.time_s,
            (self.replan_tol_m, self.replan_tol_mps),
            self.hold_s,
            ctx.v_cap_mps,
            self._resolve,
        )

    def _resolve(self, state: VehicleState, track: Track, dist_m: float, speed_mps: float) -> Track | None:
        """A new QP profile to ``track``'s slot from the measured state (``None``: no profile)."""
        ctx = self._context()
        now_s = self._observation.time_s
        self._counts["solves"] += 1
        profile = self._qp.solve(dist_m, track.arrival_s - now_s, speed_mps, ctx.v0_mps, state.vehicle_id)
        self._qp_s.append(profile.solve_time_s)
        if not profile.ok:
            return None
        return Track("profile", now_s, dist_m, speed_mps, track.arrival_s, track.predecessor_id, profile)

    def _follow_plan(
        self, plan: JunctionPlan, zone: list[VehicleState], jid: str, now_s: float, out: list[Command]
    ) -> None:
        """Command every member of a plan that still holds as the plan says (no pairing, no QP)."""
        ctx = self._context()
        states = {s.vehicle_id: s for s in zone}
        for vid, track in plan.tracks.items():
            if track.kind == "chase":
                out.append(SetSpeed(vid, ctx.v_cap_mps))
            elif track.kind == "profile" and track.arrival_s - now_s >= self.hold_s:
                speed = track.speed_command_mps(now_s, ctx.control_period_s)
                out.append(SetSpeed(vid, float(min(max(speed, 0.0), ctx.v_cap_mps))))
                if vid in self._deferred and vid in states:  # a deferred join: is it in place now?
                    self._link(vid, track.predecessor_id, states[vid], jid, out)
            else:
                continue
            self._speed_set.add(vid)

    def _anchor(self, jid: str, obs: Observation) -> tuple[_Passed, int] | None:
        """The last vehicle past ``jid`` while it can still be joined, and the members ahead of it."""
        last = self._passed.get(jid)
        if last is None or obs.time_s - last.time_s > self.anchor_window_s:
            return None
        return last, _members_ahead(last.vehicle_id, obs, self.max_platoon_size)

    def _plan_key(self, zone: list[VehicleState], anchor: tuple[_Passed, int] | None) -> PlanKey:
        return PlanKey(
            tuple(s.vehicle_id for s in zone),
            (anchor[0].vehicle_id, anchor[0].time_s, anchor[1]) if anchor is not None else None,
            tuple(self._joined.get(s.vehicle_id) for s in zone),
        )

    def _pairing_vehicles(
        self, jid: str, zone: list[VehicleState], obs: Observation, anchor: tuple[_Passed, int] | None
    ) -> tuple[list[PairingVehicle], dict[str, ArrivalTable]]:
        """The pairing's vehicles (the last one past the junction first, as anchor) and their tables."""
        ctx = self._context()
        now_s = obs.time_s
        vehicles, tables = [], {}
        d1_m = ctx.junction(jid).d1_m
        dists = [max(s.dist_to_junction_m, 0.0) for s in zone]
        speeds = [min(max(s.speed_mps, 0.0), ctx.v_cap_mps) for s in zone]
        families = [tab.tables(dists, speeds) for tab in self._tabulators]
        for i, s in enumerate(zone):
            table = envelope(*(f[i] for f in families))
            tables[s.vehicle_id] = table
            vehicles.append(
                PairingVehicle(
                    s.vehicle_id,
                    table,
                    self._routes.get(s.vehicle_id, ()),
                    committed_to=self._joined.get(s.vehicle_id),
                    order_s=self._detected.get(
                        s.vehicle_id, now_s - (d1_m - s.dist_to_junction_m) / ctx.v0_mps
                    ),
                )
            )
        if anchor is not None:
            last, ahead = anchor
            vehicles.insert(0, PairingVehicle(last.vehicle_id, None, last.route_edges, last.time_s, ahead))
        return vehicles, tables

    def _solve_pairing(self, jid: str, vehicles: list[PairingVehicle], now_s: float) -> PairingResult | None:
        """The optimal pairing in detection order, else in any order; ``None`` if neither exists."""
        self._counts["pairings"] += 1
        try:
            return solve_pairing(now_s, vehicles, self._settings[jid])
        except InfeasiblePairing:
            pass
        # the detection order can no longer be kept (e.g. vehicles overtook): order by arrival
        unordered = [dataclasses.replace(v, order_s=None) for v in vehicles]
        try:
            return solve_pairing(now_s, unordered, self._settings[jid])
        except InfeasiblePairing:
            return None

    def _command_member(
        self,
        member: _Member,
        leads: bool,
        jid: str,
        now_s: float,
        previous: JunctionPlan | None,
        fb: list[Command],
        out: list[Command],
    ) -> Track | None:
        """Release, chase, hold or re-plan one planned member (``leads``: first of its platoon).

        A member that keeps its slot of the ``previous`` plan and still follows its profile keeps
        the profile (no QP). Returns what the member is expected to do from now (``None``: handed
        to the fallback rule).
        """
        ctx = self._context()
        vid, pred, state = member.vehicle_id, member.predecessor_id, member.state
        dist_m = max(state.dist_to_junction_m, 0.0)
        arrival_s = now_s + member.duration_s
        at_v0 = abs(state.speed_mps - ctx.v0_mps) < 0.1
        if leads and at_v0 and abs(member.duration_s - member.table.baseline_duration_s) < 0.5:
            self._release(vid, out)  # leading at V0 and on time: no control
            self._set_membership(vid, None, jid, out)
            return Track("cruise", now_s, dist_m, state.speed_mps, arrival_s, None)
        # A member that cannot reach its slot chases and closes after the junction; once chasing it
        # keeps chasing behind the same predecessor (re-planning a chaser from V̂f would flip between
        # a chase and a slot it only just reaches).
        chasing = vid in self._chasing and self._joined.get(vid) == pred
        if member.late or chasing:
            self._counts["late_joins"] += 0 if chasing else 1
            self._chasing.add(vid)
            out.append(SetSpeed(vid, ctx.v_cap_mps))
            self._speed_set.add(vid)
            self._set_membership(vid, pred, jid, out)
            speed = min(max(state.speed_mps, 0.0), ctx.v_cap_mps)
            return Track(
                "chase",
                now_s,
                dist_m,
                speed,
                arrival_s,
                pred,
                target_mps=ctx.v_cap_mps,
                accel_mps2=ctx.accel_mps2,
            )
        self._chasing.discard(vid)
        if member.duration_s < self.hold_s and vid in self._speed_set:
            return Track("hold", now_s, dist_m, state.speed_mps, arrival_s, pred)  # hold the command in force
        tol = (self._settings[jid].step_s, self.replan_tol_m, self.replan_tol_mps)
        same = previous.kept_track(state, pred, arrival_s, now_s, tol) if previous is not None else None
        if same is not None:
            self._counts["profiles_kept"] += 1
            speed = min(max(same.speed_command_mps(now_s, ctx.control_period_s), 0.0), ctx.v_cap_mps)
            out.append(SetSpeed(vid, float(speed)))
            self._speed_set.add(vid)
            self._link(vid, pred, state, jid, out)
            return same
        self._counts["solves"] += 1
        speed_now = min(max(state.speed_mps, 0.0), ctx.v_cap_mps)
        profile = self._qp.solve(dist_m, member.duration_s, speed_now, ctx.v0_mps, vid)
        self._qp_s.append(profile.solve_time_s)
        if not profile.ok:
            self._counts["failures"] += 1
            self._use_fallback(vid, jid, fb, out)
            return None
        speed = min(max(profile.speed_at(ctx.control_period_s), 0.0), ctx.v_cap_mps)
        out.append(SetSpeed(vid, float(speed)))
        self._speed_set.add(vid)
        self._link(vid, pred, state, jid, out)
        return Track("profile", now_s, dist_m, speed_now, arrival_s, pred, profile)

    def _link(self, vid: str, pred: str | None, state: VehicleState, jid: str, out: list[Command]) -> None:
        """Link a QP member to its planned predecessor, or defer the join until it is in place."""
        near = state.leader_id == pred and (state.leader_gap_m or 0.0) <= (self._join_gap_m or 0.0)
        if pred is None or self._join_gap_m is None or self._joined.get(vid) == pred or near:
            self._set_membership(vid, pred, jid, out)
        else:  # join once in place: a joined member within r1 closes by the CACC law, not this profile
            self._set_membership(vid, None, jid, out)
            self._deferred[vid] = (pred, jid)

    def _use_fallback(self, vid: str, jid: str, fb: list[Command], out: list[Command]) -> None:
        self._counts["fallbacks"] += 1
        steered = self._fallback.steer(vid, self._observation)
        self._note_fallback_links(steered)
        mine = [c for c in fb + steered if isinstance(c, SetSpeed | ReleaseSpeed) and c.vehicle_id == vid]
        if mine:
            out.extend(mine)
            if isinstance(mine[-1], SetSpeed):
                self._speed_set.add(vid)
            else:
                self._speed_set.discard(vid)
        else:
            self._release(vid, out)
        self._set_membership(vid, self._fb_join.get(vid), jid, out)

    def _note_fallback_links(self, commands: list[Command]) -> None:
        for cmd in commands:
            if isinstance(cmd, JoinPlatoon):
                self._fb_join[cmd.vehicle_id] = cmd.leader_id
            elif isinstance(cmd, LeavePlatoon):
                self._fb_join[cmd.vehicle_id] = None

    def _release(self, vid: str, out: list[Command]) -> None:
        if vid in self._speed_set:
            out.append(ReleaseSpeed(vid))
            self._speed_set.discard(vid)

    def _set_membership(self, vid: str, pred: str | None, jid: str, out: list[Command]) -> None:
        self._deferred.pop(vid, None)
        if self._joined.get(vid) == pred:
            return
        # only the link in front of vid changes: members planned behind it keep their links
        if pred is None:
            out.append(LeavePlatoon(vid, with_followers=True))
            del self._joined[vid]
        else:
            out.append(JoinPlatoon(vid, pred, jid, with_followers=True))
            self._joined[vid] = pred


def _members_ahead(vehicle_id: str, obs: Observation, limit: int) -> int:
    """How many platoon members drive ahead of ``vehicle_id`` now, following the executor's links."""
    count, vid = 0, vehicle_id
    while count < limit:
        state = obs.vehicles.get(vid)
        if state is None or state.predecessor_id is None:
            break
        count, vid = count + 1, state.predecessor_id
    return count


def planning_decel_mps2(fuel_model: object, context: ControlContext, v_min_mps: float) -> float:
    """Largest planned deceleration that stays above SUMO's coasting cut once driven by ``setSpeed``."""
    decel = context.decel_mps2
    if getattr(fuel_model, "coasting_cut", False) and hasattr(fuel_model, "coasting_decel_mps2"):
        speeds = np.linspace(v_min_mps, context.v_cap_mps, 21)
        gentlest = float(np.min(np.abs(fuel_model.coasting_decel_mps2(speeds))))
        ratio = context.step_length_s / context.control_period_s
        decel = min(decel, 0.9 * gentlest * ratio)
    return decel


register_controller("mpc", MpcController)
