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
profile (:mod:`platoonopt.controllers.replan`; ``replan_tol_m=0`` re-plans every period). A
detection re-pairs only the plan's last ``repair_window`` platoons (if > 0) and the new vehicles, the plans
ahead kept, where that holds (:mod:`platoonopt.controllers.mpc_window`).
``JoinPlatoon`` puts each trailing member behind its predecessor in the plan;
a changed plan sends ``LeavePlatoon``/``JoinPlatoon``. A trailing member the pairing lets join late
(it cannot reach its slot; see ``late_join_s`` in :mod:`~platoonopt.controllers.pairing`) chases at
V̂f instead of following a QP profile. After the junction every trailing member closes on its
predecessor with the same law as the threshold rule (:mod:`platoonopt.controllers.closing`) until it
is platooned; other vehicles' speed commands are released there.

Planning deceleration: :func:`~platoonopt.controllers.mpc_zone.planning_decel_mps2`.
Re-planning stops ``hold_s`` before the junction: there the terminal speed dominates and the QP is
often infeasible.

Late joins: :mod:`~platoonopt.controllers.mpc_members`; cost model: :mod:`~platoonopt.controllers.mpc_zone`.

Fallback: a failed pairing or QP solve hands the vehicle to the paper's threshold rule
(:mod:`~platoonopt.controllers.mpc_members`). Counters and decision latencies are exposed by
:meth:`MpcController.stats`.

