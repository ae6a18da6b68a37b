"""Drafting in SUMO: extra truck vTypes whose air drag is lowered by platoon position and gap band.

SUMO's Energy model reads ``airDragCoefficient`` from the vType, and a vehicle's type can change at
runtime, so drafting is simulated by switching a platoon member to the type of its current gap band
(:class:`platoonopt.sumo.drafting.DraftingTypes`). Each band is a gap interval
``[lo_m, hi_m)`` (bumper to bumper) with one drag reduction: the midrange of
:func:`~platoonopt.energy.drag_reduction` over the interval, which bounds the reduction's error by half
its spread over the band. A follower's bands are CACC types (``cav_cacc_d<k>``), a platoon leader's
(gap to its first follower) are copies of the plain truck type (``cav_lead_d<k>``). Beyond the last band
the plain types apply. :func:`banding_error` gives the energy error of the banding against the
continuous curve at constant speed; the measured values are in ``docs/design/drafting-in-sumo.md``.

A member that both follows and leads (a middle member of a longer platoon) gets its follower band only:
the drafting curve is measured on two-truck platoons, and the follower's reduction dominates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from platoonopt.energy import EnergyModel, drag_reduction

#: Band edges (m, bumper-to-bumper gap) of the follower and leader types.
FOLLOWER_EDGES_M: tuple[float, ...] = (0.0, 16.0, 24.0, 34.0, 48.0, 70.0, 95.0, 120.0, 150.0)
LEADER_EDGES_M: tuple[float, ...] = (0.0, 16.0, 30.0, 50.0)
FOLLOWER_TYPE_PREFIX = "cav_cacc_d"
LEADER_TYPE_PREFIX = "cav_lead_d"
_GRID_PER_BAND = 2001


@dataclass(frozen=True)
class DraftingBand:
    """One gap band: members at ``lo_m <= gap < hi_m`` drive ``type_id`` with Cd × (1 − ``reduction``)."""

    type_id: str
    position: str  # "leader" or "follower"
    lo_m: float
    hi_m: float
    reduction: float


def _bands(position: str, edges_m: tuple[float, ...], prefix: str) -> tuple[DraftingBand, ...]:
    out = []
    for k, (lo, hi) in enumerate(zip(edges_m[:-1], edges_m[1:], strict=True)):
        curve = drag_reduction(position, np.linspace(lo, hi, _GRID_PER_BAND))
        out.append(DraftingBand(f"{prefix}{k}", position, lo, hi, 0.5 * float(curve.max() + curve.min())))
    return tuple(out)


FOLLOWER_BANDS = _bands("follower", FOLLOWER_EDGES_M, FOLLOWER_TYPE_PREFIX)
LEADER_BANDS = _bands("leader", LEADER_EDGES_M, LEADER_TYPE_PREFIX)
DRAFTING_BANDS: tuple[DraftingBand, ...] = (*LEADER_BANDS, *FOLLOWER_BANDS)


def band_for(position: str, gap_m: float | None) -> DraftingBand | None:
    """The band of a ``position`` member at bumper-to-bumper ``gap_m``; ``None`` beyond the last band."""
    if gap_m is None or gap_m < 0.0:
        return None
    for band in LEADER_BANDS if position == "leader" else FOLLOWER_BANDS:
        if gap_m < band.hi_m:
            return band
    return None


def banding_error(model: EnergyModel, v_mps: float, position: str, gap_m: np.ndarray) -> np.ndarray:
    """Energy error of the band types against the continuous curve at constant speed ``v_mps``.

    Relative to the solo truck's energy per metre: (banded − continuous) / solo, for each gap.
    """
    solo = float(model.energy_per_m_wh(v_mps))

    def per_m(reduction: float) -> float:
        return float(model.drafting(reduction).energy_per_m_wh(v_mps))

    out = []
    for g in np.atleast_1d(np.asarray(gap_m, dtype=float)):
        band = band_for(position, float(g))
        out.append(per_m(band.reduction if band else 0.0) - per_m(float(drag_reduction(position, g))))
    return np.array(out) / solo


# ---------------------------------------------------------------------- the model side's cost
def cacc_bumper_gap_m(r2_m: float) -> float:
    """Bumper-to-bumper gap (m) of a settled CACC follower at V0, minGap included, as the drag
    reduction is priced. (:func:`platoonopt.analysis.closed_loop.settled_gap_m` is SUMO's
    car-following gap, net of minGap, which the ledger compares with r2.)

    SUMO's CACC keeps ``tau·v`` with ``tau = CACC_GAP_FRACTION·r2_m / v0_mps``
    (:func:`platoonopt.scenario.demand.vtype_elements`), i.e. ``CACC_GAP_FRACTION·r2_m`` at V0, plus the
    follower's ``minGap``: 20.5 m at the default r2 = 20 m. Measured behind a platoon leader at V0
    (``tests/sumo/test_drafting_sumo.py``) it settles at 23.7 m; both lie in the follower band
    [16, 24) m, whose type SUMO drives, and the curve at 20.5 m (18.9 %) is within 0.2 % of that band's
    reduction (18.9 %).
    """
    from platoonopt.scenario.demand import CACC_GAP_FRACTION, TRUCK_MIN_GAP_M

    return CACC_GAP_FRACTION * r2_m + TRUCK_MIN_GAP_M


def cost_model(params: object) -> object:
    """The model side's :class:`~platoonopt.consumption.CostModel` for run parameters ``params``.

    ``powertrain="electric"``: the shipped electric truck (:meth:`EnergyModel.electric_truck`) with its
    platoon saving at :func:`cacc_bumper_gap_m`, in Wh. Otherwise the HBEFA fuel model of
    ``cav_emission_class``, in g.
    """
    if getattr(params, "powertrain", "hbefa") == "electric":
        from platoonopt.consumption import PlatoonEnergy

        return PlatoonEnergy(EnergyModel.electric_truck(), cacc_bumper_gap_m(params.r2_m))  # type: ignore[attr-defined]
    from platoonopt.fuel import FuelModel

    return FuelModel.from_sumo(params.cav_emission_class)  # type: ignore[attr-defined]
