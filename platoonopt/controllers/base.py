"""The controller protocol: plain observations in, plain commands out.

Controllers never touch SUMO. The executor (``platoonopt.sumo``) turns simulation state into an
:class:`Observation` every control period, calls :meth:`Controller.decide`, and applies the returned
commands itself. Any object with ``reset`` and ``decide`` is a controller, so the heuristic and the
optimizer are interchangeable and testable on synthetic inputs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Protocol, runtime_checkable

from platoonopt.errors import ConfigError

if TYPE_CHECKING:
    from platoonopt.consumption import CostModel

Branch = Literal["main", "ramp"]


@dataclass(frozen=True)
class JunctionInfo:
    """What a controller knows about one coordinated junction.

    ``downstream_m`` maps each edge id after the merge to its distance (m) from the junction, measured
    at the edge's start along the mainline, so a controller can tell how far two routes run together.
    ``threshold_s_by_size`` are the thresholds by platoon position of the size-aware rule (entry k-1
    for the k-th trailing member; empty: ``threshold_s`` at every position).
    """

    junction_id: str
    d1_m: float
    d2_m: float
    threshold_s: float
    downstream_m: Mapping[str, float] = field(default_factory=dict)
    threshold_s_by_size: tuple[float, ...] = ()


@dataclass(frozen=True)
class ControlContext:
    """Fixed facts of one run, given to :meth:`Controller.reset` before the first step.

    ``fuel_model`` is the :class:`~platoonopt.consumption.CostModel` the run's trucks are priced with:
    the HBEFA fuel model (g), or the electric truck's battery energy (Wh) with ``powertrain="electric"``.
    """

    junctions: tuple[JunctionInfo, ...]
    v0_mps: float
    v_cap_mps: float
    accel_mps2: float
    decel_mps2: float
    eta: float
    step_length_s: float
    control_period_s: float
    fuel_model: CostModel | None = None
    seed: int = 0
    v_min_mps: float = 0.0
    r1_m: float = 150.0
    r2_m: float = 20.0
    platoon_gap_s: float = 2.5
    max_platoon_size: int = 10
    #: Fuel-equivalent grams per second of travel time (``RunParams.value_of_time_g_per_s``).
    value_of_time_g_per_s: float = 0.0

    def junction(self, junction_id: str) -> JunctionInfo:
        for info in self.junctions:
            if info.junction_id == junction_id:
                return info
        known = ", ".join(j.junction_id for j in self.junctions)
        raise KeyError(f"unknown junction {junction_id!r}; known: {known}")


@dataclass(frozen=True)
class DetectionEvent:
    """A controlled vehicle (CAV) passed the loop detector ``d1_m`` upstream of a junction."""

    vehicle_id: str
    junction_id: str
    branch: Branch
    time_s: float
    speed_mps: float
    dist_to_junction_m: float
    route_edges: tuple[str, ...] = ()


@dataclass(frozen=True)
class VehicleState:
    """Measured state of one controlled vehicle at the observation time.

    ``junction_id`` and ``dist_to_junction_m`` are set while the vehicle is inside a coordination zone
    (between a detector and its junction); ``cruise_junction_id`` and ``dist_past_junction_m`` while it
    is inside a cruising zone (within D2 after a junction); otherwise they are ``None``.
    ``leader_id``/``leader_gap_m`` are SUMO's vehicle directly ahead on the same lane (bumper to
    bumper gap), ``platoon_leader_id`` the platoon the executor has it in, ``predecessor_id`` the member
    right ahead of it in that platoon, and ``platooned`` whether it is a trailing member within r2 of
    its predecessor right now.
    """

    vehicle_id: str
    speed_mps: float
    accel_mps2: float
    edge_id: str
    junction_id: str | None = None
    dist_to_junction_m: float | None = None
    cruise_junction_id: str | None = None
    dist_past_junction_m: float | None = None
    leader_id: str | None = None
    leader_gap_m: float | None = None
    platoon_leader_id: str | None = None
    platooned: bool = False
    predecessor_id: str | None = None


@dataclass(frozen=True)
class JunctionPassage:
    """A controlled vehicle crossed a junction (the end of its approach) at ``time_s``."""

    vehicle_id: str
    junction_id: str
    branch: Branch
    time_s: float


@dataclass(frozen=True)
class Observation:
    """Everything a controller sees at one control instant.

    ``detections`` and ``passages`` hold only what happened since the previous observation;
    ``vehicles`` holds every controlled vehicle currently in the network; ``exited`` the ids that
    left the network since the previous observation.
    """

    time_s: float
    detections: tuple[DetectionEvent, ...] = ()
    passages: tuple[JunctionPassage, ...] = ()
    vehicles: Mapping[str, VehicleState] = field(default_factory=dict)
    exited: tuple[str, ...] = ()


# --- commands ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class SetSpeed:
    """Hold ``speed_mps`` (the executor never applies more than the cap V̂f)."""

    vehicle_id: str
    speed_mps: float


@dataclass(frozen=True)
class ReleaseSpeed:
    """Hand the vehicle's speed back to SUMO's car-following model."""

    vehicle_id: str


@dataclass(frozen=True)
class JoinPlatoon:
    """``vehicle_id`` is to platoon behind ``leader_id`` after ``junction_id``.

    The executor switches it to the CACC follower type once within r1 of its predecessor, counts it
    as platooned while within r2, and releases it when the platoon splits. By default a vehicle that
    is already in a platoon leaves it first (both its links break); with ``with_followers`` only the
    link in front of it changes: the members behind it come along, in their order and roles.
    """

    vehicle_id: str
    leader_id: str
    junction_id: str
    with_followers: bool = False


@dataclass(frozen=True)
class LeavePlatoon:
    """Dissolve ``vehicle_id``'s platoon membership (it drives alone again).

    With ``with_followers`` only the link in front of it breaks: the members behind it stay behind it,
    as a platoon it leads.
    """

    vehicle_id: str
    with_followers: bool = False


Command = SetSpeed | ReleaseSpeed | JoinPlatoon | LeavePlatoon


@runtime_checkable
class Controller(Protocol):
    """One verb: given what is observed now, say what to do."""

    name: str

    def reset(self, context: ControlContext) -> None:
        """Forget all state and prepare for a new run described by ``context``."""

    def decide(self, observation: Observation) -> Sequence[Command]:
        """Return the commands to apply now (possibly none)."""


class NoControl:
    """The uncoordinated baseline: every vehicle drives as SUMO's car-following model says.

    ``coordinates = False`` tells the executor that a run under it is the uncoordinated run itself,
    so a baseline twin need not be simulated again (see :func:`is_coordinating`).
    """

    name = "none"
    coordinates = False

    def reset(self, context: ControlContext) -> None:
        return None

    def decide(self, observation: Observation) -> Sequence[Command]:
        return ()


def is_coordinating(controller: object) -> bool:
    """Whether ``controller`` may change how vehicles drive (its ``coordinates`` flag, default True).

    A controller that declares ``coordinates = False`` promises to return no commands, so its run
    equals the uncoordinated run of the same files and seed.
    """
    return bool(getattr(controller, "coordinates", True))


# --- registry ---------------------------------------------------------------------------------

ControllerFactory = Callable[..., Controller]
_REGISTRY: dict[str, ControllerFactory] = {}


def register_controller(name: str, factory: ControllerFactory) -> None:
    """Make ``factory`` available as ``make_controller(name, ...)``; names are unique."""
    if name in _REGISTRY and _REGISTRY[name] is not factory:
        raise ValueError(f"controller {name!r} is already registered")
    _REGISTRY[name] = factory


def controller_names() -> tuple[str, ...]:
    """The registered controller names, sorted (the built-in ones included, without importing them)."""
    return tuple(sorted(set(_REGISTRY) | set(_BUILTIN_MODULES)))


def is_registered(name: str) -> bool:
    """Whether a controller is registered as ``name``."""
    return name in _REGISTRY or name in _BUILTIN_MODULES


def controller_factory(name: str) -> ControllerFactory:
    """The factory registered as ``name``; an unknown name is a :class:`ConfigError` listing the known."""
    if name not in _REGISTRY and name in _BUILTIN_MODULES:
        _load_builtin_controller(name)
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(
            "controller", f"unknown controller {name!r}; known: {', '.join(controller_names())}"
        ) from None


def make_controller(name: str, **params: object) -> Controller:
    """Instantiate the controller registered as ``name``; unknown names list the known ones."""
    return controller_factory(name)(**params)


def check_controller_params(name: str, params: Mapping[str, object], field: str = "controller") -> None:
    """Build ``name`` once with ``params``: an unknown keyword is a :class:`ConfigError` naming
    ``field``, as is any value the controller's own checks reject."""
    try:
        make_controller(name, **params)
    except TypeError as exc:
        raise ConfigError(field, f"{name}: bad controller parameters: {exc}") from None


#: built-in controller name -> the module under ``platoonopt.controllers`` that registers it. A module
#: is imported only when its controller is asked for, so a run under ``none`` or ``threshold`` never
#: loads the MPC's solvers (OSQP, SciPy, CasADi, cvxpy).
_BUILTIN_MODULES: dict[str, str] = {
    "threshold": "threshold",
    "threshold-size": "threshold_size",
    "mpc": "mpc",
    "mpc-network": "mpc_network",
}


def _load_builtin_controller(name: str) -> None:
    import importlib

    importlib.import_module(f"platoonopt.controllers.{_BUILTIN_MODULES[name]}")


register_controller(NoControl.name, NoControl)
