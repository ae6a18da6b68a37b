"""The executor: build a scenario, run it in closed loop under a controller, return a RunResult.

:func:`run` is the one entry point every controller, the CLI and the sweeps use. It builds the
scenario's SUMO files (into a temporary folder unless ``work_dir`` is given), starts libsumo on the
built ``.sumocfg`` with ``--seed`` -- the same files plain ``sumo -c`` runs -- and drives the loop of
:mod:`platoonopt.sumo.loop`. To the configuration it adds only things that do not change the
traffic: induction loops on the zone boundaries (:mod:`platoonopt.sumo.boundaries`), SUMO's tripinfo
output (distance and travel time per vehicle) and its warning log (emergency braking), all written
next to the run, never into the build folder. With ``baseline=True`` the uncoordinated twin
(:class:`~platoonopt.controllers.base.NoControl`, same files, same seed) runs too, in sequence --
unless the controller declares that it does not coordinate (``coordinates = False``), when its own
run is the twin -- and the result carries ΔF1/ΔF2 per junction and overall::

    ΔF1 = F_D1(controller) − F_D1(uncoordinated),  ΔF2 = F_D2(controller) − F_D2(uncoordinated)

with F_D1 / F_D2 the effective fuel (η applied, see :mod:`platoonopt.sumo.ledger`) of all vehicles
in the coordination / cruising zones: per junction its own zones, overall the per-vehicle zone split.
The simulation is always closed, also on errors; SUMO's errors surface as ``SimulationError``.
"""

from __future__ import annotations

import contextlib
import inspect
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from platoonopt.controllers.base import (
    ControlContext,
    Controller,
    JunctionInfo,
    NoControl,
    controller_factory,
    is_coordinating,
    make_controller,
)
from platoonopt.errors import ConfigError, SimulationError
from platoonopt.files import atomic_write_text, temporary_folder
from platoonopt.params import RunParams
from platoonopt.progress import Progress
from platoonopt.results import RunResult
from platoonopt.scenario.built import BuiltScenario
from platoonopt.scenario.drafting import cost_model
from platoonopt.sumo import metrics
from platoonopt.sumo.backend import open_sumo
from platoonopt.sumo.boundaries import write_loops
from platoonopt.sumo.gui import GuiOptions, GuiView, gui_arguments, settings_xml
from platoonopt.sumo.loop import ClosedLoop

if TYPE_CHECKING:
    from platoonopt.scenario.spec import Scenario

ProgressFn = Callable[[float, float], None]


def run(
    scenario: str | Path | Scenario,
    controller: str | Controller | None = None,
    *,
    seed: int = 0,
    overrides: Mapping[str, object] | None = None,
    controller_params: Mapping[str, object] | None = None,
    baseline: bool = False,
    progress: bool | ProgressFn = False,
    gui: bool | GuiOptions = False,
    work_dir: str | Path | None = None,
) -> RunResult:
    """Run ``scenario`` under ``controller`` and return its :class:`RunResult`.

    Args:
        scenario: a shipped name (``"single-junction"``, ``"i210"``), a scenario ``.toml`` path, or a
            loaded :class:`~platoonopt.scenario.Scenario`.
        controller: a registered controller name (see ``controller_names()``) or an object with
            ``reset``/``decide``; ``None`` drives without coordination (:class:`NoControl`).
        seed: demand and SUMO seed.
        overrides: parameter overrides (``--set`` keys and values, validated).
        controller_params: keyword arguments for the controller factory (names only).
        baseline: also run the uncoordinated twin and fill in ΔF1/ΔF2.
        progress: ``True`` for a progress line on stderr, or a callable ``(sim_time_s, end_s)``.
        gui: watch the controlled run in ``sumo-gui`` (TraCI; slow); a :class:`GuiOptions` centres
            the view on a junction and can save a screenshot.
        work_dir: keep the built files and SUMO's outputs there instead of a temporary folder.
    """
    from platoonopt.scenario.spec import Scenario, build_scenario, load_scenario

    if isinstance(scenario, Scenario):
        scen = scenario.with_overrides(dict(overrides)) if overrides else scenario
    else:
        scen = load_scenario(scenario, dict(overrides) if overrides else None)
    ctrl = resolve_controller(
        NoControl() if controller is None else controller, controller_params, scen.params
    )
    with temporary_folder(work_dir, prefix="platoonopt-run-") as folder:
        built = build_scenario(scen, folder / "build", seed=seed)
        return execute(
            built,
            scen.params,
            ctrl,
            seed=seed,
            baseline=baseline,
            progress=progress,
            gui=gui,
            output_dir=folder / "sumo-output",
            scenario_name=scen.name,
        )


