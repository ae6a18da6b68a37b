"""When a junction's plan still holds: the MPC re-plans on events and deviations, not every period.

A junction's plan (its pairing and each member's command) is kept from one control period to the
next while

1. nothing the pairing reads has changed (:class:`PlanKey`): the same vehicles in the coordination
   zone (a detection, a passage, an exit or an off-ramp changes them), the same anchor (the last
   vehicle past the junction, while it can still be joined, and the members ahead of it), the same
   platoon links as the executor keeps them, and no member handed to the fallback rule; and
2. every vehicle is where the plan put it (:class:`Track`): its measured distance to the junction
   and speed within a tolerance of the plan's prediction.

Otherwise the junction is re-planned from the measured states, pairing and QPs, as it is every
period with a zero tolerance. While a plan holds, each member gets its command from the plan: a QP
member the speed of its stored profile one control period ahead, a late member V̂f, a released
vehicle nothing.

What a track predicts, by what its vehicle was told:

- ``profile``: the QP profile (speed piecewise linear, position exact for its piecewise-constant
  accelerations), held at its end speed past its end;
- ``cruise``: released at V0 and on time, it keeps its speed;
- ``chase``: it speeds up at ``accel_mps2`` to V̂f and holds it;
- ``hold``: nothing (its last seconds before the junction, under the command in force; its passage
  re-plans the junction).
"""

from __future__ import annotations

import bisect
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Literal

from platoonopt.controllers.base import VehicleState
from platoonopt.controllers.qp import SpeedProfile

TrackKind = Literal["profile", "cruise", "chase", "hold"]


@dataclass(frozen=True, eq=False)
class Track:
    """What the plan expects of one vehicle from ``start_s`` on (distance to the junction and speed).

    ``dist_m``/``speed_mps``: the measured state the plan started from; ``arrival_s``: its planned
    junction passage (absolute, s); ``predecessor_id``: the member it follows; ``profile``: the QP
    profile (``profile`` kind); ``target_mps`` and ``accel_mps2``: the speed a chaser goes to and
    how fast.
    """

    kind: TrackKind
    start_s: float
    dist_m: float
    speed_mps: float
    arrival_s: float
    predecessor_id: str | None = None
    profile: SpeedProfile | None = None
    target_mps: float = 0.0
    accel_mps2: float = 0.0

    def predict(self, time_s: float) -> tuple[float, float] | None:
        """(distance to the junction in m, speed in m/s) expected at ``time_s``; ``None``: not predicted."""
        tau = max(time_s - self.start_s, 0.0)
        if self.kind == "hold":
            return None
        if self.kind == "cruise":
            return self.dist_m - self.speed_mps * tau, self.speed_mps
        if self.kind == "chase":
            gain = max(self.target_mps - self.speed_mps, 0.0)
            ramp_s = gain / self.accel_mps2 if self.accel_mps2 > 0 else 0.0
            t = min(tau, ramp_s)
            moved = (
                self.speed_mps * t
                + 0.5 * self.accel_mps2 * t * t
                + max(self.target_mps, self.speed_mps) * (tau - t)
            )
            speed = (
                self.speed_mps + self.accel_mps2 * t if tau < ramp_s else max(self.target_mps, self.speed_mps)
            )
            return self.dist_m - moved, speed
        moved, speed = profile_state(self.profile, tau)
        return self.dist_m - moved, speed

    def within(self, state: VehicleState, time_s: float, tol_m: float, tol_mps: float) -> bool:
        """Whether ``state`` lies within ``tol_m`` and ``tol_mps`` of the prediction (True if none)."""
        expected = self.predict(time_s)
        if expected is None or state.dist_to_junction_m is None:
            return True
        return (
            abs(state.dist_to_junction_m - expected[0]) <= tol_m
            and abs(state.speed_mps - expected[1]) <= tol_mps
        )

    def speed_command_mps(self, time_s: float, period_s: float) -> float:
        """The profile's speed one control period after ``time_s`` (``profile`` kind)."""
        return profile_state(self.profile, time_s - self.start_s + period_s)[1]


