"""Controller commands turned into SUMO calls: the only place that changes a vehicle's driving.

``SetSpeed`` sets speed mode 95 (SUMO's default 31 plus bit 64, "disregard the lane speed limit",
so a catching-up truck may exceed lane limit × speedFactor; its vType ``maxSpeed`` = V̂f still caps
it) and ``setSpeed(min(speed, v_cap_mps))``. A speed command to a platoon member already switched to
the CACC follower type is ignored: the CACC model drives it. ``ReleaseSpeed`` sets ``setSpeed(-1)``
and mode 31. ``JoinPlatoon`` / ``LeavePlatoon`` go to the
:class:`~platoonopt.sumo.platoons.PlatoonManager`. Commands for vehicles no longer in the network
are dropped.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from platoonopt.controllers.base import Command, JoinPlatoon, LeavePlatoon, ReleaseSpeed, SetSpeed
from platoonopt.errors import ConfigError
from platoonopt.sumo.backend import SPEED_MODE_COMMANDED, SPEED_MODE_DEFAULT, SumoConnection
from platoonopt.sumo.events import EventLog
from platoonopt.sumo.platoons import PlatoonManager, Role


class CommandApplier:
    """Applies commands and remembers which vehicles are under a speed command."""

    def __init__(self, conn: SumoConnection, events: EventLog, v_cap_mps: float) -> None:
        self.conn = conn
        self.events = events
        self.v_cap_mps = v_cap_mps
        self.platoons: PlatoonManager | None = None
        self.commanded: dict[str, float] = {}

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
                speed = min(max(float(cmd.speed_mps), 0.0), self.v_cap_mps)
                previous = self.commanded.get(v)
                if previous is None:
                    vehicle.setSpeedMode(v, SPEED_MODE_COMMANDED)
                    self.events.add(t, "speed_command", v, value=speed)
                if previous is None or abs(previous - speed) > 1e-9:
                    vehicle.setSpeed(v, speed)
                    self.commanded[v] = speed
            elif isinstance(cmd, ReleaseSpeed):
                if cmd.vehicle_id in alive:
                    self.release(t, cmd.vehicle_id)
            elif isinstance(cmd, JoinPlatoon):
                platoons.join(t, cmd.vehicle_id, cmd.leader_id, cmd.junction_id, alive)
            elif isinstance(cmd, LeavePlatoon):
                if cmd.vehicle_id in alive:
                    platoons.leave(t, cmd.vehicle_id)
            else:
                raise ConfigError("controller", f"{source!r} returned an unknown command {cmd!r}")

    def release(self, t: float, v: str) -> None:
        """Hand ``v``'s speed back to SUMO (no-op when it is not under a speed command)."""
        if self.commanded.pop(v, None) is None:
            return
        self.conn.vehicle.setSpeed(v, -1)
        self.conn.vehicle.setSpeedMode(v, SPEED_MODE_DEFAULT)
        self.events.add(t, "speed_release", v)

    def forget(self, v: str) -> None:
        """``v`` left the network."""
        self.commanded.pop(v, None)