def resolve_controller(
    controller: str | Controller,
    params: Mapping[str, object] | None = None,
    run_params: RunParams | None = None,
) -> Controller:
    """A controller instance from a registered name (with factory keyword ``params``) or an instance.

    Run parameters that are also keyword arguments of the factory (``platoon_gap_s``,
    ``max_platoon_size``) are passed from ``run_params`` unless ``params`` sets them.
    """
    if isinstance(controller, str):
        kwargs = dict(params or {})
        if run_params is not None:
            accepted = _factory_keywords(controller)
            for key in _SHARED_KEYWORDS:
                if key in accepted and key not in kwargs:
                    kwargs[key] = getattr(run_params, key)
        return make_controller(controller, **kwargs)
    if params:
        raise ConfigError("controller_params", "only apply to a controller given by name")
    if not (hasattr(controller, "reset") and hasattr(controller, "decide")):
        raise ConfigError(
            "controller", f"expected a controller name or an object with reset/decide, got {controller!r}"
        )
    return controller


def execute(
    built: BuiltScenario,
    params: RunParams,
    controller: Controller,
    *,
    seed: int = 0,
    baseline: bool = False,
    progress: bool | ProgressFn = False,
    gui: bool | GuiOptions = False,
    output_dir: str | Path | None = None,
    scenario_name: str | None = None,
) -> RunResult:
    """Run already built SUMO files under ``controller`` (``run`` without the build step)."""
    with temporary_folder(output_dir, prefix="platoonopt-run-") as out:
        main = simulate(
            built, params, controller, seed=seed, progress=progress, gui=gui, output_dir=out / "run"
        )
        if baseline:
            if not is_coordinating(controller):
                twin = main
            else:
                twin = simulate(
                    built, params, NoControl(), seed=seed, progress=progress, output_dir=out / "baseline"
                )
            main = with_baseline(main, twin)
    return RunResult(
        scenario=scenario_name or built.name,
        controller=str(getattr(controller, "name", type(controller).__name__)),
        seed=int(seed),
        params={**params.as_dict(), "seed": int(seed)},
        summary={**dict(main.summary), **controller_stats(controller)},
        vehicles=main.vehicles,
        events=main.events,
        junctions=main.junctions,
        platoons=main.platoons,
    )


def controller_stats(controller: object) -> dict[str, object]:
    """The controller's scalar ``stats()`` (solver counters, latencies), prefixed ``controller_``.

    A controller without ``stats`` gives none. The run's summary carries them, so they travel with
    the result (to a sweep, or into ``run --json``).
    """
    stats = getattr(controller, "stats", None)
    if not callable(stats):
        return {}
    return {
        f"controller_{k}": v
        for k, v in dict(stats()).items()
        if v is None or isinstance(v, bool | int | float | str)
    }


def simulate(
    built: BuiltScenario,
    params: RunParams,
    controller: Controller,
    *,
    seed: int,
    output_dir: Path,
    progress: bool | ProgressFn = False,
    gui: bool | GuiOptions = False,
    traci: bool = False,
) -> RunResult:
    """One SUMO run of ``built`` under ``controller``; SUMO's outputs go to ``output_dir``.

    ``traci=True`` runs the command-line ``sumo`` through TraCI instead of libsumo (same results,
    much slower; for checking the TraCI path that ``gui`` uses).
    """
    label = getattr(controller, "name", "") or "run"
    bar = Progress(built.duration_s, label=f"{label} (simulated s)", unit="s", enabled=progress is True)
    reporter = (lambda t_s, end_s: bar.moveto(t_s)) if progress is True else (progress or None)
    view = GuiOptions() if gui is True else (gui or None)
    wall0 = time.perf_counter()
    try:
        with open_loop(
            built,
            params,
            controller,
            seed=seed,
            output_dir=output_dir,
            progress=reporter,
            gui=view,
            traci=traci,
        ) as loop:
            if view is not None:
                loop.view = GuiView(loop.conn.module, built, view)
            loop.run(built.duration_s)
    finally:
        bar.close()
    return loop_result(loop, built, params, controller, seed, output_dir, time.perf_counter() - wall0)


@contextlib.contextmanager
def open_loop(
    built: BuiltScenario,
    params: RunParams,
    controller: Controller,
    *,
    seed: int,
    output_dir: Path,
    progress: ProgressFn | None = None,
    gui: GuiOptions | None = None,
    traci: bool = False,
) -> Iterator[ClosedLoop]:
    """SUMO open on ``built`` under ``controller`` (reset), as a :class:`ClosedLoop` not yet stepped.

    The simulation closes when the block ends, also on errors; SUMO's errors inside the block are
    ``SimulationError``. :func:`simulate` runs the loop to its end in the block; a learning
    environment (:mod:`platoonopt.envs`) steps it by control instants. SUMO's outputs go to
    ``output_dir``: read the result with :func:`loop_result` after the block.
    """
    output_dir.mkdir(parents=True, exist_ok=True)
    loops_file = output_dir / "zone-boundaries.add.xml"
    loops = write_loops(built.net_file, built.junctions, loops_file)
    extra = [
        "--additional-files",
        f"{Path(built.additional_file).resolve()},{loops_file.resolve()}",
        "--seed",
        str(int(seed)),
        "--tripinfo-output",
        str(output_dir / _TRIPINFO),
        "--tripinfo-output.write-unfinished",
        "true",
        "--error-log",
        str(output_dir / _MESSAGES),
        "--no-step-log",
        "true",
        "--duration-log.disable",
        "true",
    ]
    controller.reset(control_context(built, params, seed))
    if gui is not None:
        settings = output_dir / "gui-settings.xml"
        atomic_write_text(settings, settings_xml())
        extra += gui_arguments(gui, settings)
    conn = open_sumo(built.sumocfg_file, extra, gui=gui is not None, traci=traci)
    try:
        with conn.errors_as_simulation_error(f"running {built.sumocfg_file.name}"):
            step = conn.simulation.getDeltaT()
            if abs(step - params.step_length_s) > 1e-9:
                raise SimulationError(
                    f"{built.sumocfg_file} steps {step:g} s but step_length_s is {params.step_length_s:g}"
                )
            yield ClosedLoop(conn, built, params, controller, loops, progress=progress)
    finally:
        conn.close()


