"""The example scripts run as documented."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import EXAMPLES


@pytest.mark.parametrize("script", ["threshold_tradeoff.py", "custom_controller.py"])
def test_example_runs(script: str) -> None:
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / script)], capture_output=True, text=True, timeout=300, check=True
    )
    assert out.stdout.strip()
    if script == "threshold_tradeoff.py":
        assert "optimal threshold r*" in out.stdout
    else:
        assert "platoons formed" in out.stdout and "uncoordinated" in out.stdout


def test_fuel_split_adds_up_to_the_comparison(tmp_path: Path) -> None:
    import importlib.util
    import json

    out = tmp_path / "cmp"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "platoonopt",
            "compare",
            "single-junction",
            "--seeds",
            "1",
            "--duration-s",
            "120",
            "--grid-s",
            "0,10",
            "--json",
            "--quiet",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    policies = json.loads(done.stdout)["policies"]
    spec = importlib.util.spec_from_file_location("fuel_split", EXAMPLES / "fuel_split.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    split = module.fuel_split(out)
    none_g = policies["none"]["total_fuel_g"]
    # every vehicle of single-junction is a CAV truck: the saving is the comparison's difference
    assert split.loc["threshold r = 10 s", "saving_g"] == pytest.approx(
        none_g - policies["threshold_10"]["total_fuel_g"], abs=0.2
    )
    assert split.loc["mpc", "saving_g"] == pytest.approx(none_g - policies["mpc"]["total_fuel_g"], abs=0.2)
    assert (split["platooned_km"] >= 0).all() and (split["eta_credit_g"] >= 0).all()


def test_train_ppo_runs_or_names_its_extra() -> None:
    """With Stable-Baselines3 (the ``rl`` extra) a tiny training prints the comparison table; without
    it the script says which extra to install, in one line, with exit status 2."""
    import importlib.util

    cmd = [sys.executable, str(EXAMPLES / "train_ppo.py"), "--timesteps", "64", "--duration-s", "60"]
    out = subprocess.run([*cmd, "--eval-seeds", "1"], capture_output=True, text=True, timeout=600)
    if importlib.util.find_spec("stable_baselines3") is None:
        assert out.returncode == 2 and out.stdout == ""
        assert out.stderr.strip() == 'train_ppo.py: needs Stable-Baselines3: pip install -e ".[rl]"'
        return
    assert out.returncode == 0, out.stderr
    for row in ("| none |", "| learned (PPO) |", "| threshold r* |", "| mpc |"):
        assert row in out.stdout


def test_train_ppo_rejects_bad_arguments() -> None:
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "train_ppo.py"), "--eval-seeds", "100"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and out.stdout == ""
    assert "--eval-seeds" in out.stderr and "[0, 100)" in out.stderr