def profile_state(profile: SpeedProfile | None, tau_s: float) -> tuple[float, float]:
    """(distance travelled in m, speed in m/s) ``tau_s`` into a profile; past its end, at its end speed."""
    if profile is None:
        raise ValueError("a profile track needs its profile")
    return _knots(profile).state(tau_s)


@dataclass(frozen=True)
class _Knots:
    """A profile's knots as Python floats: one scalar look-up per period needs no numpy call."""

    time_s: list[float]
    position_m: list[float]
    speed_mps: list[float]
    accel_mps2: list[float]

    def state(self, tau_s: float) -> tuple[float, float]:
        t, p, v, a = self.time_s, self.position_m, self.speed_mps, self.accel_mps2
        if tau_s >= t[-1]:
            return p[-1] + v[-1] * (tau_s - t[-1]), v[-1]
        k = min(max(bisect.bisect_right(t, tau_s) - 1, 0), len(a) - 1)
        dt = tau_s - t[k]
        return p[k] + v[k] * dt + 0.5 * a[k] * dt * dt, v[k] + a[k] * dt


_KNOTS: weakref.WeakKeyDictionary[SpeedProfile, _Knots] = weakref.WeakKeyDictionary()


def _knots(profile: SpeedProfile) -> _Knots:
    knots = _KNOTS.get(profile)
    if knots is None:
        knots = _KNOTS[profile] = _Knots(
            profile.time_s.tolist(),
            profile.position_m.tolist(),
            profile.speed_mps.tolist(),
            profile.accel_mps2.tolist(),
        )
    return knots


@dataclass(frozen=True)
class PlanKey:
    """What the pairing of one junction reads besides the vehicles' motion.

    ``vehicle_ids``: the zone's vehicles (sorted); ``anchor``: (id, passage time in s, members ahead)
    of the anchor, or ``None``; ``links``: the predecessor each zone vehicle is linked to.
    """

    vehicle_ids: tuple[str, ...]
    anchor: tuple[str, float, int] | None
    links: tuple[str | None, ...]