def loop_result(
    loop: ClosedLoop,
    built: BuiltScenario,
    params: RunParams,
    controller: Controller,
    seed: int,
    output_dir: Path,
    wall_time_s: float,
) -> RunResult:
    """The :class:`RunResult` of a finished, closed loop opened by :func:`open_loop` on ``output_dir``."""
    vehicles = metrics.vehicles_frame(loop, metrics.read_tripinfo(output_dir / _TRIPINFO))
    platoons = metrics.platoons_frame(loop)
    incidents = metrics.book_incidents(loop, output_dir / _MESSAGES)
    return RunResult(
        scenario=built.name,
        controller=str(getattr(controller, "name", "")),
        seed=int(seed),
        params=params.as_dict(),
        summary=metrics.summary(loop, vehicles, platoons, incidents, wall_time_s),
        vehicles=vehicles,
        events=loop.events.frame(),
        junctions=metrics.junctions_frame(loop, platoons),
        platoons=platoons,
    )


#: SUMO's outputs of one run, in its output folder
_TRIPINFO = "tripinfo.xml"
_MESSAGES = "sumo-messages.log"


def control_context(built: BuiltScenario, params: RunParams, seed: int) -> ControlContext:
    """What a controller is told before the first step."""
    junctions = tuple(
        JunctionInfo(
            junction_id=j.junction_id,
            d1_m=j.d1_m,
            d2_m=j.d2_m,
            threshold_s=params.threshold_for(j.junction_id),
            downstream_m=dict(j.downstream_m),
            threshold_s_by_size=params.threshold_size_for(j.junction_id),
        )
        for j in built.junctions
    )
    return ControlContext(
        junctions=junctions,
        v0_mps=params.v0_mps,
        v_cap_mps=params.v_cap_mps,
        accel_mps2=params.accel_mps2,
        decel_mps2=params.decel_mps2,
        eta=params.eta,
        step_length_s=params.step_length_s,
        control_period_s=params.control_period_s,
        fuel_model=cost_model(params),
        seed=int(seed),
        v_min_mps=params.v_min_mps,
        r1_m=params.r1_m,
        r2_m=params.r2_m,
        platoon_gap_s=params.platoon_gap_s,
        max_platoon_size=params.max_platoon_size,
        value_of_time_g_per_s=params.value_of_time_g_per_s,
    )


def with_baseline(main: RunResult, twin: RunResult) -> RunResult:
    """``main`` with ΔF1, ΔF2 and Δtotal against ``twin`` in its summary and junction table."""
    s = dict(main.summary)
    b = twin.summary
    s["delta_f1_g"] = s["fuel_d1_g"] - b["fuel_d1_g"]
    s["delta_f2_g"] = s["fuel_d2_g"] - b["fuel_d2_g"]
    s["delta_total_g"] = s["total_fuel_g"] - b["total_fuel_g"]
    for key in ("total_fuel_g", "fuel_d1_g", "fuel_d2_g", "mean_travel_time_s", "wall_time_s"):
        s[f"baseline_{key}"] = b[key]
    junctions = main.junctions.copy()
    base = twin.junctions.set_index("junction_id")
    ids = junctions["junction_id"]
    junctions["delta_f1_g"] = junctions["fuel_d1_g"].to_numpy() - base.loc[ids, "fuel_d1_g"].to_numpy()
    junctions["delta_f2_g"] = junctions["fuel_d2_g"].to_numpy() - base.loc[ids, "fuel_d2_g"].to_numpy()
    return RunResult(
        main.scenario,
        main.controller,
        main.seed,
        main.params,
        s,
        main.vehicles,
        main.events,
        junctions,
        main.platoons,
    )


#: RunParams fields handed to controller factories that take them as keyword arguments.
_SHARED_KEYWORDS = ("platoon_gap_s", "max_platoon_size")


def _factory_keywords(name: str) -> set[str]:
    factory = controller_factory(name)
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return set()
    return {p.name for p in sig.parameters.values() if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)}
