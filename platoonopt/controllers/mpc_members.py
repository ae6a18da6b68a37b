"""Commanding the planned members of a junction: release, chase, hold, QP profile or fallback.

Given a member of a pairing (:class:`~platoonopt.controllers.mpc_zone.Member`), :class:`MemberCommander`
decides what it does until the next plan and returns the :class:`~platoonopt.controllers.replan.Track`
the plan expects of it: a leader at V0 and on time is released; a member that cannot reach its slot
chases at V̂f; in its last ``hold_s`` before the junction a member keeps the command in force; a
member whose slot the previous plan already had, and which still follows that profile, keeps it;
any other gets a new QP profile, whose speed one control period ahead is commanded. A failed QP hands
the member to the fallback threshold rule: a
:class:`~platoonopt.controllers.threshold.ThresholdController` observes the same observations
(detections, passages, exits) and steers a vehicle only when it is handed one; its commands for
that vehicle are used.

Late joins. Since a CACC follower closes its gap within r1 in proportion to it
(:mod:`platoonopt.sumo.cacc`), joining late pays over long lags: ``late_join_s`` and
``anchor_window_s`` (how long after its passage a vehicle can still be the predecessor of planned
members) default to 60 s, and a late member may chase past the end of the shared road
(``chase_beyond_platoon``); ``docs/design/mpc.md`` has the fuel measured for each setting.
"""

from __future__ import annotations

from platoonopt.controllers.base import (
    Command,
    ControlContext,
    Observation,
    ReleaseSpeed,
    SetSpeed,
    VehicleState,
)
from platoonopt.controllers.mpc_links import CommandLedger
from platoonopt.controllers.mpc_zone import Member
from platoonopt.controllers.qp import SpeedProfileQP
from platoonopt.controllers.replan import JunctionPlan, Track
from platoonopt.controllers.threshold import ThresholdController