Modules: the zone's pairing inputs (:mod:`~platoonopt.controllers.mpc_zone`), the members'
commands and fallback (:mod:`~platoonopt.controllers.mpc_members`), the commands and links in
force (:mod:`~platoonopt.controllers.mpc_links`), kept plans (:mod:`~platoonopt.controllers.replan`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import numpy as np

from platoonopt.controllers.arrivals import ArrivalTabulator
from platoonopt.controllers.base import (
    Command,
    ControlContext,
    JunctionInfo,
    LeavePlatoon,
    Observation,
    ReleaseSpeed,
    SetSpeed,
    VehicleState,
    register_controller,
)
from platoonopt.controllers.closing import close_step
from platoonopt.controllers.maneuver import ArrivalTable, ManeuverLimits
from platoonopt.controllers.mpc_links import CommandLedger
from platoonopt.controllers.mpc_members import MemberCommander
from platoonopt.controllers.mpc_watch import ZoneWatch
from platoonopt.controllers.mpc_window import window_vehicles
from platoonopt.controllers.mpc_zone import (
    Anchor,
    Member,
    Passed,
    pairing_vehicles,
    plan_key,
    planning_decel_mps2,
    ranked_vehicles,
    solve_zone,
    zone_anchor,
)
from platoonopt.controllers.pairing import PairingResult, PairingSettings, PairingVehicle
from platoonopt.controllers.qp import FuelSurrogate, ProfileLimits, SpeedProfileQP
from platoonopt.controllers.replan import JunctionPlan, PlanKey, Track
from platoonopt.controllers.threshold import ThresholdController
from platoonopt.errors import check_bool, check_range
from platoonopt.params import BOUNDS, RunParams

__all__ = ["ELECTRIC_JOIN_GAP_S", "ELECTRIC_MEMBER_MARGIN_WH", "MpcController", "planning_decel_mps2"]

_DEFAULTS = RunParams()
#: With the electric truck a member planned behind a predecessor joins it (and may switch to CACC)
#: only within this time gap (s, at V0) or at the junction: see ``join_gap_m``.
ELECTRIC_JOIN_GAP_S = 3.0
#: With the electric truck a member behind another member (not a platoon's first follower) joins only
#: when its predicted saving exceeds this bound (Wh): in SUMO such members realized 120-170 Wh less
#: than planned on average (single-junction, D2 = 5 km), first followers 30-70 Wh.
ELECTRIC_MEMBER_MARGIN_WH = 150.0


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
        repair_window: on a detection, re-pair only the plan's last this many platoons and the new
            vehicles, the plans ahead kept (:mod:`platoonopt.controllers.mpc_window`); 0 re-pairs the
            whole zone (the default: a window of 1 costs ~0.3 % fuel on i210, docs/design/mpc.md).
        fallback_joins: a vehicle whose pairing or QP solve fails is handed to the threshold rule
            (True) or released uncoordinated, leaving its platoon (False). ``None``: True, except with
            a cost model in Wh, where the threshold rule's joins lose energy at every measured r > 0
            and the best threshold is no coordination (``docs/design/drafting-in-sumo.md``).
        member_margin_wh: robustness margin (in the cost unit) of every member behind another member,
            ``PairingSettings.member_margin_g``. ``None``: 0 in grams, :data:`ELECTRIC_MEMBER_MARGIN_WH`
            in Wh.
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
        repair_window: int = 0,
        fallback_joins: bool | None = None,
        member_margin_wh: float | None = None,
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
        self.repair_window = int(check_range("repair_window", repair_window, 0, 100))
        self.closing_time_s = check_range("closing_time_s", closing_time_s, 0, 600, lo_open=True)
        self.join_gap_m = None if join_gap_m is None else check_range("join_gap_m", join_gap_m, 0, 1000)
        self.fallback_joins = None if fallback_joins is None else check_bool("fallback_joins", fallback_joins)
        margin = member_margin_wh
        self.member_margin_wh = None if margin is None else check_range("member_margin_wh", margin, 0, 1e6)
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
        self._settings = {j.junction_id: self._pairing_settings(fuel, j) for j in context.junctions}
        self._fallback.reset(context)
        self._routes: dict[str, tuple[str, ...]] = {}
        self._detected: dict[str, float] = {}  # vehicle -> detection time (its FIFO rank)
        self._passed: dict[str, Passed] = {}
        self._watch = ZoneWatch()
        join_gap_m = self.join_gap_m
        electric = getattr(fuel, "cost_unit", "g") == "Wh"
        if join_gap_m is None and electric:
            join_gap_m = ELECTRIC_JOIN_GAP_S * context.v0_mps
        self._links = CommandLedger(join_gap_m)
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
            window_pairings=0,
        )
        self._plans: dict[str, JunctionPlan] = {}
        self._latency_s: list[float] = []
        self._qp_s: list[float] = []
        self._members = MemberCommander(
            context,
            self._qp,
            self._links,
            self._fallback,
            self._counts,
            self._qp_s,
            self.hold_s,
            self.replan_tol_m,
            self.replan_tol_mps,
            not electric if self.fallback_joins is None else self.fallback_joins,
        )

    def _pairing_settings(self, fuel: object, info: JunctionInfo) -> PairingSettings:
        """The pairing settings of one junction."""
        ctx = self._context()
        return PairingSettings.for_junction(
            fuel,
            info.d2_m,
            info.downstream_m,
            gap_s=self.platoon_gap_s,
            max_platoon_size=self.max_platoon_size,
            eta=ctx.eta,
            v0_mps=ctx.v0_mps,
            v_cap_mps=ctx.v_cap_mps,
            grid_step_s=self.grid_step_s,
            keep_bonus_g=self.keep_bonus_g,
            late_join_s=self.late_join_s,
            chase_beyond_platoon=self.chase_beyond_platoon,
            value_of_time_g_per_s=ctx.value_of_time_g_per_s,
            member_margin_g=self._member_margin(fuel),
        )

    def _member_margin(self, fuel: object) -> float:
        if self.member_margin_wh is not None:
            return self.member_margin_wh
        return ELECTRIC_MEMBER_MARGIN_WH if getattr(fuel, "cost_unit", "g") == "Wh" else 0.0

    def decide(self, observation: Observation) -> Sequence[Command]:
        start = time.perf_counter()
        ctx = self._context()
        # the fallback rule sees every observation; it steers a vehicle only when handed one
        self._members.observation = observation
        fb_commands = self._fallback.observe(observation)
        self._links.note_fallback(fb_commands)
        commands: list[Command] = []
        self._links.sync(observation)
        for event in observation.detections:
            self._routes[event.vehicle_id] = tuple(event.route_edges)
            self._detected[event.vehicle_id] = event.time_s
        for passage in sorted(observation.passages, key=lambda p: (p.time_s, p.vehicle_id)):
            self._on_passage(passage.vehicle_id, passage.junction_id, passage.time_s, commands)
        for vid in observation.exited:
            for store in (self._routes, self._detected, self._closing):
                store.pop(vid, None)
            self._links.forget(vid)
            self._members.chasing.discard(vid)
            self._qp.forget(vid)
        zones = self._watch.zones(observation)
        for info in ctx.junctions:
            zone = sorted(zones.get(info.junction_id, ()), key=lambda s: s.vehicle_id)
            if zone:
                self._plan_junction(info.junction_id, zone, observation, fb_commands, commands)
            else:
                self._plans.pop(info.junction_id, None)
        for vid in sorted(self._closing):
            self._close(vid, observation, commands)
        for vid in sorted(self._links.speed_set - set(self._closing)):
            state = observation.vehicles.get(vid)
            if state is not None and state.dist_to_junction_m is None:
                # left a coordination zone without passing its junction (an off-ramp on the way)
                self._links.release(vid, commands)
                self._members.chasing.discard(vid)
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

    def _on_passage(self, vid: str, jid: str, time_s: float, commands: list[Command]) -> None:
        links = self._links
        planned = links.deferred.pop(vid, None)
        if planned is not None and planned[1] == jid:  # a deferred join: the member is at its slot
            links.set_membership(vid, planned[0], jid, commands)
        pred = links.joined.get(vid)
        self._passed[jid] = Passed(vid, time_s, self._routes.get(vid, ()))
        self._members.chasing.discard(vid)
        if pred is not None:
            self._closing[vid] = (jid, False)  # it closes on its predecessor from here on
        elif vid in links.speed_set:
            commands.append(ReleaseSpeed(vid))
            links.speed_set.discard(vid)

    def _close(self, vid: str, obs: Observation, out: list[Command]) -> None:
        ctx = self._context()
        state = obs.vehicles.get(vid)
        pred = self._links.joined.get(vid)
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
            self._links.speed_set.add(vid)
            return
        del self._closing[vid]
        self._links.release(vid, out)
        if step.action == "leave" and pred is not None:
            out.append(LeavePlatoon(vid))
            self._links.joined.pop(vid, None)

    def _plan_junction(
        self, jid: str, zone: list[VehicleState], obs: Observation, fb: list[Command], out: list[Command]
    ) -> None:
        """Keep ``jid``'s plan if it holds, else pair its zone's vehicles and command each planned member."""
        anchor = zone_anchor(self._passed.get(jid), obs, self.anchor_window_s, self.max_platoon_size)
        key = plan_key(zone, anchor, self._links.joined)
        previous = self._kept_plan(jid, key, zone, obs)
        if previous is not None:
            self._counts["plans_kept"] += 1
            self._members.follow(previous, zone, jid, obs.time_s, out)
            # the links as they are after this period's commands (a deferred join made now)
            self._plans[jid] = dataclasses.replace(previous, key=plan_key(zone, anchor, self._links.joined))
            return
        previous = self._plans.get(jid)
        self._counts["pairings"] += 1
        held, plan, tables = self._window_pairing(jid, zone, anchor, obs, previous)
        if plan is None:
            vehicles, tables = self._zone_vehicles(jid, zone, obs, anchor)
            plan = self._solve_zone(jid, vehicles, obs.time_s)
        if plan is None:
            self._counts["pairing_failures"] += 1
            for s in zone:
                self._members.use_fallback(s.vehicle_id, jid, fb, out)
            self._plans.pop(jid, None)
            return
        states = {s.vehicle_id: s for s in zone}
        tracks: dict[str, Track | None] = {}
        if held is not None:  # the vehicles ahead of the window keep their plans
            self._members.follow(held, zone, jid, obs.time_s, out)
            tracks.update(held.tracks)
        step_s = self._settings[jid].step_s
        for platoon in plan.platoons:
            for k, vid in enumerate(platoon.vehicle_ids):
                if k == 0 and platoon.anchored:
                    continue
                pred = platoon.vehicle_ids[k - 1] if k > 0 else None
                duration = tables[vid].clip(platoon.arrival_s[k] - obs.time_s)
                member = Member(vid, pred, states[vid], tables[vid], duration, platoon.lag_s(k) > 0)
                tracks[vid] = self._members.command(
                    member, k == 0, jid, obs.time_s, step_s, previous, fb, out
                )
        reusable = all(t is not None for t in tracks.values())
        self._plans[jid] = JunctionPlan(
            plan_key(zone, anchor, self._links.joined),
            obs.time_s,
            {vid: t for vid, t in tracks.items() if t is not None},
            reusable,
        )

    def _zone_vehicles(
        self, jid: str, zone: list[VehicleState], obs: Observation, anchor: Anchor | None
    ) -> tuple[list[PairingVehicle], dict[str, ArrivalTable]]:
        """The pairing's vehicles of ``jid``'s zone (the anchor first) and their arrival tables."""
        return pairing_vehicles(
            zone,
            anchor,
            self._context(),
            jid,
            obs.time_s,
            self._tabulators,
            self._routes,
            self._detected,
            self._links.joined,
        )

    def _solve_zone(self, jid: str, vehicles: list[PairingVehicle], now_s: float) -> PairingResult | None:
        """The optimal pairing of ``jid``'s zone (``None``: no plan, the fallback rule steers)."""
        return solve_zone(now_s, vehicles, self._settings[jid])

    def _window_pairing(
        self,
        jid: str,
        zone: list[VehicleState],
        anchor: Anchor | None,
        obs: Observation,
        previous: JunctionPlan | None,
    ) -> tuple[JunctionPlan | None, PairingResult | None, dict[str, ArrivalTable]]:
        """The plan kept ahead of the window, the window's pairing and its vehicles' tables
        (:mod:`~platoonopt.controllers.mpc_window`); (None, None, {}): re-pair the whole zone."""
        if self.repair_window == 0 or previous is None or not self._window_allowed(zone, obs):
            return None, None, {}
        new = {s.vehicle_id for s in zone} - set(previous.key.vehicle_ids)
        if not new:
            return None, None, {}
        old_zone = [s for s in zone if s.vehicle_id not in new]
        held = self._kept_plan(jid, plan_key(old_zone, anchor, self._links.joined), old_zone, obs)
        if held is None:
            return None, None, {}
        ctx = self._context()
        ranked = ranked_vehicles(
            zone, anchor, ctx, jid, obs.time_s, self._routes, self._detected, self._links.joined
        )
        split = window_vehicles(ranked, held.tracks, new, self.repair_window)
        if split is None:
            return None, None, {}
        (boundary, *movers), fixed = split
        window_ids = {v.vehicle_id for v in movers}
        window, tables = self._zone_vehicles(jid, [s for s in zone if s.vehicle_id in window_ids], obs, None)
        plan = self._solve_zone(jid, [boundary, *window], obs.time_s)
        if plan is None:
            return None, None, {}
        self._counts["window_pairings"] += 1
        return dataclasses.replace(held, tracks={v: held.tracks[v] for v in fixed}), plan, tables

    def _window_allowed(self, zone: list[VehicleState], obs: Observation) -> bool:
        """Whether a detection may re-pair only a window of the zone."""
        return True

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
            self._members.resolve,
        )


register_controller("mpc", MpcController)
