"""Fuel consumption exactly as SUMO computes it for HBEFA3 and HBEFA4 emission classes.

SUMO's HBEFA3 fuel rate (``src/utils/emissions/HelpersHBEFA3.h``, ``HelpersHBEFA3::compute``) is

    f_mg_s = max((c0 + c1·v·a + c2·v·a² + c3·v + c4·v² + c5·v³) / 3.6, 0)

with v in m/s, a in m/s², the coefficients in g/h (table ``HelpersHBEFA3.cpp``). HBEFA4
(``HelpersHBEFA4.h``, ``HelpersHBEFA4::compute``; SUMO's default model since 1.23) has its own
polynomial with coefficients in mg/s,

    f_mg_s = max(d0 + d1·v + d2·a + d3·v² + d4·v³ + d5·a·v + d6·a·v², 0),

which :class:`FuelModel` holds in the HBEFA3 terms plus two more, in g/h (× 3.6): c0 = 3.6·d0,
c1 (v·a) = 3.6·d5, c3 (v) = 3.6·d1, c4 = 3.6·d3, c5 = 3.6·d4, c6 (a) = 3.6·d2, c7 (a·v²) = 3.6·d6.
Both are zero while the vehicle coasts: when ``v > 0.5 m/s`` (SUMO's ``ZERO_SPEED_ACCURACY``) and
``a`` is below the coasting deceleration of ``PollutantsInterface::Helper::getCoastingDecel``.

The coefficients are not copied from SUMO's C++ tables: they are fitted by least squares to the
output of SUMO's own ``emissionsMap`` tool (:mod:`platoonopt.sumo.emission_fit`) and shipped, for the
classes the scenarios use, in ``models/hbefa3_fuel.csv`` and ``models/hbefa4_fuel.csv`` (see
``models/README.md``). The paper's fuel model (section "Minimizing Fuel Consumption") is the HBEFA3
polynomial; the closed-form analysis and the controllers' profile costs use ``c0..c5`` only.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path
from types import MappingProxyType
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from platoonopt.errors import ConfigError, check_range
from platoonopt.files import atomic_writer
from platoonopt.resources import models_dir

DIESEL_DENSITY_G_PER_L = 836.0
"""Diesel density SUMO uses for ``--emissions.volumetric-fuel`` (``HelpersHBEFA3.h``)."""
PETROL_DENSITY_G_PER_L = 742.0
"""Petrol density SUMO uses for ``--emissions.volumetric-fuel`` (``HelpersHBEFA3.h``)."""

ZERO_SPEED_ACCURACY_MPS = 0.5
"""At or below this speed SUMO never applies the coasting cut (``v > ZERO_SPEED_ACCURACY``)."""
SPEED_DCEL_MIN_MPS = 10.0 / 3.6
"""Below this speed the coasting deceleration is scaled linearly to zero (PHEMlight's ``SPEED_DCEL_MIN``)."""
GRAVITY_MPS2 = 9.81
"""PHEMlight's ``GRAVITY_CONST``, used for the slope term of the coasting deceleration."""

TABLE_FILE = "hbefa3_fuel.csv"
HBEFA4_TABLE_FILE = "hbefa4_fuel.csv"
HBEFA4_CLASS_FILE = "hbefa4_classes.txt"
HBEFA4_EXAMPLE = "TT_AT_gt34-40t_Euro-VI_A-C"

#: All HBEFA3 class names of SUMO (order of the table in ``HelpersHBEFA3.cpp``).
HBEFA3_CLASSES: tuple[str, ...] = (
    "LDV",
    *(f"LDV_G_EU{i}" for i in range(7)),
    "LDV_G_East",
    *(f"LDV_D_EU{i}" for i in range(7)),
    "PC",
    "PC_Alternative",
    *(f"PC_G_EU{i}" for i in range(7)),
    "PC_G_East",
    *(f"PC_D_EU{i}" for i in range(7)),
    "Bus",
    "Coach",
    "HDV",
    "HDV_G",
    *(f"HDV_D_EU{i}" for i in range(7)),
    "HDV_D_East",
)

#: Heavy-duty classes without ``_D_`` in the name that are diesel vehicles all the same.
HEAVY_DIESEL_CLASSES = frozenset({"HDV", "Bus", "Coach"})

#: SUMO 1.28 vClass defaults (``SUMOVTypeParameter::VClassDefaultValues``, read back through libsumo):
#: vClass -> (mass_kg, width_m, height_m). SUMO's default frontSurfaceArea is width·height·π/4.
VCLASS_DEFAULTS: Mapping[str, tuple[float, float, float]] = MappingProxyType(
    {
        "passenger": (1500.0, 1.8, 1.5),
        "delivery": (5000.0, 2.16, 2.86),
        "truck": (4500.0, 2.4, 2.4),
        "trailer": (13000.0, 2.55, 4.0),
        "bus": (12000.0, 2.5, 3.4),
        "coach": (25000.0, 2.6, 4.0),
    }
)


def default_vehicle_class(emission_class: str) -> str:
    """SUMO vClass a vType of this class usually has: truck (HDV*), bus, coach, delivery (LDV*), passenger."""
    name = emission_class.split("/", 1)[-1]
    if name.startswith(("HDV", "TT_", "RT_", "HGV", "RigidTruck")):
        return "truck"
    if name.startswith("UBus"):
        return "bus"
    if name.startswith("Coach_"):
        return "coach"
    if name.startswith("LDV"):
        return "delivery"
    if name in ("Bus", "Coach"):
        return name.lower()
    return "passenger"


def fuel_kind(emission_class: str) -> str:
    """HBEFA3: ``"diesel"`` for ``_D_`` names and HDV, Bus, Coach; HBEFA4: unless the name says petrol.

    Otherwise ``"petrol"``.
    """
    family, _, name = emission_class.rpartition("/")
    if family.upper() == "HBEFA4":  # HBEFA4 names say petrol (or CNG, LPG) where it is not diesel
        return "petrol" if any(k in name.lower() for k in ("petrol", "cng", "lpg")) else "diesel"
    return "diesel" if "_D_" in name or name in HEAVY_DIESEL_CLASSES else "petrol"


@dataclass(frozen=True)
class FuelModel:
    """SUMO's HBEFA3 or HBEFA4 fuel rate for one emission class, with its clamp at zero and coasting cut.

    ``c0``..``c5`` are in g/h, as in SUMO's HBEFA3 table; ``c6`` (the a term) and ``c7`` (a·v²), also
    in g/h, are zero for HBEFA3 and carry HBEFA4's extra terms (see the module docstring).
    ``fuel_density_g_per_l`` converts to volume: diesel 836 g/l for classes with ``_D_`` in the
    name and for the heavy-duty diesel classes HDV, Bus and
    Coach, petrol 742 g/l otherwise. SUMO's own ``--emissions.volumetric-fuel`` applies 836 only to
    ``_D_`` names, i.e. it converts ``HBEFA3/HDV`` (a diesel truck) with the petrol density; our
    volumetric helpers use the diesel density for HDV, which is physically right, so our litres for
    HDV are 742/836 = 0.888 times SUMO's volumetric output.

    The coasting cut depends on the vehicle: ``mass_kg`` and ``front_surface_area_m2`` must match the
    SUMO vType (defaults: SUMO's vClass defaults, see :data:`VCLASS_DEFAULTS`). ``coasting_cut=False``
    turns the cut off (pure polynomial with clamp).
    """

    emission_class: str
    c0: float
    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float = 0.0
    c7: float = 0.0
    fuel: str = "petrol"
    fuel_density_g_per_l: float = PETROL_DENSITY_G_PER_L
    mass_kg: float = 1500.0
    front_surface_area_m2: float = 1.8 * 1.5 * math.pi / 4.0
    coasting_cut: bool = True

    cost_unit: ClassVar[str] = "g"
    """Unit of this model's totals in the cost protocol of :mod:`platoonopt.consumption`."""

    def __post_init__(self) -> None:
        if not isinstance(self.emission_class, str) or not self.emission_class:
            raise ConfigError("emission_class", "expected a non-empty emission class name like 'HBEFA3/HDV'")
        for name in ("c0", "c1", "c2", "c3", "c4", "c5", "c6", "c7"):
            object.__setattr__(self, name, check_range(name, getattr(self, name), -1e9, 1e9))
        if self.fuel not in ("diesel", "petrol"):
            raise ConfigError("fuel", f"{self.fuel!r} is not one of 'diesel', 'petrol'")
        for name, lo, hi in (
            ("fuel_density_g_per_l", 500.0, 1200.0),
            ("mass_kg", 1.0, 1e6),
            ("front_surface_area_m2", 0.01, 100.0),
        ):
            object.__setattr__(self, name, check_range(name, getattr(self, name), lo, hi))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_sumo(
        cls,
        emission_class: str,
        *,
        vehicle_class: str | None = None,
        mass_kg: float | None = None,
        front_surface_area_m2: float | None = None,
    ) -> FuelModel:
        """The model of one SUMO class: ``"HBEFA3/HDV_D_EU6"``, ``"HBEFA4/TT_AT_gt34-40t_Euro-VI_A-C"``.

        Coefficients come from ``models/hbefa3_fuel.csv`` and ``models/hbefa4_fuel.csv``; a class
        not in them is fitted from SUMO's ``emissionsMap`` on the spot. The coasting-cut vehicle
        parameters default to SUMO's defaults for ``vehicle_class`` (itself defaulting to
        :func:`default_vehicle_class`).
        """
        name = canonical_class(emission_class)
        table = _shipped_table()
        model = table[name] if name in table else _fitted(name)
        vclass = vehicle_class if vehicle_class is not None else default_vehicle_class(name)
        if vclass not in VCLASS_DEFAULTS:
            raise ConfigError("vehicle_class", f"{vclass!r} is not one of {', '.join(VCLASS_DEFAULTS)}")
        mass, width, height = VCLASS_DEFAULTS[vclass]
        area = width * height * math.pi / 4.0 if front_surface_area_m2 is None else front_surface_area_m2
        return replace(model, mass_kg=mass if mass_kg is None else mass_kg, front_surface_area_m2=area)

    @property
    def coefficients_g_h(self) -> tuple[float, float, float, float, float, float]:
        """``(c0, c1, c2, c3, c4, c5)`` in g/h."""
        return (self.c0, self.c1, self.c2, self.c3, self.c4, self.c5)

    # ------------------------------------------------------------------ rates
    def rate_mg_s_raw(self, v_mps: ArrayLike, a_mps2: ArrayLike) -> np.ndarray:
        """The polynomial / 3.6 in mg/s, without clamp or coasting cut (``HelpersHBEFA3::compute``,
        and ``HelpersHBEFA4::compute`` through ``c6``, ``c7``).

        This is the paper's eq. ``Eq.fuel_rate``; the paper calls its unit mL/s, but SUMO's
        coefficients are g/h, so the polynomial is g/h and /3.6 gives mg/s.
        """
        return self._raw(checked_speeds_mps(v_mps), finite_values("a_mps2", a_mps2))

    def _raw(self, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        return (
            self.c0
            + self.c1 * v * a
            + self.c2 * v * a * a
            + self.c3 * v
            + self.c4 * v * v
            + self.c5 * v * v * v
            + self.c6 * a
            + self.c7 * a * v * v
        ) / 3.6

    def coasting_decel_mps2(self, v_mps: ArrayLike, slope_deg: float = 0.0) -> np.ndarray:
        """SUMO's coasting threshold (<= 0, m/s²): below it the vehicle burns no fuel.

        ``PollutantsInterface::Helper::getCoastingDecel`` (``src/utils/emissions/PollutantsInterface.cpp``),
        a linear fit SUMO made to PHEMlight's coasting deceleration:
        ``incl = −9.05337017·A/m − 0.00017774``;
        ``d(v) = min(0, incl·v + 1.066e−5·m − 0.38347107 − 20·incl − g·sin(slope))`` for
        v >= 10/3.6 m/s, and ``d(v) = v/(10/3.6) · d(10/3.6)`` below (m = mass, A = front surface area).
        Measured with ``emissionsMap`` (acceleration step 1e-6) for every shipped class at its default
        vehicle and v = 0.5..35 m/s: SUMO's threshold lies within 1e-6 m/s² of this one everywhere
        (the resolution of the measurement); see ``models/README.md``. Slope defaults to 0 (flat road).
        """
        return self._coasting_decel(checked_speeds_mps(v_mps), slope_deg)

    def _coasting_decel(self, v: np.ndarray, slope_deg: float = 0.0) -> np.ndarray:
        incl = -9.05337017 * self.front_surface_area_m2 / self.mass_kg - 0.00017774
        grad = GRAVITY_MPS2 * math.sin(math.radians(slope_deg))
        offset = 1.066e-5 * self.mass_kg - 0.38347107 - 20.0 * incl - grad
        at_min = min(0.0, incl * SPEED_DCEL_MIN_MPS + offset)
        high = np.minimum(0.0, incl * v + offset)
        return np.where(v < SPEED_DCEL_MIN_MPS, v / SPEED_DCEL_MIN_MPS * at_min, high)[()]

    def rate_mg_s(self, v_mps: ArrayLike, a_mps2: ArrayLike) -> np.ndarray:
        """Fuel rate in mg/s as SUMO reports it (``vehicle.getFuelConsumption``), numpy-vectorized.

        ``max(polynomial/3.6, 0)``, and 0 where ``v > 0.5`` and ``a < coasting_decel_mps2(v)``.
        Evaluate at the speed after a step and that step's acceleration (what SUMO does).
        """
        return self._rate(checked_speeds_mps(v_mps), finite_values("a_mps2", a_mps2))

    def _rate(self, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """:meth:`rate_mg_s` of validated float arrays."""
        rate = np.maximum(self._raw(v, a), 0.0)
        if self.coasting_cut:
            coasting = (v > ZERO_SPEED_ACCURACY_MPS) & (a < self._coasting_decel(v))
            rate = np.where(coasting, 0.0, rate)[()]
        return rate

    # ------------------------------------------------------------------ integrals
    def profile_fuel_g(self, speeds_mps: ArrayLike, dt_s: float) -> float:
        """Fuel in g of a speed time series sampled every ``dt_s`` (one sample per SUMO step).

        As in SUMO, the acceleration of step k is ``(v_k − v_{k−1}) / dt`` and the rate is evaluated at
        ``(v_k, a_k)`` for the whole step. The first sample has no predecessor and uses a = 0 (a vehicle
        arriving at steady speed); each sample contributes ``rate·dt``.
        """
        dt = check_range("dt_s", dt_s, 0.0, None, lo_open=True)
        v = checked_speeds_mps(speeds_mps)
        if v.ndim != 1 or v.size == 0:
            raise ConfigError("speeds_mps", "expected a non-empty one-dimensional series of speeds")
        a = np.diff(v, prepend=v[0]) / dt
        return float(np.sum(self.rate_mg_s(v, a)) * dt / 1000.0)

    def fuel_per_m_g(self, v_mps: ArrayLike) -> np.ndarray:
        """Fuel per metre (g/m) at constant speed ``v_mps`` > 0: full rate at a = 0, divided by v."""
        v = checked_speeds_mps(v_mps)
        if np.any(v <= 0.0):
            raise ConfigError("v_mps", "constant-speed fuel per metre needs a speed in (0, inf) m/s")
        return self.rate_mg_s(v, 0.0) / v / 1000.0

    def theta_g_per_m(self, v0_mps: float) -> float:
        """θ of the paper's ΔF2 = −η·θ·D2: full fuel rate at V0 (a = 0) divided by V0, in g/m."""
        v0 = check_range("v0_mps", v0_mps, 0.0, None, lo_open=True)
        return float(self.fuel_per_m_g(v0))

    # ------------------------------------------------------------------ cost protocol
    def cost_rate_milli_s(self, v_mps: ArrayLike, a_mps2: ArrayLike) -> np.ndarray:
        """:meth:`rate_mg_s` under the name of :class:`platoonopt.consumption.CostModel` (mg/s)."""
        return self.rate_mg_s(v_mps, a_mps2)

    def cost_per_m(self, v_mps: ArrayLike) -> np.ndarray:
        """:meth:`fuel_per_m_g` under the cost protocol's name (g/m)."""
        return self.fuel_per_m_g(v_mps)

    def profile_cost(self, speeds_mps: ArrayLike, dt_s: float) -> float:
        """:meth:`profile_fuel_g` under the cost protocol's name (g)."""
        return self.profile_fuel_g(speeds_mps, dt_s)

    def platoon_saving_per_m(self, v0_mps: float, eta: float, first_follower: bool = True) -> float:
        """η·θ (g/m): the fuel a trailing member saves per platooned metre (the paper's ΔF2 = −η·θ·D2),
        the same in every platoon position."""
        return eta * self.theta_g_per_m(v0_mps)

    def join_cost(self, v0_mps: float) -> float:
        """0 g: the paper's model charges a platoon join nothing beyond its maneuver and ΔF2."""
        return 0.0

    # ------------------------------------------------------------------ volume
    def mg_to_ml(self, fuel_mg: ArrayLike) -> np.ndarray:
        """Fuel mass (mg) to volume (ml) with this model's density (mg / (g/l) = ml)."""
        return np.asarray(fuel_mg, dtype=float) / self.fuel_density_g_per_l

    def g_to_l(self, fuel_g: ArrayLike) -> np.ndarray:
        """Fuel mass (g) to volume (l) with this model's density."""
        return np.asarray(fuel_g, dtype=float) / self.fuel_density_g_per_l


# ---------------------------------------------------------------------- helpers
def finite_values(field: str, values: ArrayLike) -> np.ndarray:
    """``values`` as a float array, all finite; else :class:`ConfigError` naming ``field``."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(field, "expected numbers") from None
    if not np.isfinite(arr).all():
        raise ConfigError(field, "values must be finite")
    return arr


def checked_speeds_mps(values: ArrayLike) -> np.ndarray:
    """Speeds (m/s) as a float array, finite and non-negative; else :class:`ConfigError`."""
    arr = finite_values("v_mps", values)
    if (arr < 0.0).any():
        raise ConfigError("v_mps", "speeds must lie in [0, inf) m/s")
    return arr


def canonical_class(emission_class: str) -> str:
    """``"HBEFA3/<name>"`` or ``"HBEFA4/<name>"`` with SUMO's spelling, matched case-insensitively.

    An HBEFA3 name not in :data:`HBEFA3_CLASSES` is returned as given (``emissionsMap`` decides); an
    HBEFA4 name must be in :func:`hbefa4_classes`. Anything else is a :class:`ConfigError`.
    """
    if isinstance(emission_class, str) and "/" in emission_class:
        family, name = emission_class.split("/", 1)
        if family.upper() in ("HBEFA3", "HBEFA4"):
            known = HBEFA3_CLASSES if family.upper() == "HBEFA3" else hbefa4_classes()
            for cand in known:
                if cand.lower() == name.lower():
                    return f"{family.upper()}/{cand}"
            if family.upper() == "HBEFA3":
                return f"HBEFA3/{name}"  # not in our list: emissionsMap decides
    raise ConfigError("emission_class", f"{emission_class!r} is not a known class; {known_classes_hint()}")


def is_known_class(emission_class: object) -> bool:
    """Whether ``emission_class`` is one of SUMO's HBEFA3 or HBEFA4 classes (case-insensitive)."""
    try:
        name = canonical_class(emission_class)  # type: ignore[arg-type]
    except ConfigError:
        return False
    return name.startswith("HBEFA4/") or name.split("/", 1)[1] in HBEFA3_CLASSES


def known_classes_hint() -> str:
    """One line naming the known classes: every HBEFA3 class, where to find the HBEFA4 ones."""
    return (
        "known HBEFA3 classes: "
        + ", ".join(HBEFA3_CLASSES)
        + f"; HBEFA4 classes such as 'HBEFA4/{HBEFA4_EXAMPLE}' are listed in models/{HBEFA4_CLASS_FILE}"
    )


@cache
def hbefa4_classes() -> tuple[str, ...]:
    """SUMO 1.28's HBEFA4 class names (after ``HBEFA4/``), from ``models/hbefa4_classes.txt``."""
    text = (models_dir() / HBEFA4_CLASS_FILE).read_text()
    return tuple(line.strip() for line in text.splitlines() if line.strip() and not line.startswith("#"))


@cache
def _fitted(name: str) -> FuelModel:
    from platoonopt.sumo.emission_fit import fit_from_emissions_map

    return fit_from_emissions_map(name)


@cache
def _shipped_table() -> Mapping[str, FuelModel]:
    tables = (read_table(models_dir() / f) for f in (TABLE_FILE, HBEFA4_TABLE_FILE))
    return MappingProxyType({k: v for table in tables for k, v in table.items()})


def read_table(path: Path) -> dict[str, FuelModel]:
    """Read a coefficient table (``emission_class,c0_g_h,...,c5_g_h[,c6_g_h,c7_g_h]``) by class."""
    out: dict[str, FuelModel] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(line for line in fh if not line.startswith("#")):
            name = row["emission_class"]
            n = 8 if "c7_g_h" in row else 6
            out[name] = model_from_coefficients(name, [float(row[f"c{k}_g_h"]) for k in range(n)])
    return out


def write_table(models: list[FuelModel], path: Path) -> None:
    """Write models as a coefficient table (full ``repr`` precision), atomically.

    ``c6_g_h`` and ``c7_g_h`` are written only when some model has those terms (HBEFA4 classes).
    """
    family = "HBEFA4" if any(m.emission_class.startswith("HBEFA4/") for m in models) else "HBEFA3"
    n = 8 if family == "HBEFA4" or any(m.c6 or m.c7 for m in models) else 6
    with atomic_writer(path) as tmp, open(tmp, "w", newline="") as fh:
        fh.write(f"# {family} fuel coefficients (g/h) fitted to SUMO emissionsMap output; see README.md\n")
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(["emission_class", *(f"c{k}_g_h" for k in range(n)), "fuel"])
        for m in models:
            coefs = (*m.coefficients_g_h, m.c6, m.c7)[:n]
            writer.writerow([m.emission_class, *(repr(c) for c in coefs), m.fuel])


def model_from_coefficients(name: str, coefs: list[float] | np.ndarray) -> FuelModel:
    """A model of class ``name`` from its coefficients in g/h (``c0..c5``, or ``c0..c7``)."""
    kind = fuel_kind(name)
    density = DIESEL_DENSITY_G_PER_L if kind == "diesel" else PETROL_DENSITY_G_PER_L
    c = [float(x) for x in coefs]
    return FuelModel(name, *c, fuel=kind, fuel_density_g_per_l=density)
