"""The MPC in closed loop on electric trucks (real libsumo): it plans on the battery energy model."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from platoonopt.consumption import PlatoonEnergy
from platoonopt.controllers.base import ControlContext
from platoonopt.controllers.mpc import MpcController
from platoonopt.sumo.executor import execute
from tests.helpers.scripted import PARAMS
from tests.helpers.sumo_net import Vehicle, merge_scenario

ELECTRIC = dataclasses.replace(PARAMS, powertrain="electric", duration_s=300.0)


class Recording(MpcController):
    """The MPC, keeping the context it was given."""

    def reset(self, context: ControlContext) -> None:
        self.context = context
        super().reset(context)


def _drive(folder: Path, d2_m: float) -> tuple[Recording, object]:
    params = dataclasses.replace(ELECTRIC, d2_m=d2_m)
    trucks = [Vehicle("a", "main", 0.0), Vehicle("b", "ramp", 40.0)]  # detected about 3 s after a
    ctrl = Recording(platoon_gap_s=params.platoon_gap_s)
    return ctrl, execute(merge_scenario(folder, params, trucks), params, ctrl, seed=0)


@pytest.mark.parametrize(("d2_m", "platoons"), [(1000.0, 0), (2500.0, 1)])
def test_the_mpc_pairs_only_where_drafting_pays_for_the_join(
    tmp_path: Path, d2_m: float, platoons: int
) -> None:
    ctrl, result = _drive(tmp_path, d2_m)
    model = ctrl.context.fuel_model
    assert isinstance(model, PlatoonEnergy)
    v0 = PARAMS.v0_mps  # the QP's surrogate is fitted to the battery rate (mWh/s)
    err = float(ctrl.surrogate.rate_mg_s(v0, 0.0)) - float(model.cost_rate_milli_s(v0, 0.0))
    assert abs(err) <= ctrl.surrogate.max_abs_err_mg_s
    saving_wh = model.platoon_saving_per_m(PARAMS.v0_mps, PARAMS.eta) * result.junctions["d2_m"].iloc[0]
    assert (saving_wh > model.join_cost(PARAMS.v0_mps)) == (platoons == 1)
    s = result.summary
    assert s["platoons_formed"] == platoons and s["collisions"] == 0
    assert s["total_energy_wh"] > 0.0 and s["total_fuel_g"] == 0.0
    assert (s["drafting_switches"] > 0) == (platoons == 1)  # SUMO drafts the follower once platooned
    assert ctrl.stats()["failures"] == 0
