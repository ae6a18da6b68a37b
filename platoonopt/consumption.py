"""One cost protocol for the model side: HBEFA fuel in grams or battery energy in watt-hours.

The analysis (ΔF1, ΔF2, ΔTC, r*, the closed-loop model) and the optimizing controller (pairing, QP,
NLP) price driving through :class:`CostModel`. Every total is in the model's ``cost_unit``: grams
for :class:`~platoonopt.fuel.FuelModel`, watt-hours for :class:`PlatoonEnergy` (the electric truck
of SUMO's ``Energy`` model). The functions of those packages keep their ``_g`` names from the fuel
model; with the electric truck the same numbers are Wh, and the command line labels them so.

- ``cost_rate_milli_s(v, a)``: rate in thousandths of the unit per second at speed v after an
  acceleration a (mg/s, or mWh/s), as SUMO evaluates it (continuous time for the electric truck);
- ``cost_per_m(v)``: unit per metre at constant speed v > 0;
- ``profile_cost(speeds, dt)``: a sampled speed series' total, integrated as SUMO does;
- ``platoon_saving_per_m(v0, eta, first_follower)``: what one trailing member saves per platooned
  metre at V0: η·θ for fuel (the paper's ΔF2 = −η·θ·D2), the drag-reduced follower's saving (plus,
  for a platoon's first follower, its leader's) for the electric truck, where η is not used;
- ``join_cost(v0)``: a fixed cost of each platoon join besides the maneuver (0 for fuel, the paper's
  model; for the electric truck the battery energy lost in the speed excursion every CACC follower
  drives while it closes in, see :meth:`PlatoonEnergy.join_cost`).

:class:`PlatoonEnergy` is a thin adapter: every rate is :class:`~platoonopt.energy.EnergyModel`'s,
the saving comes from :func:`~platoonopt.energy.drag_reduction` at one bumper-to-bumper gap (see
:func:`platoonopt.scenario.drafting.platoon_energy` for the gap the closed loop settles at).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from platoonopt.energy import SUMO_EMISSION_CLASS, EnergyModel, drag_reduction
from platoonopt.errors import check_range

COST_UNITS = ("g", "Wh")
_GRAM_KEY = re.compile(r"_g(?=$|_per_)")


@runtime_checkable
class CostModel(Protocol):
    """What the analysis and the controllers need of a truck's consumption (see the module)."""

    cost_unit: str
    emission_class: str

    def cost_rate_milli_s(self, v_mps: ArrayLike, a_mps2: ArrayLike) -> np.ndarray: ...

    def cost_per_m(self, v_mps: ArrayLike) -> np.ndarray: ...

    def profile_cost(self, speeds_mps: ArrayLike, dt_s: float) -> float: ...

    def platoon_saving_per_m(self, v0_mps: float, eta: float, first_follower: bool = True) -> float: ...

    def join_cost(self, v0_mps: float) -> float: ...


