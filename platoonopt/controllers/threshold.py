"""The paper's threshold policy (section "Upper Level Coordination"), on plain observations.

At each junction the leader of a newly detected CAV is the previous CAV detected at either of the
junction's detectors. If the headway h = t_f − t_l is below the junction's threshold r, the follower
is coordinated: it targets the leader's scheduled junction arrival t_l + D1/V0 (eq.
``Eq.leading_arrival_time``). Headways below r chain: the k-th trailing member of a platoon targets
the platoon leader's scheduled arrival plus k·``platoon_gap_s``. A leader already past the junction
(h >= D1/V0) changes nothing.

Departures from the paper, and why: the paper sets the follower's speed to the constant average
V_f = D1/(D1/V0 − h); a real truck must accelerate to it and slow to its leader's speed at the
junction. So every control tick the follower's speed is re-planned from its measured state
(distance to the junction, speed, time left) with :func:`~platoonopt.analysis.catch_up_profile`, and the
speed that covers the profile's distance over the next control period is commanded
(:func:`platoonopt.analysis.profile.speed_command_mps`); it then arrives on time despite the acceleration
phase. Because a command is held for a whole period, a follower can be left slightly fast just
before the junction; it then brakes towards V0 (arriving a little early) or, if it would be late,
relaxes its end speed to the lowest one that still arrives on time. When no profile under the cap
V̂f arrives on time, the follower keeps chasing at V̂f (eq. ``Eq.speed_limit``), through the
coordination zone and after the junction.

After the junction a coordinated follower closes on its predecessor (speed = predecessor speed plus
the spacing error over ``closing_time_s``, capped at V̂f, never below the slower of the two and
never dropping faster than the trucks' decel over a control period) until the executor reports it platooned
(within r2; the executor alone decides when it is within r1 and switches it to CACC), then its speed
is released. It is also released when it leaves the cruising zone, when its predecessor leaves the
network or the cruising zone first, or when it ends up ahead of its predecessor (then it also leaves
the platoon). Vehicles that exit are forgotten.

A follower already platooned before the junction is driven by the executor's CACC model, which
ignores speed commands: :meth:`ThresholdController.decide` plans none for it, unless an earlier
command of the tick joins or leaves a platoon next to it (which may break the link in front of it
before its command is applied).
The rule looks at no SUMO leader (``observes_leaders = False``: the executor does not read it).
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from dataclasses import dataclass

from platoonopt.analysis.profile import CatchUpPlanner, CatchUpProfile
from platoonopt.controllers.base import (
    Command,
    ControlContext,
    DetectionEvent,
    JoinPlatoon,
    LeavePlatoon,
    Observation,
    ReleaseSpeed,
    SetSpeed,
    VehicleState,
    register_controller,
)
from platoonopt.controllers.closing import close_step
from platoonopt.errors import ConfigError, check_range
from platoonopt.params import BOUNDS


@dataclass(frozen=True)
class _Detection:
    """The latest CAV detected at a junction, and the platoon it heads or joined."""

    vehicle_id: str
    time_s: float
    platoon_leader_id: str
    platoon_leader_time_s: float
    member_index: int  # 0: platoon leader, k: k-th trailing member


@dataclass(frozen=True)
class JoinRequest:
    """A detected CAV that may follow the previous CAV detected at its junction: the one decision.

    ``member_index`` is its place in the platoon if it follows (1: right behind the platoon leader),
    ``target_time_s`` its scheduled junction arrival then: the platoon leader's scheduled arrival
    plus ``member_index`` platoon gaps.
    """

    event: DetectionEvent
    leader_id: str
    platoon_leader_id: str
    headway_s: float
    member_index: int
    target_time_s: float


@dataclass
class _Plan:
    """A coordinated follower: whom it follows at which junction, and when it must arrive there."""

    vehicle_id: str
    junction_id: str
    predecessor_id: str
    platoon_leader_id: str
    member_index: int
    target_time_s: float
    after_junction: bool = False
    seen_cruising: bool = False
    profile: CatchUpProfile | None = None  # the on-time catch-up in force, planned at planned_at_s
    planned_at_s: float = 0.0


class ThresholdController:
    """Coordinate a follower when its headway to the previous CAV is below the threshold r.

    Args:
        threshold_s: r (s) at every junction; ``None`` uses each junction's ``JunctionInfo.threshold_s``.
        platoon_gap_s: arrival spacing (s) behind the vehicle ahead in the platoon; ``None`` uses the
            run's ``ControlContext.platoon_gap_s`` (``RunParams.platoon_gap_s``) from :meth:`reset` on.
        max_platoon_size: largest platoon, leader included; the next CAV starts a new one. ``None``
            uses the run's ``ControlContext.max_platoon_size``.
        closing_time_s: time constant of closing the remaining spacing after the junction.
        replan_tolerance_s: a follower keeps its catch-up profile while its measured position is
            within this arrival error (s) of the profile's (and its speed within what it gains in
            this time), saving the solve; beyond, the profile is re-planned. 0 (the default)
            re-plans every control period: a positive tolerance changes the traffic, and with it
            the fuel (see docs/design/executor-speed.md).

    Values given here win over the context's; :attr:`platoon_gap_s` and :attr:`max_platoon_size` are
    the values in force (``None`` before the first :meth:`reset` when not given here).
    """

    name = "threshold"
    #: the rule never looks at ``VehicleState.leader_id`` / ``leader_gap_m``
    observes_leaders = False

    def __init__(
        self,
        threshold_s: float | None = None,
        platoon_gap_s: float | None = None,
        max_platoon_size: int | None = None,
        closing_time_s: float = 5.0,
        replan_tolerance_s: float = 0.0,
    ) -> None:
        b = BOUNDS["threshold_s"]
        self.threshold_s = None
        if threshold_s is not None:
            self.threshold_s = check_range("threshold_s", threshold_s, b.lo, b.hi)
        self._gap_arg_s = None if platoon_gap_s is None else _gap_s(platoon_gap_s)
        self._size_arg = None if max_platoon_size is None else _size(max_platoon_size)
        self._gap_s = self._gap_arg_s
        self._size = self._size_arg
        self.closing_time_s = check_range("closing_time_s", closing_time_s, 0.0, 600.0, lo_open=True)
        self.replan_tolerance_s = check_range("replan_tolerance_s", replan_tolerance_s, 0.0, 10.0)
        self._context: ControlContext | None = None
        self._planner: CatchUpPlanner | None = None
        self._last: dict[str, _Detection] = {}
        self._plans: dict[str, _Plan] = {}

    @property
    def platoon_gap_s(self) -> float | None:
        """Arrival spacing (s) in force: the constructor's, else the context's since :meth:`reset`."""
        return self._gap_s

    @property
    def max_platoon_size(self) -> int | None:
        """Largest platoon in force: the constructor's, else the context's since :meth:`reset`."""
        return self._size

    # ------------------------------------------------------------------ protocol
    def reset(self, context: ControlContext) -> None:
        """Take the run's facts; platoon gap and size cap from ``context`` unless given explicitly."""
        self._gap_s = self._gap_arg_s if self._gap_arg_s is not None else _gap_s(context.platoon_gap_s)
        self._size = self._size_arg if self._size_arg is not None else _size(context.max_platoon_size)
        self._context = context
        self._planner = CatchUpPlanner(
            context.accel_mps2, context.decel_mps2, context.v_cap_mps, context.control_period_s
        )
        self._last = {}
        self._plans = {}

    def threshold_for(self, junction_id: str) -> float:
        """The threshold r (s) in force at ``junction_id``."""
        if self.threshold_s is not None:
            return self.threshold_s
        return self._ctx().junction(junction_id).threshold_s

    def threshold_at(self, junction_id: str, position: int) -> float:
        """The threshold (s) a CAV's headway must be below to join as trailing member ``position``
        (1: right behind the platoon leader) at ``junction_id``; one r for every position here."""
        return self.threshold_for(junction_id)

    def decide(self, observation: Observation) -> Sequence[Command]:
        commands = self.observe(observation)
        self._steer_all(observation, commands)
        return commands

    def observe(self, observation: Observation) -> list[Command]:
        """The events of ``observation`` (exits, passages, detections): the commands they give.

        :meth:`decide` is :meth:`observe` followed by :meth:`steer` of every coordinated follower.
        Each join decision is the rule's (:meth:`admits`).
        """
        steps = self._events(observation)
        follows: bool | None = None
        try:
            while True:
                request = steps.send(follows)
                follows = self.admits(request)
        except StopIteration as done:
            return done.value

    def admits(self, request: JoinRequest) -> bool:
        """The rule itself: the detected CAV follows when its headway is below the threshold r."""
        return request.headway_s < self.threshold_at(request.event.junction_id, request.member_index)

    def decisions(self, observation: Observation) -> Generator[JoinRequest, bool, list[Command]]:
        """:meth:`decide`, with each join decision asked of the caller.

        Yields a :class:`JoinRequest` for every detected CAV that could follow the previous CAV
        detected at its junction; the caller sends whether it does (:meth:`decide` takes
        :meth:`admits`, the threshold rule). Returns the commands. A learning environment
        (:mod:`platoonopt.envs`) sends its agent's actions, with everything else as in the rule.
        """
        commands = yield from self._events(observation)
        self._steer_all(observation, commands)
        return commands

    def _events(self, observation: Observation) -> Generator[JoinRequest, bool, list[Command]]:
        self._ctx()
        commands: list[Command] = []
        self._forget_exited(observation.exited, commands)
        for passage in observation.passages:
            plan = self._plans.get(passage.vehicle_id)
            if plan is not None and plan.junction_id == passage.junction_id:
                plan.after_junction = True
        for event in sorted(observation.detections, key=lambda e: (e.time_s, e.junction_id, e.vehicle_id)):
            request = self._request(event)
            follows = request is not None and bool((yield request))
            self._on_detection(event, request if follows else None, commands)
        return commands

    def steer(self, vehicle_id: str, observation: Observation) -> list[Command]:
        """The speed command of one coordinated follower this period (none if it is not one)."""
        commands: list[Command] = []
        plan = self._plans.get(vehicle_id)
        if plan is not None:
            self._steer(plan, observation, commands)
        return commands

    @property
    def active_plans(self) -> dict[str, tuple[str, str, float]]:
        """Coordinated followers: vehicle id -> (junction id, predecessor id, target arrival time s)."""
        return {v: (p.junction_id, p.predecessor_id, p.target_time_s) for v, p in sorted(self._plans.items())}

    # ------------------------------------------------------------------ decisions
    def _ctx(self) -> ControlContext:
        if self._context is None:
            raise RuntimeError("ThresholdController.reset(context) must be called before decide()")
        return self._context

    def _forget_exited(self, exited: Sequence[str], commands: list[Command]) -> None:
        gone = set(exited)
        for vehicle_id in sorted(gone):
            self._plans.pop(vehicle_id, None)
        for vehicle_id, plan in sorted(self._plans.items()):
            if plan.predecessor_id in gone:
                commands.append(ReleaseSpeed(vehicle_id))
                del self._plans[vehicle_id]

    def _request(self, event: DetectionEvent) -> JoinRequest | None:
        """The join decision ``event`` asks for; ``None`` when its CAV cannot follow anyway: no CAV
        was detected before it, the previous one is already past the junction (h >= D1/V0), or
        its platoon is full."""
        ctx = self._ctx()
        last = self._last.get(event.junction_id)
        if last is None or last.vehicle_id == event.vehicle_id:
            return None
        traverse_s = ctx.junction(event.junction_id).d1_m / ctx.v0_mps
        headway_s = event.time_s - last.time_s
        if not (headway_s < traverse_s and last.member_index + 1 < self._size):
            return None
        k = last.member_index + 1
        target = last.platoon_leader_time_s + traverse_s + k * self._gap_s
        return JoinRequest(event, last.vehicle_id, last.platoon_leader_id, headway_s, k, target)

    def _on_detection(
        self, event: DetectionEvent, follow: JoinRequest | None, commands: list[Command]
    ) -> None:
        last = self._last.get(event.junction_id)
        if last is not None and last.vehicle_id == event.vehicle_id:
            return  # the same vehicle reported again (e.g. by a second loop): nothing new
        old = self._plans.pop(event.vehicle_id, None)
        if follow is None or last is None:
            self._last[event.junction_id] = _Detection(
                event.vehicle_id, event.time_s, event.vehicle_id, event.time_s, 0
            )
            if old is not None:
                commands.append(ReleaseSpeed(event.vehicle_id))
            return
        k = follow.member_index
        self._last[event.junction_id] = _Detection(
            event.vehicle_id, event.time_s, last.platoon_leader_id, last.platoon_leader_time_s, k
        )
        self._plans[event.vehicle_id] = _Plan(
            event.vehicle_id,
            event.junction_id,
            last.vehicle_id,
            last.platoon_leader_id,
            k,
            follow.target_time_s,
        )
        commands.append(JoinPlatoon(event.vehicle_id, last.vehicle_id, event.junction_id))

    def _steer_all(self, obs: Observation, commands: list[Command]) -> None:
        """:meth:`_steer` every coordinated follower, in id order, after the tick's event commands.

        A platooned follower gets no approach command (the executor would drop it: its CACC model
        drives) unless a join or leave command before it this tick names it or its predecessor:
        only those break the link in front of it (and so its role) before its own command is
        applied. Its profile is then not re-planned either, which only a positive
        ``replan_tolerance_s`` would look at (then every follower is planned).
        """
        touched: set[str] | None = None
        if self.replan_tolerance_s <= 0.0:
            touched = set()
            for c in commands:
                _note_links(c, touched)
        for vehicle_id in sorted(self._plans):
            self._steer(self._plans[vehicle_id], obs, commands, touched)

    def _steer(
        self, plan: _Plan, obs: Observation, commands: list[Command], touched: set[str] | None = None
    ) -> None:
        state = obs.vehicles.get(plan.vehicle_id)
        if state is None:
            return
        ctx = self._ctx()
        approaching = (
            not plan.after_junction
            and state.junction_id == plan.junction_id
            and state.dist_to_junction_m is not None
        )
        if approaching:
            if (
                touched is None
                or not state.platooned
                or plan.vehicle_id in touched
                or state.predecessor_id in touched
            ):
                commands.append(SetSpeed(plan.vehicle_id, self._approach_speed(plan, state, obs.time_s)))
            return
        cruising = state.cruise_junction_id == plan.junction_id and state.dist_past_junction_m is not None
        if cruising:
            plan.after_junction = plan.seen_cruising = True
        elif not plan.after_junction:
            # out of the coordination zone without passing the junction (an off-ramp on the way):
            # the plan is over, and its command must not follow the vehicle to its destination
            self._finish(plan, commands)
            return
        elif not plan.seen_cruising:
            return  # between the zones (inside the junction itself): keep the last command
        step = close_step(
            state,
            obs.vehicles.get(plan.predecessor_id),
            plan.junction_id,
            self._gap_s,
            self.closing_time_s,
            ctx,
        )
        if step.action == "hold":
            commands.append(SetSpeed(plan.vehicle_id, step.speed_mps))
            return
        self._finish(plan, commands)
        if step.action == "leave":  # it ended up ahead of the vehicle it was to follow
            commands.append(LeavePlatoon(plan.vehicle_id))
            if touched is not None:
                touched.add(plan.vehicle_id)

    def _approach_speed(self, plan: _Plan, state: VehicleState, now_s: float) -> float:
        """Re-plan the catch-up from the measured state; hold what covers the profile's next period.

        Commands are held for a whole control period, so the follower can end up a little fast near
        the junction, where the exact profile (arrive on time *and* at V0) no longer exists. Then the
        end speed is relaxed to the lowest one in (V0, V̂f] that still arrives on time (the vehicle
        brakes behind its leader after the junction); only when no end speed helps does it chase at
        V̂f as the paper says.
        """
        ctx, planner = self._ctx(), self._planner
        assert planner is not None  # set with the context
        distance = max(state.dist_to_junction_m or 0.0, 0.0)
        left_s = plan.target_time_s - now_s
        cap = ctx.v_cap_mps
        v_now = min(max(state.speed_mps, 0.0), cap)
        if self.replan_tolerance_s > 0.0:
            held = self._planned_speed(plan, distance, v_now, now_s)
            if held is not None:
                return held
        profile = planner.profile(distance, left_s, v_now, ctx.v0_mps)
        if profile.status == "late":
            # the status alone needs no solving for the cruise speed
            if planner.status(distance, left_s, v_now, cap) == "late":
                plan.profile = None
                return cap
            lo, hi = ctx.v0_mps, cap
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if planner.status(distance, left_s, v_now, mid) == "late" else (lo, mid)
            profile = planner.profile(distance, left_s, v_now, hi)
        plan.profile = profile if profile.status == "on_time" else None
        plan.planned_at_s = now_s
        return planner.command_mps(profile)

    def _planned_speed(self, plan: _Plan, distance_m: float, v_now: float, now_s: float) -> float | None:
        """The command that follows the profile in force while the follower keeps to it; ``None``:
        re-plan. It covers what the profile covers in the next period, as a re-planned one would."""
        profile, tol_s = plan.profile, self.replan_tolerance_s
        if profile is None or tol_s <= 0.0:
            return None
        planner = self._planner
        assert planner is not None
        elapsed_s = now_s - plan.planned_at_s
        remaining_m = profile.distance_m - planner.distance_m(profile, elapsed_s)
        v_plan = planner.speed_mps(profile, elapsed_s)
        if abs(distance_m - remaining_m) > tol_s * max(v_plan, 1.0):
            return None
        if abs(v_now - v_plan) > tol_s * min(planner.accel_mps2, planner.decel_mps2):
            return None
        return planner.command_along_mps(profile, elapsed_s, v_now)

    def _finish(self, plan: _Plan, commands: list[Command]) -> None:
        commands.append(ReleaseSpeed(plan.vehicle_id))
        del self._plans[plan.vehicle_id]


def _note_links(command: Command, touched: set[str]) -> None:
    """Add the vehicles next to whose links ``command`` may change roles (joins and leaves)."""
    if isinstance(command, JoinPlatoon):
        touched.add(command.vehicle_id)
        touched.add(command.leader_id)
    elif isinstance(command, LeavePlatoon):
        touched.add(command.vehicle_id)


def _gap_s(value: float) -> float:
    b = BOUNDS["platoon_gap_s"]
    return check_range("platoon_gap_s", value, b.lo, b.hi)


def _size(value: int) -> int:
    b = BOUNDS["max_platoon_size"]
    size = check_range("max_platoon_size", value, b.lo, b.hi)
    if size != int(size):
        raise ConfigError("max_platoon_size", f"expected an integer in [{b.lo:g}, {b.hi:g}], got {value!r}")
    return int(size)


register_controller("threshold", ThresholdController)