class MemberCommander:
    """Turns a junction's plan into commands, with the threshold rule as fallback.

    ``counts`` and ``qp_s`` are the controller's counters and QP solve times, updated in place;
    ``chasing`` holds the late members chasing their predecessor at V̂f.
    """

    def __init__(
        self,
        ctx: ControlContext,
        qp: SpeedProfileQP,
        ledger: CommandLedger,
        fallback: ThresholdController,
        counts: dict[str, int],
        qp_s: list[float],
        hold_s: float,
        replan_tol_m: float,
        replan_tol_mps: float,
        fallback_joins: bool = True,
    ) -> None:
        self.ctx = ctx
        self.qp = qp
        self.ledger = ledger
        self.fallback = fallback
        self.counts = counts
        self.qp_s = qp_s
        self.hold_s = hold_s
        self.replan_tol_m = replan_tol_m
        self.replan_tol_mps = replan_tol_mps
        self.fallback_joins = fallback_joins
        self.chasing: set[str] = set()
        self.observation = Observation(0.0)

    def command(
        self,
        member: Member,
        leads: bool,
        jid: str,
        now_s: float,
        step_s: float,
        previous: JunctionPlan | None,
        fb: list[Command],
        out: list[Command],
    ) -> Track | None:
        """Release, chase, hold or re-plan one planned member (``leads``: first of its platoon).

        A member that keeps its slot of the ``previous`` plan and still follows its profile keeps
        the profile (no QP). Returns what the member is expected to do from now (``None``: handed
        to the fallback rule). ``step_s``: the pairing's time step at ``jid``.
        """
        ctx, ledger = self.ctx, self.ledger
        vid, pred, state = member.vehicle_id, member.predecessor_id, member.state
        dist_m = max(state.dist_to_junction_m, 0.0)
        arrival_s = now_s + member.duration_s
        at_v0 = abs(state.speed_mps - ctx.v0_mps) < 0.1
        if leads and at_v0 and abs(member.duration_s - member.table.baseline_duration_s) < 0.5:
            ledger.release(vid, out)  # leading at V0 and on time: no control
            ledger.set_membership(vid, None, jid, out)
            return Track("cruise", now_s, dist_m, state.speed_mps, arrival_s, None)
        # A member that cannot reach its slot chases and closes after the junction; once chasing it
        # keeps chasing behind the same predecessor (re-planning a chaser from V̂f would flip between
        # a chase and a slot it only just reaches).
        chasing = vid in self.chasing and ledger.joined.get(vid) == pred
        if member.late or chasing:
            self.counts["late_joins"] += 0 if chasing else 1
            self.chasing.add(vid)
            out.append(SetSpeed(vid, ctx.v_cap_mps))
            ledger.speed_set.add(vid)
            ledger.set_membership(vid, pred, jid, out)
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
        self.chasing.discard(vid)
        if member.duration_s < self.hold_s and vid in ledger.speed_set:
            return Track("hold", now_s, dist_m, state.speed_mps, arrival_s, pred)  # hold the command in force
        tol = (step_s, self.replan_tol_m, self.replan_tol_mps)
        same = previous.kept_track(state, pred, arrival_s, now_s, tol) if previous is not None else None
        if same is not None:
            self.counts["profiles_kept"] += 1
            speed = min(max(same.speed_command_mps(now_s, ctx.control_period_s), 0.0), ctx.v_cap_mps)
            out.append(SetSpeed(vid, float(speed)))
            ledger.speed_set.add(vid)
            ledger.link(vid, pred, state, jid, out)
            return same
        self.counts["solves"] += 1
        speed_now = min(max(state.speed_mps, 0.0), ctx.v_cap_mps)
        profile = self.qp.solve(dist_m, member.duration_s, speed_now, ctx.v0_mps, vid)
        self.qp_s.append(profile.solve_time_s)
        if not profile.ok:
            self.counts["failures"] += 1
            self.use_fallback(vid, jid, fb, out)
            return None
        speed = min(max(profile.speed_at(ctx.control_period_s), 0.0), ctx.v_cap_mps)
        out.append(SetSpeed(vid, float(speed)))
        ledger.speed_set.add(vid)
        ledger.link(vid, pred, state, jid, out)
        return Track("profile", now_s, dist_m, speed_now, arrival_s, pred, profile)

    def follow(
        self, plan: JunctionPlan, zone: list[VehicleState], jid: str, now_s: float, out: list[Command]
    ) -> None:
        """Command every member of a plan that still holds as the plan says (no pairing, no QP)."""
        ctx, ledger = self.ctx, self.ledger
        states = {s.vehicle_id: s for s in zone}
        for vid, track in plan.tracks.items():
            if track.kind == "chase":
                out.append(SetSpeed(vid, ctx.v_cap_mps))
            elif track.kind == "profile" and track.arrival_s - now_s >= self.hold_s:
                speed = track.speed_command_mps(now_s, ctx.control_period_s)
                out.append(SetSpeed(vid, float(min(max(speed, 0.0), ctx.v_cap_mps))))
                if vid in ledger.deferred and vid in states:  # a deferred join: is it in place now?
                    ledger.link(vid, track.predecessor_id, states[vid], jid, out)
            else:
                continue
            ledger.speed_set.add(vid)

    def resolve(self, state: VehicleState, track: Track, dist_m: float, speed_mps: float) -> Track | None:
        """A new QP profile to ``track``'s slot from the measured state (``None``: no profile)."""
        ctx = self.ctx
        now_s = self.observation.time_s
        self.counts["solves"] += 1
        profile = self.qp.solve(dist_m, track.arrival_s - now_s, speed_mps, ctx.v0_mps, state.vehicle_id)
        self.qp_s.append(profile.solve_time_s)
        if not profile.ok:
            return None
        return Track("profile", now_s, dist_m, speed_mps, track.arrival_s, track.predecessor_id, profile)

    def use_fallback(self, vid: str, jid: str, fb: list[Command], out: list[Command]) -> None:
        """Hand ``vid`` to the threshold rule and use its commands for it.

        Without ``fallback_joins`` the fallback is no coordination instead: ``vid`` is released and
        leaves the platoon it was planned into (the threshold rule would form platoons the plan did not).
        """
        ledger = self.ledger
        self.counts["fallbacks"] += 1
        if not self.fallback_joins:
            ledger.release(vid, out)
            ledger.set_membership(vid, None, jid, out)
            return
        steered = self.fallback.steer(vid, self.observation)
        ledger.note_fallback(steered)
        mine = [c for c in fb + steered if isinstance(c, SetSpeed | ReleaseSpeed) and c.vehicle_id == vid]
        if mine:
            out.extend(mine)
            if isinstance(mine[-1], SetSpeed):
                ledger.speed_set.add(vid)
            else:
                ledger.speed_set.discard(vid)
        else:
            ledger.release(vid, out)
        ledger.set_membership(vid, ledger.fb_join.get(vid), jid, out)
