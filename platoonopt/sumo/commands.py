"""Controller commands turned into SUMO calls: the only place that changes a vehicle's driving.

``SetSpeed(v, u)`` makes ``min(u, v_cap_mps)`` the vehicle's own maximum speed
(``vehicle.setMaxSpeed``) and its speed factor 1, so its desired speed is the command even above
V0 = lane limit × the truck's speed factor (the lane limits are above V̂f in every scenario; its
vType ``maxSpeed`` = V̂f caps it anyway). SUMO's car-following model then drives it there at the
vType's ``accel`` / ``decel``, exactly as ``setSpeed`` with speed mode 31 + 64 would, but keeps every
safety of normal driving: ``setSpeed`` under a speed mode that regards the maximum deceleration
(bit 2, part of the default 31) cannot brake harder than ``decel`` even when a collision is near,
and commanded trucks behind a merge did collide that way; without bit 2 it brakes without any
limit. ``ReleaseSpeed`` restores the vehicle's own maximum speed and speed factor. A speed command
to a platoon member already switched to the CACC follower type is ignored: the CACC model drives
it. ``JoinPlatoon`` / ``LeavePlatoon`` go to the :class:`~platoonopt.sumo.platoons.PlatoonManager`.
Commands for vehicles no longer in the network are dropped.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from platoonopt.controllers.base import Command, JoinPlatoon, LeavePlatoon, ReleaseSpeed, SetSpeed
from platoonopt.errors import ConfigError
from platoonopt.sumo.backend import SumoConnection
from platoonopt.sumo.events import EventLog
from platoonopt.sumo.platoons import PlatoonManager, Role

#: Lowest maximum speed set for a command of 0 (SUMO needs a positive maximum speed).
MIN_COMMAND_MPS = 0.01


class CommandApplier:
    """Applies commands and remembers which vehicles are under a speed command."""

    def __init__(self, conn: SumoConnection, events: EventLog, v_cap_mps: float) -> None:
        self.conn = conn
        self.events = events
        self.v_cap_mps = v_cap_mps
        self.platoons: PlatoonManager | None = None
        self.commanded: dict[str, float] = {}
        self._own: dict[str, tuple[float, float]] = {}  # vehicle -> (max speed, speed factor) before

    def apply(self, t: float, commands: Sequence[Command], alive: Mapping[str, object], source: str) -> None:
        """Apply ``commands`` at time ``t``; ``alive`` holds the controlled vehicles in the network."""
        vehicle = self.conn.vehicle
        platoons = self.platoons
        assert platoons is not None
        for cmd in commands:
            if isinstance(cmd, SetSpeed):
                v = cmd.vehicle_id
                if v not in alive or platoons.role(v) is Role.FOLLOWER:
                    continue
                speed = min(max(float(cmd.speed_mps), MIN_COMMAND_MPS), self.v_cap_mps)
                previous = self.commanded.get(v)
                if previous is None:
                    self._own[v] = (vehicle.getMaxSpeed(v), vehicle.getSpeedFactor(v))
                    # the first setMaxSpeed gives the vehicle its own vType copy, which re-draws
                    # its speed factor from the type: set the factor after it
                    vehicle.setMaxSpeed(v, speed)
                    vehicle.setSpeedFactor(v, 1.0)
                    self.events.add(t, "speed_command", v, value=speed)
                elif abs(previous - speed) > 1e-9:
                    vehicle.setMaxSpeed(v, speed)
                self.commanded[v] = speed
            elif isinstance(cmd, ReleaseSpeed):
                if cmd.vehicle_id in alive:
                    self.release(t, cmd.vehicle_id)
            elif isinstance(cmd, JoinPlatoon):
                platoons.join(t, cmd.vehicle_id, cmd.leader_id, cmd.junction_id, alive, cmd.with_followers)
            elif isinstance(cmd, LeavePlatoon):
                if cmd.vehicle_id in alive:
                    platoons.leave(t, cmd.vehicle_id, with_followers=cmd.with_followers)
            else:
                raise ConfigError("controller", f"{source!r} returned an unknown command {cmd!r}")

    def release(self, t: float, v: str) -> None:
        """Hand ``v``'s speed back to SUMO (no-op when it is not under a speed command)."""
        if self.commanded.pop(v, None) is None:
            return
        max_speed, factor = self._own.pop(v)
        self.conn.vehicle.setMaxSpeed(v, max_speed)
        self.conn.vehicle.setSpeedFactor(v, factor)
        self.events.add(t, "speed_release", v)

    def forget(self, v: str) -> None:
        """``v`` left the network."""
        self.commanded.pop(v, None)
        self._own.pop(v, None)
