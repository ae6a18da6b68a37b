"""One closed-loop SUMO run driven decision by decision: the core of the learning environments.

An :class:`Episode` builds the scenario for a seed, opens the executor's loop on it
(:func:`platoonopt.sumo.executor.open_loop`, the same files, detectors, ledger and command
application as :func:`platoonopt.run`) and steps it by control instants
(:meth:`~platoonopt.sumo.loop.ClosedLoop.control_points`). At each instant the threshold controller's
:meth:`~platoonopt.controllers.threshold.ThresholdController.decisions` runs; every join decision it
asks for is handed out (:attr:`Episode.request`) and the episode waits until :meth:`Episode.answer`
says whether the CAV follows. Everything else -- the catch-up profile to the scheduled arrival,
closing after the junction, releases -- is the threshold rule's. Answering every request with
``headway_s < r`` reproduces the threshold run at r exactly.

libsumo runs one simulation per process: a second episode opened while one is running is a
:class:`~platoonopt.errors.SimulationError` naming the way out (close the first, or one process per
environment, e.g. ``gymnasium.vector.AsyncVectorEnv``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import shutil
import tempfile
import time
import weakref
from collections.abc import Generator, Iterator
from pathlib import Path

import numpy as np

from platoonopt.controllers.base import Command, Observation
from platoonopt.controllers.threshold import JoinRequest, ThresholdController
from platoonopt.envs.features import N_FEATURES, DetectionMemory, features
from platoonopt.errors import SimulationError
from platoonopt.results import RunResult
from platoonopt.scenario.spec import Scenario, build_scenario
from platoonopt.sumo.executor import control_context, loop_result, open_loop
from platoonopt.sumo.loop import ClosedLoop

#: the episode holding this process's libsumo simulation, if any (weakly: one dropped without
#: ``close`` closes its simulation when collected)
_RUNNING: weakref.WeakSet[Episode] = weakref.WeakSet()


class Episode:
    """One seeded run of ``scenario`` whose join decisions come from outside."""

    def __init__(self, scenario: Scenario, controller: ThresholdController, seed: int) -> None:
        if _RUNNING:
            raise SimulationError(
                "another platoonopt environment in this process is running a SUMO simulation (libsumo "
                "runs one per process): close it first, or run each environment in its own process "
                "(gymnasium.vector.AsyncVectorEnv)"
            )
        self.scenario = scenario
        self.controller = controller
        self.seed = int(seed)
        self.result: RunResult | None = None
        self.request: JoinRequest | None = None
        self.observation: Observation | None = None
        self._folder = Path(tempfile.mkdtemp(prefix="platoonopt-env-"))
        self._stack = contextlib.ExitStack()
        self._points: Iterator[Observation] | None = None
        self._decisions: Generator[JoinRequest, bool, list[Command]] | None = None
        self._wall0 = time.perf_counter()
        self.memory = DetectionMemory()
        _RUNNING.add(self)
        try:
            self.built = build_scenario(scenario, self._folder / "build", seed=self.seed)
            self.loop: ClosedLoop = self._stack.enter_context(
                open_loop(self.built, scenario.params, controller, seed=self.seed, output_dir=self._out)
            )
            self.context = control_context(self.built, scenario.params, self.seed)
            self._points = self.loop.control_points(self.built.duration_s)
            self._advance(None)
        except BaseException:
            self.close()
            raise

    @property
    def _out(self) -> Path:
        return self._folder / "sumo-output"

    @property
    def done(self) -> bool:
        """The run ended (its :attr:`result` is there)."""
        return self.result is not None

    def answer(self, follows: bool) -> JoinRequest | None:
        """Whether the CAV of the current :attr:`request` follows; runs on to the next request
        (returned, ``None`` at the end of the run)."""
        if self.request is None:
            raise RuntimeError("no join decision is pending (the episode has ended)")
        return self._advance(bool(follows))

    def features(self) -> np.ndarray:
        """The coordinator's view of the pending request (:func:`~platoonopt.envs.features.features`;
        zeros when none is pending)."""
        if self.request is None or self.observation is None:
            return np.zeros(N_FEATURES, dtype=np.float32)
        return features(
            self.request, self.observation, self.context, self.memory, self.scenario.params.duration_s
        )

    def fuel_g(self) -> float:
        """Effective fuel (g, η applied) of every vehicle so far."""
        return self.loop.ledger.total_effective_g()

    def energy_wh(self) -> float:
        """Battery energy (Wh) of every vehicle so far (electric powertrain; 0 otherwise)."""
        return self.loop.ledger.total_energy_wh()

    def _advance(self, follows: bool | None) -> JoinRequest | None:
        loop = self.loop
        with loop.conn.errors_as_simulation_error(f"running {self.built.sumocfg_file.name}"):
            while True:
                if self._decisions is not None:
                    wall0 = time.perf_counter()
                    try:
                        self.request = self._decisions.send(follows)  # type: ignore[arg-type]
                        return self.request
                    except StopIteration as stop:
                        commands = stop.value
                    finally:
                        loop.controller_wall_s += time.perf_counter() - wall0
                    assert self.observation is not None
                    loop.apply(self.observation, commands)
                    self._decisions = None
                follows = None
                assert self._points is not None
                self.observation = next(self._points, None)
                if self.observation is None:
                    self._finish()
                    return None
                self.memory.update(self.observation)
                self._decisions = self.controller.decisions(self.observation)

    def _finish(self) -> None:
        self.request = None
        self.loop.finish(self.built.duration_s)
        self._stack.close()  # SUMO closes and writes its outputs
        _release(self)
        result = loop_result(
            self.loop,
            self.built,
            self.scenario.params,
            self.controller,
            self.seed,
            self._out,
            time.perf_counter() - self._wall0,
        )
        params = {**self.scenario.params.as_dict(), "seed": self.seed}
        self.result = dataclasses.replace(result, scenario=self.scenario.name, params=params)
        shutil.rmtree(self._folder, ignore_errors=True)

    def close(self) -> None:
        """End the run where it is (nothing is booked); safe to call twice."""
        self.request = None
        for gen in (self._decisions, self._points):
            if gen is not None:
                with contextlib.suppress(Exception):
                    gen.close()  # type: ignore[attr-defined]
        self._decisions = self._points = None
        self._stack.close()
        _release(self)
        shutil.rmtree(self._folder, ignore_errors=True)

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


def _release(episode: Episode) -> None:
    _RUNNING.discard(episode)