@dataclass(frozen=True)
class PlatoonEnergy:
    """An electric truck priced in Wh, its platoon saving from the drag reduction at ``gap_m``.

    Attributes:
        model: the truck (SUMO's ``Energy/unknown`` parameters).
        gap_m: bumper-to-bumper gap of a settled platoon follower (m).
        join_excursion_mps: how far above V0 a joining CACC follower drives while it closes in
            (m/s; the closing margin of :mod:`platoonopt.sumo.cacc`).
    """

    model: EnergyModel
    gap_m: float
    join_excursion_mps: float = 1.0

    cost_unit: ClassVar[str] = "Wh"
    emission_class: ClassVar[str] = SUMO_EMISSION_CLASS

    def __post_init__(self) -> None:
        object.__setattr__(self, "gap_m", check_range("gap_m", self.gap_m, 0.0, 1000.0))
        dv = check_range("join_excursion_mps", self.join_excursion_mps, 0.0, 100.0)
        object.__setattr__(self, "join_excursion_mps", dv)

    @property
    def follower_reduction(self) -> float:
        """ΔCd/Cd of the follower at ``gap_m``."""
        return float(drag_reduction("follower", self.gap_m))

    @property
    def leader_reduction(self) -> float:
        """ΔCd/Cd of the platoon's first member while its first follower is ``gap_m`` behind it."""
        return float(drag_reduction("leader", self.gap_m))

    # ------------------------------------------------------------------ protocol
    def cost_rate_milli_s(self, v_mps: ArrayLike, a_mps2: ArrayLike) -> np.ndarray:
        """Battery energy rate in mWh/s at (v, a), continuous time (``EnergyModel.rate_wh_s`` × 1000)."""
        return self.model.rate_wh_s(v_mps, a_mps2) * 1000.0

    def cost_per_m(self, v_mps: ArrayLike) -> np.ndarray:
        """Battery energy per metre (Wh/m) at constant speed, auxiliaries included."""
        return self.model.energy_per_m_wh(v_mps)

    def profile_cost(self, speeds_mps: ArrayLike, dt_s: float) -> float:
        """Battery energy (Wh) of a speed series sampled every ``dt_s``, as SUMO integrates it."""
        return self.model.profile_energy_wh(speeds_mps, dt_s)

    def platoon_saving_per_m(self, v0_mps: float, eta: float, first_follower: bool = True) -> float:
        """Wh per platooned metre at V0 a trailing member saves; ``eta`` is not used (SUMO drafts).

        The follower's saving at ``gap_m``, plus the leader's when ``first_follower`` (SUMO gives a
        platoon's first member the leader band of its first follower's gap, middle members none).
        """
        saving = self.drafting_saving_wh_per_m(v0_mps, "follower")
        if first_follower:
            saving += self.drafting_saving_wh_per_m(v0_mps, "leader")
        return saving

    def smooth_rate_milli_s(self, v_mps, a_mps2, smoothing_mwh_s: float, sqrt=np.sqrt):  # noqa: ANN001, ANN201
        """A smooth stand-in of :meth:`cost_rate_milli_s` (mWh/s) for gradient-based solvers.

        With wheel power P the battery rate is P/η_p for P > 0 and P·η_r otherwise, i.e.
        ½(1/η_p + η_r)·P + ½(1/η_p − η_r)·|P|, plus the auxiliaries; |P| becomes
        sqrt(P² + ε²) with ε = ``smoothing_mwh_s`` (as wheel power, in mWh/s). ``sqrt`` may be
        CasADi's, so the expression builds on symbols as well as on numbers.
        """
        from platoonopt.energy import AIR_DENSITY_KG_M3, GRAVITY_MPS2

        m = self.model
        k = 0.5 * AIR_DENSITY_KG_M3 * m.front_area_m2 * m.air_drag_coefficient
        wheel_mwh_s = (
            (m.mass_kg + m.rotating_mass_kg) * v_mps * a_mps2
            + k * v_mps * v_mps * v_mps
            + m.roll_drag_coefficient * GRAVITY_MPS2 * m.mass_kg * v_mps
        ) / 3.6
        up, down = 1.0 / m.propulsion_efficiency, m.recuperation_efficiency
        magnitude = sqrt(wheel_mwh_s * wheel_mwh_s + smoothing_mwh_s**2)
        return 0.5 * (up + down) * wheel_mwh_s + 0.5 * (up - down) * magnitude + m.aux_power_w / 3.6

    def join_cost(self, v0_mps: float) -> float:
        """Battery energy (Wh) lost in one speed excursion V0 → V0 + ``join_excursion_mps`` → V0.

        Speeding up takes W/η_p from the battery and slowing down returns W·η_r, with
        W = ½·(m + m_rot)·((V0 + Δv)² − V0²) the kinetic energy of the excursion: a loss of
        W·(1/η_p − η_r) (44 % of W for the shipped truck), whatever the time it takes.
        """
        m = self.model
        v0 = check_range("v0_mps", v0_mps, 0.0, None, lo_open=True)
        kinetic_j = 0.5 * (m.mass_kg + m.rotating_mass_kg) * ((v0 + self.join_excursion_mps) ** 2 - v0**2)
        return kinetic_j * (1.0 / m.propulsion_efficiency - m.recuperation_efficiency) / 3600.0

    # ------------------------------------------------------------------ helpers
    def drafting_saving_wh_per_m(self, v_mps: float, position: str) -> float:
        """Energy per metre (Wh/m) a ``position`` member saves at constant ``v_mps`` and ``gap_m``."""
        reduction = self.follower_reduction if position == "follower" else self.leader_reduction
        solo = float(self.model.energy_per_m_wh(v_mps))
        return solo - float(self.model.drafting(reduction).energy_per_m_wh(v_mps))

    def wheel_power_kinks_mps(self, a_mps2: float) -> tuple[float, ...]:
        """Speeds (m/s, > 0) where the wheel power at fixed acceleration crosses zero.

        There the battery rate switches between the propulsion and the recuperation branch; the exact
        integrators of :mod:`platoonopt.analysis.profile_fuel` split their pieces at these speeds.
        Wheel power / v = M·a + Cr·g·m + k·v² (M = mass + rotating mass, k = ½ρ·A·Cd), so the kink is
        at v = sqrt(−(M·a + Cr·g·m) / k) when that is real.
        """
        from platoonopt.energy import AIR_DENSITY_KG_M3, GRAVITY_MPS2

        m = self.model
        k = 0.5 * AIR_DENSITY_KG_M3 * m.front_area_m2 * m.air_drag_coefficient
        rest = (m.mass_kg + m.rotating_mass_kg) * a_mps2 + m.roll_drag_coefficient * GRAVITY_MPS2 * m.mass_kg
        if k <= 0.0 or rest >= 0.0:
            return ()
        return (math.sqrt(-rest / k),)


def in_cost_unit(values: Mapping[str, object], cost_unit: str) -> dict[str, object]:
    """``values`` with every key in grams (``…_g``, ``…_g_per_…``) renamed to ``…_wh`` when the
    cost unit is Wh, recursively through nested mappings and lists of mappings; with ``"g"`` unchanged.
    """
    if cost_unit == "g":
        return dict(values)

    def rename(value: object) -> object:
        if isinstance(value, Mapping):
            return {_GRAM_KEY.sub("_wh", str(k)): rename(v) for k, v in value.items()}
        if isinstance(value, list):
            return [rename(v) for v in value]
        return value

    return rename(values)  # type: ignore[return-value]