@dataclass(frozen=True, eq=False)
class JunctionPlan:
    """A junction's plan: its key, when it was made and each zone vehicle's track (in command order).

    ``reusable`` is False when some member was handed to the fallback rule (whose commands follow
    the observations of every period).
    """

    key: PlanKey
    time_s: float
    tracks: Mapping[str, Track]
    reusable: bool = True

    def holds(
        self, key: PlanKey, states: Sequence[VehicleState], time_s: float, tol_m: float, tol_mps: float
    ) -> bool:
        """Whether the plan still holds at ``time_s`` for a zone with ``key`` and ``states``."""
        return self.matches(key, tol_m, tol_mps) and not self.off_track(states, time_s, tol_m, tol_mps)

    def matches(self, key: PlanKey, tol_m: float, tol_mps: float) -> bool:
        """Whether the plan may be kept for a zone with ``key`` (tolerances 0: never)."""
        return self.reusable and key == self.key and tol_m > 0 and tol_mps > 0

    def off_track(
        self, states: Sequence[VehicleState], time_s: float, tol_m: float, tol_mps: float
    ) -> list[VehicleState]:
        """The vehicles of ``states`` farther than the tolerances from their tracks."""
        tracks = self.tracks
        return [
            s
            for s in states
            if s.vehicle_id in tracks and not tracks[s.vehicle_id].within(s, time_s, tol_m, tol_mps)
        ]

    def after_leaving(
        self,
        present: set[str],
        passed_s: Mapping[str, float],
        anchor: tuple[str, float, int] | None,
        tol_s: float,
    ) -> JunctionPlan | None:
        """The plan for the vehicles still in the zone (``present``); ``None``: re-plan the rest.

        A vehicle that passed the junction (``passed_s``: id -> passage time, s) must have passed
        within ``tol_s`` of its expected passage (a chaser and a vehicle in its last seconds, under
        the command in force, are not held to it: the slots behind them are planned in absolute
        time); one that left the zone otherwise (an off-ramp, an exit) must have no member planned
        behind it. The new ``anchor`` must be a vehicle that passed now, or the old one.
        """
        gone = [v for v in self.key.vehicle_ids if v not in present]
        if not gone:
            return self
        followed = {t.predecessor_id for t in self.tracks.values()}
        for v in gone:
            track = self.tracks.get(v)
            if track is None:
                return None
            if v not in passed_s:
                if v in followed:
                    return None
            elif track.kind in ("profile", "cruise") and abs(passed_s[v] - track.arrival_s) > tol_s:
                return None
        if anchor != self.key.anchor and (
            anchor is None or anchor[0] not in gone or anchor[0] not in passed_s
        ):
            return None
        kept = [
            (v, link) for v, link in zip(self.key.vehicle_ids, self.key.links, strict=True) if v in present
        ]
        key = PlanKey(tuple(v for v, _ in kept), anchor, tuple(link for _, link in kept))
        tracks = {v: t for v, t in self.tracks.items() if v in present}
        return JunctionPlan(key, self.time_s, tracks, self.reusable)

    def with_tracks(self, tracks: Mapping[str, Track]) -> JunctionPlan:
        """The same plan with some vehicles' tracks replaced (re-solved profiles)."""
        return JunctionPlan(self.key, self.time_s, {**self.tracks, **tracks}, self.reusable)

    def refreshed(
        self,
        states: Sequence[VehicleState],
        time_s: float,
        tol: tuple[float, float],
        hold_s: float,
        v_cap_mps: float,
        resolve: Callable[[VehicleState, Track, float, float], Track | None],
    ) -> JunctionPlan | None:
        """The plan with the vehicles off their tracks put back on one, or ``None``: re-pair.

        A chaser goes on chasing, predicted anew from where it is; a QP member gets a new profile
        to the same slot from ``resolve(state, track, dist_m, speed_mps)`` (``None`` there: re-pair)
        unless it is in its last ``hold_s`` before the junction, where the command in force holds
        as in a re-plan; a released vehicle off its course re-pairs the junction.
        """
        resolved: dict[str, Track] = {}
        for state in self.off_track(states, time_s, *tol):
            track = self.tracks[state.vehicle_id]
            dist_m = max(state.dist_to_junction_m or 0.0, 0.0)
            speed = min(max(state.speed_mps, 0.0), v_cap_mps)
            if track.kind == "chase":
                resolved[state.vehicle_id] = replace(track, start_s=time_s, dist_m=dist_m, speed_mps=speed)
            elif track.kind != "profile":
                return None
            elif track.arrival_s - time_s >= hold_s:
                new = resolve(state, track, dist_m, speed)
                if new is None:
                    return None
                resolved[state.vehicle_id] = new
        return self.with_tracks(resolved) if resolved else self

    def kept_track(
        self,
        state: VehicleState,
        predecessor_id: str | None,
        arrival_s: float,
        time_s: float,
        tol: tuple[float, float, float],
    ) -> Track | None:
        """The member's ``profile`` track if a new pairing gives it the same slot and it still follows it.

        Same slot: the same predecessor and a planned passage within ``tol[0]`` s of the track's;
        ``tol[1]``, ``tol[2]``: the distance (m) and speed (m/s) tolerances. ``None``: solve anew.
        """
        track = self.tracks.get(state.vehicle_id)
        tol_s, tol_m, tol_mps = tol
        if track is None or track.kind != "profile" or tol_m <= 0 or tol_mps <= 0:
            return None
        if track.predecessor_id != predecessor_id or abs(track.arrival_s - arrival_s) > tol_s:
            return None
        return track if track.within(state, time_s, tol_m, tol_mps) else None
