"""Per-vehicle fuel ledger: SUMO's own fuel every step, split by zone, with the platooning saving η.

Every step the executor reads ``vehicle.getFuelConsumption`` (mg/s over the last step) for every
vehicle in the network and books ``rate × step_length`` here. Each booking goes to exactly one zone
of the vehicle's ledger: the *coordination zone* (between a junction's D1 detector and the
junction, on either approach), else the *cruising zone* (within D2 after a junction along the
mainline), else *elsewhere*; where zones of different junctions overlap the coordination zone wins.
Per junction, fuel in its own coordination and cruising zones is kept separately (those may overlap
across junctions, so per-junction sums can exceed the per-vehicle zone totals).

How η is applied (SUMO does not model drag reduction): SUMO's fuel is always recorded unchanged as
*raw* fuel. A trailing platoon member that is *platooned* at the end of a step -- SUMO reports the
member directly ahead on its lane is its predecessor in the platoon, within ``r2_m`` bumper to bumper
-- is credited ``η × raw`` for that step, so its *effective* fuel is ``(1 − η) × raw`` for the step.
Platoon leaders, members still catching up or further than ``r2_m`` back, and every other vehicle
have effective = raw. The saving is booked in the same zone as the step's fuel, so zone splits hold
for both raw and effective fuel. This departs from the paper only in that the paper applies η to the
whole cruising distance D2 (ΔF2 = −η·θ·D2) while here it applies only while the gap really is
at most ``r2_m``, anywhere in the network.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

ELSEWHERE, COORDINATION, CRUISE = 0, 1, 2
ZONE_NAMES: tuple[str, str, str] = ("elsewhere", "d1", "d2")


class FuelLedger:
    """Accumulates raw and effective fuel (mg) per vehicle slot, per zone and per junction.

    Vehicles get a slot when they first appear (:meth:`add`); per-step calls take numpy arrays of
    slots so the per-step Python work does not grow with a per-vehicle loop. A step is booked as
    :meth:`begin_step` (all vehicles' rates), :meth:`skip_departures`, :meth:`mark_platooned`,
    :meth:`book_zone` (once per zone piece), then :meth:`end_step`; :meth:`book_arrivals` before the
    next step reuses the slots' values.
    """

    def __init__(self, step_length_s: float, eta: float, n_junctions: int, capacity: int = 256) -> None:
        self.step_length_s = float(step_length_s)
        self.eta = float(eta)
        self.slot_of: dict[str, int] = {}
        self.ids: list[str] = []
        cap = max(int(capacity), 16)
        self._raw = np.zeros((cap, 3))  # mg per vehicle and zone
        self._saved = np.zeros((cap, 3))  # mg credited by η
        self._step = np.zeros(cap)  # this step's raw mg per slot (valid for the current slots)
        self._step_saved = np.zeros(cap)
        self._zone = np.zeros(cap, dtype=np.int8)
        self._junction_raw = np.zeros((3, n_junctions))  # [zone, junction], zone 0 unused
        self._junction_saved = np.zeros((3, n_junctions))
        self._platooned: np.ndarray = np.zeros(0, dtype=np.intp)

    # ---------------------------------------------------------------- slots
    def add(self, vehicle_id: str) -> int:
        """The slot of ``vehicle_id``, created on first sight."""
        slot = self.slot_of.get(vehicle_id)
        if slot is not None:
            return slot
        slot = len(self.ids)
        self.slot_of[vehicle_id] = slot
        self.ids.append(vehicle_id)
        if slot >= self._step.shape[0]:
            self._grow()
        return slot

    def _grow(self) -> None:
        cap = 2 * self._step.shape[0]
        self._raw = np.concatenate([self._raw, np.zeros_like(self._raw)])
        self._saved = np.concatenate([self._saved, np.zeros_like(self._saved)])
        self._step = np.resize(self._step, cap)
        self._step_saved = np.zeros(cap)
        self._zone = np.zeros(cap, dtype=np.int8)

    def slots(self, vehicle_ids: Sequence[str]) -> np.ndarray:
        """Slots of already known vehicles, as an index array."""
        return np.fromiter(map(self.slot_of.__getitem__, vehicle_ids), dtype=np.intp, count=len(vehicle_ids))

    # ---------------------------------------------------------------- one step
    def begin_step(self, slots: np.ndarray, rates_mg_s: np.ndarray) -> None:
        """Book this step's SUMO fuel rates (mg/s) of ``slots``; the zone defaults to elsewhere."""
        self._step[slots] = rates_mg_s * self.step_length_s
        self._zone[slots] = ELSEWHERE

    def skip_departures(self, slots: np.ndarray) -> None:
        """Vehicles inserted in this step did not move: SUMO's emission device books nothing for them."""
        self._step[slots] = 0.0

    def book_arrivals(self, slots: np.ndarray) -> None:
        """Vehicles that left the network in this step: book their last step's fuel once more.

        SUMO computes a leaving vehicle's fuel for the step it leaves in, but the vehicle can no longer
        be queried; its previous step's fuel, in the zone it was in then, stands in for it.
        """
        self._raw[slots, self._zone[slots]] += self._step[slots]

    def mark_platooned(self, slots: np.ndarray) -> None:
        """Credit η of this step's fuel to the trailing platoon members in ``slots``."""
        self._platooned = slots
        self._step_saved[slots] = self.eta * self._step[slots]

    def book_zone(self, zone: int, junction_index: int, slots: np.ndarray) -> None:
        """Vehicles in ``slots`` are inside ``zone`` (COORDINATION or CRUISE) of that junction."""
        if slots.size == 0:
            return
        self._junction_raw[zone, junction_index] += self._step[slots].sum()
        if self._platooned.size:
            self._junction_saved[zone, junction_index] += self._step_saved[slots].sum()
        current = self._zone[slots]
        if zone == COORDINATION:
            self._zone[slots] = COORDINATION
        else:
            self._zone[slots] = np.where(current == COORDINATION, COORDINATION, CRUISE)

    def end_step(self, slots: np.ndarray) -> None:
        """Add the step to each vehicle's zone totals."""
        zones = self._zone[slots]
        self._raw[slots, zones] += self._step[slots]
        if self._platooned.size:
            p = self._platooned
            self._saved[p, self._zone[p]] += self._step_saved[p]
            self._step_saved[p] = 0.0
            self._platooned = np.zeros(0, dtype=np.intp)

    # ---------------------------------------------------------------- totals (grams)
    @property
    def n_vehicles(self) -> int:
        return len(self.ids)

    def vehicle_raw_g(self) -> np.ndarray:
        """Raw fuel (g) per slot and zone, shape ``(n_vehicles, 3)`` in :data:`ZONE_NAMES` order."""
        return self._raw[: self.n_vehicles] / 1000.0

    def vehicle_effective_g(self) -> np.ndarray:
        """Effective fuel (g, η applied) per slot and zone, shape ``(n_vehicles, 3)``."""
        n = self.n_vehicles
        return (self._raw[:n] - self._saved[:n]) / 1000.0

    def junction_raw_g(self, zone: int) -> np.ndarray:
        """Raw fuel (g) in ``zone`` of each junction (all vehicles)."""
        return self._junction_raw[zone] / 1000.0

    def junction_effective_g(self, zone: int) -> np.ndarray:
        """Effective fuel (g) in ``zone`` of each junction (all vehicles)."""
        return (self._junction_raw[zone] - self._junction_saved[zone]) / 1000.0
