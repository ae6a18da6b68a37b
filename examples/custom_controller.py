"""Write your own controller: any object with ``reset`` and ``decide`` plugs into the executor.

This one pairs every truck detected on the ramp with the truck detected just before it on the
mainline, whatever the headway, and asks for nothing else: the executor's platoon manager does the
car-following. It shows the protocol, not a good policy. Runs the single-junction scenario for
5 simulated minutes against the uncoordinated baseline.

    python examples/custom_controller.py
"""

from __future__ import annotations

from collections.abc import Sequence

import platoonopt
from platoonopt.controllers.base import Command, ControlContext, JoinPlatoon, Observation


class RampJoinsMainline:
    name = "ramp-joins-mainline"

    def reset(self, context: ControlContext) -> None:
        self.last_main: dict[str, str] = {}

    def decide(self, observation: Observation) -> Sequence[Command]:
        commands: list[Command] = []
        for event in observation.detections:
            if event.branch == "main":
                self.last_main[event.junction_id] = event.vehicle_id
            elif (leader := self.last_main.get(event.junction_id)) in observation.vehicles:
                commands.append(JoinPlatoon(event.vehicle_id, leader, event.junction_id))
        return commands


def main() -> None:
    result = platoonopt.run(
        "single-junction", RampJoinsMainline(), seed=1, overrides={"duration_s": 300}, baseline=True
    )
    s = result.summary
    print(f"total fuel {s['total_fuel_g']:.0f} g (uncoordinated {s['baseline_total_fuel_g']:.0f} g)")
    print(f"platoons formed {s['platoons_formed']}, platooned {s['platooned_km']:.2f} km")


if __name__ == "__main__":
    main()
