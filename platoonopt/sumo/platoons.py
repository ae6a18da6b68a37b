"""The lower-level platoon manager: ordered member lists, CACC switching within r1, release on split.

A platoon is an ordered list of vehicle ids, leader first; every other member follows the member
before it (its *predecessor*). A controller's ``JoinPlatoon(f, leader)`` puts ``f`` right behind
``leader`` (starting a platoon if ``leader`` is alone); ``f`` leaves the platoon it was in, unless
the command says ``with_followers``: then the members behind ``f`` move with it and keep their roles,
so a re-planned link never disturbs the links behind it. Each step, for every follower:

* ``JOINING`` -> ``FOLLOWER`` when SUMO's leader of ``f`` (``vehicle.getLeader``) is its predecessor
  and the gap is at most ``r1_m`` and at least the CACC type's time gap × ``f``'s speed (the gap the
  CACC model keeps, so the switch never makes it brake to open one): any speed command on ``f`` is
  released, ``f`` is switched to the CACC follower vType, and from then on its desired speed follows
  :func:`~platoonopt.sumo.cacc.cacc_desired_speed_mps` (the paper's catch-up stage within r1: it
  closes the gap in proportion to it, keeps up with a faster predecessor, never exceeds V̂f), so that
  SUMO's CACC model closes the gap and then keeps its time gap behind the predecessor.
* a ``FOLLOWER`` is *platooned* while that gap is at most ``r2_m`` (the fuel ledger then applies η).
* the link behind the predecessor breaks -- and ``f`` is released (vType back to the CAV type) --
  when the routes diverge (the edge after ``f``'s current edge differs from the edge the predecessor
  takes after it), or a ``FOLLOWER`` has not had its predecessor as SUMO's leader for
  ``lost_timeout_s``. A member that leaves the network or the platoon breaks both its links.
  Members behind a broken link stay together as a new platoon led by the first of them.

Role switches go through SUMO and report whether they happened (a vehicle already gone cannot
switch); every change is written to the :class:`~platoonopt.sumo.events.EventLog`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from platoonopt.sumo.backend import SumoConnection
from platoonopt.sumo.cacc import cacc_desired_speed_mps
from platoonopt.sumo.drafting import DraftingTypes
from platoonopt.sumo.events import EventLog
from platoonopt.sumo.platoon_records import Member, Platoon, Role, join_refusal, routes_diverged

__all__ = ["Platoon", "PlatoonManager", "Role"]


#: Time gap (s, at the follower's speed) that must be clear behind a follower before it switches to
#: CACC at a gap shorter than the CACC time gap (CACC then brakes to open the gap).
CLEAR_BEHIND_S = 1.0
#: Shortest gap (s, at the follower's speed) at which a follower switches to CACC at all.
MIN_SWITCH_GAP_S = 0.75


class PlatoonManager:
    """Keeps platoon membership of controlled vehicles and applies it in SUMO."""

    def __init__(
        self,
        conn: SumoConnection,
        events: EventLog,
        *,
        cav_type_id: str,
        cacc_type_id: str,
        r1_m: float,
        r2_m: float,
        max_size: int,
        step_length_s: float,
        release_speed: Callable[[float, str], None],
        v_cap_mps: float,
        lost_timeout_s: float = 10.0,
        drafting: bool = False,
    ) -> None:
        self.conn = conn
        self.events = events
        self.cav_type_id = cav_type_id
        self.cacc_type_id = cacc_type_id
        self.r1_m = r1_m
        self.r2_m = r2_m
        self.max_size = max_size
        self.step_length_s = step_length_s
        self.lost_timeout_s = lost_timeout_s
        self._release_speed = release_speed
        self.v_cap_mps = v_cap_mps
        self._cav_speed_factor = conn.vehicletype.getSpeedFactor(cav_type_id)
        self._cacc_tau_s = conn.vehicletype.getTau(cacc_type_id)
        self._members: dict[str, Member] = {}
        self.platoons: list[Platoon] = []  # every platoon ever made, in creation order
        self._active: list[Platoon] = []
        self.cacc_switches = 0
        self.drafting = DraftingTypes(conn, cav_type_id, cacc_type_id) if drafting else None

    # ---------------------------------------------------------------- queries
    def member(self, vehicle_id: str) -> Member:
        m = self._members.get(vehicle_id)
        if m is None:
            m = self._members[vehicle_id] = Member()
        return m

    def role(self, vehicle_id: str) -> Role:
        m = self._members.get(vehicle_id)
        return m.role if m else Role.ALONE

    def platoon_leader(self, vehicle_id: str) -> str | None:
        m = self._members.get(vehicle_id)
        return m.platoon.members[0] if m and m.platoon else None

    def predecessor(self, vehicle_id: str) -> str | None:
        m = self._members.get(vehicle_id)
        if not m or not m.platoon:
            return None
        i = m.platoon.members.index(vehicle_id)
        return m.platoon.members[i - 1] if i > 0 else None

    def is_platooned(self, vehicle_id: str) -> bool:
        m = self._members.get(vehicle_id)
        return bool(m and m.platooned)

    def in_platoon(self, vehicle_id: str) -> bool:
        m = self._members.get(vehicle_id)
        return bool(m and m.platoon)

    def info(self, vehicle_id: str) -> tuple[str | None, bool, bool, str | None]:
        """``(platoon_leader, is_platooned, in_platoon, predecessor)`` of ``vehicle_id`` in one lookup."""
        m = self._members.get(vehicle_id)
        if m is None:
            return None, False, False, None
        platoon = m.platoon
        if not platoon:
            return None, bool(m.platooned), False, None
        members = platoon.members
        i = members.index(vehicle_id)
        return members[0], bool(m.platooned), True, members[i - 1] if i > 0 else None

    @property
    def has_followers(self) -> bool:
        return bool(self._active)

    def members_summary(self) -> Mapping[str, Member]:
        return self._members

    # ---------------------------------------------------------------- commands
    def join(
        self,
        t: float,
        follower: str,
        leader: str,
        junction_id: str,
        alive: Mapping[str, object],
        with_followers: bool = False,
    ) -> bool:
        """Put ``follower`` right behind ``leader``; returns whether the assignment was made.

        A ``follower`` already in a platoon leaves it first; ``with_followers`` moves it together with
        the members behind it instead (only the link in front of it changes).
        """
        if follower == leader or follower not in alive or leader not in alive:
            why = "same vehicle" if follower == leader else "vehicle not in the network"
            self._refuse(t, follower, leader, junction_id, why)
            return False
        if self.predecessor(follower) == leader:
            return True  # already there
        lm, fm = self.member(leader), self.member(follower)
        moving = [follower]
        if with_followers and fm.platoon is not None:
            moving = fm.platoon.members[fm.platoon.members.index(follower) :]
        refusal = join_refusal(
            lm.platoon, fm.platoon, follower, leader, moving, with_followers, self.max_size
        )
        if refusal is not None:
            self._refuse(t, follower, leader, junction_id, refusal, lm.platoon)
            return False
        self._free_for_join(t, follower, leader, junction_id, with_followers)
        platoon = self._insert_behind(t, leader, moving, junction_id)
        self.events.add(
            t, "join", follower, junction_id=junction_id, other_id=leader, platoon_id=platoon.platoon_id
        )
        return True

    def _refuse(
        self, t: float, follower: str, leader: str, junction_id: str, why: str, platoon: Platoon | None = None
    ) -> None:
        self.events.add(
            t,
            "join_refused",
            follower,
            junction_id=junction_id,
            other_id=leader,
            platoon_id=platoon.platoon_id if platoon is not None else None,
            detail=why,
        )

    def _free_for_join(
        self, t: float, follower: str, leader: str, junction_id: str, with_followers: bool
    ) -> None:
        """Undo ``follower``'s current links before it joins: the link in front of it only (its
        followers come along, the platoon it now leads merges into the new one), or both."""
        if with_followers:
            self._detach(t, follower, "rejoin")
            tail = self.member(follower).platoon
            if tail is not None:
                self._active.remove(tail)
                tail.ended_s = t
                self.events.add(
                    t,
                    "merged",
                    follower,
                    junction_id=junction_id,
                    other_id=leader,
                    platoon_id=tail.platoon_id,
                )
        elif self.in_platoon(follower):
            self.leave(t, follower, reason="rejoin")

    def _insert_behind(self, t: float, leader: str, moving: list[str], junction_id: str) -> Platoon:
        """Insert ``moving`` right behind ``leader`` (starting its platoon if it drives alone)."""
        lm = self.member(leader)
        if lm.platoon is None:
            platoon = Platoon(len(self.platoons), junction_id, [leader], created_s=t)
            self.platoons.append(platoon)
            self._active.append(platoon)
            self._set_role(leader, platoon, Role.LEADER)
        platoon = lm.platoon
        assert platoon is not None
        at = platoon.members.index(leader) + 1
        platoon.members[at:at] = moving
        platoon.max_members = max(platoon.max_members, len(platoon.members))
        self._set_role(moving[0], platoon, Role.JOINING)
        for member in moving[1:]:
            self.member(member).platoon = platoon
            self.member(member).last_platoon_id = platoon.platoon_id
        return platoon

    def leave(
        self,
        t: float,
        vehicle_id: str,
        reason: str = "leave",
        gone: bool = False,
        with_followers: bool = False,
    ) -> None:
        """Take ``vehicle_id`` out of its platoon (both its links break).

        With ``with_followers`` only the link in front of it breaks: it leads the members behind it.
        """
        m = self._members.get(vehicle_id)
        if m is None or m.platoon is None:
            return
        if with_followers:
            self._detach(t, vehicle_id, reason)
            return
        platoon = m.platoon
        i = platoon.members.index(vehicle_id)
        self.events.add(
            t,
            "exit" if gone else "leave",
            vehicle_id,
            junction_id=platoon.junction_id,
            platoon_id=platoon.platoon_id,
            detail=reason,
        )
        if i + 1 < len(platoon.members):
            self._split(t, platoon, i + 1, reason)
        if i > 0:
            self._split(t, platoon, i, reason, gone=gone)
        elif len(platoon.members) == 1:
            self._end(t, platoon)
        self._set_role(vehicle_id, None, Role.ALONE)
        m.platooned = False
        m.gap_m = None

    def _detach(self, t: float, vehicle_id: str, reason: str) -> None:
        """Break the link in front of ``vehicle_id`` (if any); the members behind it stay with it."""
        m = self.member(vehicle_id)
        if m.platoon is None:
            return
        i = m.platoon.members.index(vehicle_id)
        if i > 0:
            self._split(t, m.platoon, i, reason)
            m.gap_m = None

    def on_exit(self, t: float, vehicle_id: str) -> None:
        """``vehicle_id`` left the network."""
        if self.in_platoon(vehicle_id):
            self.leave(t, vehicle_id, reason="exit", gone=True)

    # ---------------------------------------------------------------- per step
    def update(self, t: float, routes: Mapping[str, tuple[str, ...]]) -> list[str]:
        """Apply role switches for this step; returns the platooned followers (η applies to them)."""
        platooned: list[str] = []
        get_leader, route_index, members = self.conn.leader, self.conn.route_index, self._members
        r1_m, r2_m = self.r1_m, self.r2_m
        todo = list(self._active)
        while todo:
            platoon = todo.pop(0)
            names = platoon.members  # a split replaces it, and then ends this platoon's pass
            i = 1
            while i < len(names):
                f, pred = names[i], names[i - 1]
                m = members[f]
                at = (route_index(f), pred)
                if at != m.routes_agree_at:
                    if routes_diverged(routes[f], at[0], routes[pred]):
                        todo.extend(self._split(t, platoon, i, "routes diverge"))
                        break
                    m.routes_agree_at = at
                found = get_leader(f, r1_m)
                leader, gap = (found[0], found[1]) if found else ("", -1.0)  # libsumo: ("", -1) if none
                if leader == pred and gap <= r1_m:
                    m.lost_since_s = None
                    if m.role is Role.JOINING:
                        self._switch_to_cacc(t, f, platoon, gap)
                    elif m.role is Role.FOLLOWER:
                        self._keep_up(f, m, pred, gap)
                    now = m.role is Role.FOLLOWER and gap <= r2_m
                else:
                    now = False
                    if m.role is Role.FOLLOWER:
                        if m.lost_since_s is None:
                            m.lost_since_s = t
                        elif t - m.lost_since_s >= self.lost_timeout_s:
                            todo.extend(self._split(t, platoon, i, "predecessor no longer ahead"))
                            break
                m.gap_m = gap if leader == pred else None
                if now:
                    if f not in platoon.ever_platooned:
                        platoon.ever_platooned.add(f)
                        if platoon.formed_s is None:
                            platoon.formed_s = t
                        self.events.add(
                            t,
                            "platooned",
                            f,
                            junction_id=platoon.junction_id,
                            other_id=pred,
                            platoon_id=platoon.platoon_id,
                            value=gap,
                        )
                    m.platooned_m += self.conn.speed_mps(f) * self.step_length_s
                    platooned.append(f)
                m.platooned = now
                i += 1
        return platooned

    # ---------------------------------------------------------------- internals
    def _set_role(self, vehicle_id: str, platoon: Platoon | None, role: Role) -> None:
        m = self.member(vehicle_id)
        m.platoon = platoon
        m.role = role
        if platoon is not None:
            m.last_platoon_id = platoon.platoon_id
            m.last_role = Role.LEADER if role is Role.LEADER else Role.FOLLOWER

    def _crowded_behind(self, f: str, speed_mps: float) -> bool:
        """A vehicle is less than ``CLEAR_BEHIND_S`` of ``f``'s speed behind ``f`` on its lane."""
        clear_m = CLEAR_BEHIND_S * max(speed_mps, 1.0)
        behind_id, gap_m = self.conn.vehicle.getFollower(f, clear_m)
        return bool(behind_id) and 0.0 <= gap_m < clear_m

    def _switch_to_cacc(self, t: float, f: str, platoon: Platoon, gap_m: float) -> bool:
        # SUMO's CACC brakes to open a gap shorter than its time gap at f's speed: hard (an
        # emergency brake) below MIN_SWITCH_GAP_S, and a vehicle that has just changed lanes in right
        # behind f cannot follow even a moderate brake. So at a gap below the time gap, switch only
        # when the gap is at least MIN_SWITCH_GAP_S and nothing is within CLEAR_BEHIND_S behind f.
        # Until then f stays JOINING under its speed command.
        speed_mps = self.conn.speed_mps(f)
        if gap_m < self._cacc_tau_s * speed_mps and (
            gap_m < MIN_SWITCH_GAP_S * speed_mps or self._crowded_behind(f, speed_mps)
        ):
            return False
        self._release_speed(t, f)
        if not self._set_type(f, self.cacc_type_id):
            return False
        m = self.member(f)
        # SUMO's allowed speed includes the vehicle's speed factor
        m.lane_limit_mps = self.conn.vehicle.getAllowedSpeed(f) / self.conn.vehicle.getSpeedFactor(f)
        m.desired_mps = 0.0
        self._keep_up(f, m, self.predecessor(f), gap_m)
        m.role = Role.FOLLOWER
        self.cacc_switches += 1
        self.events.add(
            t,
            "cacc_switch",
            f,
            junction_id=platoon.junction_id,
            other_id=self.predecessor(f),
            platoon_id=platoon.platoon_id,
            value=gap_m,
        )
        return True

    def _keep_up(self, f: str, m: Member, pred: str | None, gap_m: float) -> None:
        """Set a CACC follower's desired speed (only when it moves by more than 0.1 m/s)."""
        pred_mps = self.conn.speed_mps(pred) if pred is not None else 0.0
        v0_mps = self._cav_speed_factor * m.lane_limit_mps
        want = cacc_desired_speed_mps(v0_mps, pred_mps, gap_m, self.r2_m, self.v_cap_mps)
        if abs(want - m.desired_mps) > 0.1:
            self.conn.vehicle.setSpeedFactor(f, want / m.lane_limit_mps)
            m.desired_mps = want

    def _set_type(self, vehicle_id: str, type_id: str) -> bool:
        if self.drafting is not None:
            self.drafting.forget(vehicle_id)
        try:
            self.conn.vehicle.setType(vehicle_id, type_id)
        except self.conn.error_types:
            return False  # the vehicle is gone
        return True

    def apply_drafting(self) -> None:
        """Electric trucks: switch members to the drafting band type of their current gap."""
        if self.drafting is not None:
            self.drafting.apply(self._active, self._members)

    def _release(self, t: float, vehicle_id: str, platoon: Platoon, reason: str, gone: bool) -> None:
        m = self.member(vehicle_id)
        if m.role is Role.FOLLOWER and not gone and self._set_type(vehicle_id, self.cav_type_id):
            self.conn.vehicle.setSpeedFactor(vehicle_id, self._cav_speed_factor)
        if m.role in (Role.FOLLOWER, Role.JOINING):
            self.events.add(
                t,
                "release",
                vehicle_id,
                junction_id=platoon.junction_id,
                platoon_id=platoon.platoon_id,
                detail=reason,
            )
        m.platooned = False
        m.lost_since_s = None

    def _split(self, t: float, platoon: Platoon, i: int, reason: str, gone: bool = False) -> list[Platoon]:
        """Break the link in front of ``platoon.members[i]``; the tail becomes a platoon of its own.

        Returns the new platoon (in a list, empty when the tail is a single vehicle).
        """
        head, tail = platoon.members[:i], platoon.members[i:]
        first = tail[0]
        self._release(t, first, platoon, reason, gone=gone and len(tail) == 1)
        self.events.add(
            t,
            "split",
            first,
            junction_id=platoon.junction_id,
            other_id=head[-1],
            platoon_id=platoon.platoon_id,
            detail=reason,
        )
        platoon.members = head
        if len(head) == 1:
            self._set_role(head[0], None, Role.ALONE)
            self._end(t, platoon)
        if len(tail) == 1:
            self._set_role(first, None, Role.ALONE)
            return []
        new = Platoon(
            len(self.platoons), platoon.junction_id, tail, created_s=t, split_from=platoon.platoon_id
        )
        new.max_members = len(tail)
        self.platoons.append(new)
        self._active.append(new)
        self._set_role(first, new, Role.LEADER)
        for member in tail[1:]:
            self.member(member).platoon = new
            self.member(member).last_platoon_id = new.platoon_id
        return [new]

    def _end(self, t: float, platoon: Platoon) -> None:
        if platoon in self._active:
            self._active.remove(platoon)
            platoon.ended_s = t
            self.events.add(
                t,
                "dissolved",
                platoon.members[0],
                junction_id=platoon.junction_id,
                platoon_id=platoon.platoon_id,
            )
            if len(platoon.members) == 1:
                self._set_role(platoon.members[0], None, Role.ALONE)
