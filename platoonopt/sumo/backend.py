"""The one place that talks to SUMO's Python bindings: libsumo by default, TraCI for ``sumo-gui``.

A :class:`SumoConnection` is the handle everything else in :mod:`platoonopt.sumo` is given (nothing
uses the global ``traci``/``libsumo`` modules directly). It exposes the domains (``vehicle``,
``simulation``, ``inductionloop``, ``edge``, ``lane``) and, for the calls made once per vehicle per
step, *fast getters*: with libsumo these are the compiled ``_libsumo`` functions themselves, which
skip one Python frame per call (a large share of a getter's cost; measured in
``docs/design/libsumo-backend.md``) and are meant to be used with ``map`` over an id tuple.

libsumo runs SUMO inside this process, so only one simulation may be open at a time; opening a
second one is a :class:`~platoonopt.errors.SimulationError`. TraCI (used only when a GUI is
requested) starts ``sumo-gui`` as a child process. Errors of either binding
(``FatalTraCIError``, ``TraCIException``) are turned into ``SimulationError`` by
:meth:`SumoConnection.errors_as_simulation_error`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from platoonopt.errors import SimulationError
from platoonopt.sumo.binaries import sumo_binary, sumo_home


class SumoConnection:
    """An open SUMO simulation (libsumo in-process, or TraCI to ``sumo-gui``)."""

    def __init__(
        self, module: ModuleType, *, gui: bool, error_types: tuple[type[BaseException], ...]
    ) -> None:
        self.module = module
        self.gui = gui  # True for a TraCI connection (with or without a GUI)
        self.error_types = error_types
        self.vehicle = module.vehicle
        self.simulation = module.simulation
        self.inductionloop = module.inductionloop
        self.edge = module.edge
        self.lane = module.lane
        self.vehicletype = module.vehicletype
        self._open = True
        raw = getattr(module, "_libsumo", None) if not gui else None

        def fast(name: str) -> Callable[..., Any]:
            if raw is not None and hasattr(raw, f"vehicle_{name}"):
                return getattr(raw, f"vehicle_{name}")
            return getattr(module.vehicle, name)

        #: per-vehicle getters for use with ``map`` (compiled functions under libsumo)
        self.fuel_mg_s: Callable[[str], float] = fast("getFuelConsumption")
        self.electricity_wh_s: Callable[[str], float] = fast("getElectricityConsumption")
        self.speed_mps: Callable[[str], float] = fast("getSpeed")
        self.accel_mps2: Callable[[str], float] = fast("getAcceleration")
        self.lane_position_m: Callable[[str], float] = fast("getLanePosition")
        self.road_id: Callable[[str], str] = fast("getRoadID")
        self.distance_m: Callable[[str], float] = fast("getDistance")
        self.route_index: Callable[[str], int] = fast("getRouteIndex")
        #: ``(leader id, gap m)`` within a distance; ``("", -1)`` (or ``None`` over TraCI) when none
        self.leader: Callable[[str, float], Any] = fast("getLeader")
        self.loop_vehicle_data: Callable[[str], tuple[tuple, ...]] = (
            raw.inductionloop_getVehicleData if raw is not None else module.inductionloop.getVehicleData
        )
        #: vehicles ``loop_vehicle_data`` would list (SUMO counts the same set), at a quarter of its cost
        self.loop_vehicle_number: Callable[[str], int] = (
            raw.inductionloop_getLastStepVehicleNumber
            if raw is not None
            else module.inductionloop.getLastStepVehicleNumber
        )
        # libsumo's simulationStep also runs TraCI step listeners, which this package never registers
        self._step: Callable[[], Any] = (
            (lambda: raw.simulation_step(0.0)) if raw is not None else module.simulationStep
        )

    @property
    def is_open(self) -> bool:
        return self._open

    def step(self) -> None:
        """Advance one SUMO step."""
        self._step()

    def close(self) -> None:
        """End the simulation; safe to call twice and after a failed step."""
        if not self._open:
            return
        self._open = False
        with contextlib.suppress(*self.error_types, RuntimeError, OSError):
            self.module.close()

    @contextlib.contextmanager
    def errors_as_simulation_error(self, what: str) -> Iterator[None]:
        """Re-raise SUMO's binding errors as :class:`SimulationError` naming ``what`` was being done."""
        try:
            yield
        except self.error_types as exc:
            raise SimulationError(f"SUMO failed while {what}: {exc}") from exc


def _libsumo() -> tuple[ModuleType, tuple[type[BaseException], ...]]:
    sumo_home()  # sets SUMO_HOME (libsumo reads it for XML validation)
    import libsumo

    return libsumo, (libsumo.FatalTraCIError, libsumo.TraCIException)


def _traci() -> tuple[ModuleType, tuple[type[BaseException], ...]]:
    sumo_home()
    import traci
    import traci.exceptions

    return traci, (traci.exceptions.FatalTraCIError, traci.exceptions.TraCIException)


def open_sumo(
    config_file: Path, extra_args: Sequence[str] = (), *, gui: bool = False, traci: bool | None = None
) -> SumoConnection:
    """Start SUMO on ``config_file`` (a ``.sumocfg``) with ``extra_args`` appended to its options.

    ``gui=True`` runs ``sumo-gui`` through TraCI (slow; for watching a run). ``traci=True`` without a
    GUI runs the command-line ``sumo`` through TraCI (for checking that both bindings agree).
    Failure to start, including a bad configuration, raises :class:`SimulationError` with SUMO's
    message.
    """
    use_traci = gui if traci is None else (traci or gui)
    module, errors = _traci() if use_traci else _libsumo()
    if not use_traci and module.simulation.isLoaded():
        raise SimulationError("a libsumo simulation is already running in this process (only one at a time)")
    binary = sumo_binary("sumo-gui" if gui else "sumo")
    cmd = [str(binary), "-c", str(config_file), *map(str, extra_args)]
    if gui:
        cmd += ["--start", "--quit-on-end"]
    try:
        module.start(cmd)
    except errors as exc:
        with contextlib.suppress(*errors, RuntimeError, OSError):
            module.close()
        raise SimulationError(f"SUMO could not start {config_file}: {exc}") from exc
    return SumoConnection(module, gui=use_traci, error_types=errors)
