"""``platoonopt threshold``: table, JSON, plot and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from platoonopt.analysis import optimal_threshold
from platoonopt.cli import main
from platoonopt.fuel import FuelModel
from platoonopt.params import MPH_TO_MPS, RunParams


def run_json(capsys, *args: str) -> dict:
    assert main(["threshold", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def test_table_lists_increments_and_the_break_even(capsys):
    assert main(["threshold", "--emission-class", "HBEFA3/PC_G_EU4", "--variant", "paper"]) == 0
    out = capsys.readouterr().out
    assert "HBEFA3/PC_G_EU4, variant paper" in out
    assert "ΔF1_g" in out and "ΔF2_g" in out and "ΔTC_g" in out
    assert "break-even r* = 10.431 s (interior" in out
    rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert rows[0].split()[:3] == ["0.00", "13.411", "yes"]
    assert len(rows) >= 19  # every second from 0 past h_max = 18.64 s


def test_json_has_the_result_and_every_input(capsys):
    d = run_json(capsys, "--emission-class", "HBEFA3/PC_G_EU4", "--d1-m", "1500", "--d2-m", "5000",
                 "--eta", "0.12", "--variant", "complete", "--accel-mps2", "0.8", "--decel-mps2", "1.5",
                 "--gap-s", "1", "--arrival-rate-vph", "60", "--grid-step-s", "2")
    want = optimal_threshold(FuelModel.from_sumo("HBEFA3/PC_G_EU4"), 1500.0, 5000.0, RunParams().v0_mps,
                             40 * MPH_TO_MPS, 0.12, "complete", 0.8, 1.5, arrival_rate_vph=60.0, gap_s=1.0)
    for key in ("optimal_threshold_s", "h_max_s", "break_even_s", "feasible_headway_s",
                "expected_cost_g_per_vehicle"):
        assert d[key] == pytest.approx(getattr(want, key)), key
    assert d["case"] == want.case
    assert d["variant"] == "complete"
    inputs = {"emission_class": "HBEFA3/PC_G_EU4", "d1_m": 1500.0, "d2_m": 5000.0, "eta": 0.12,
              "accel_mps2": 0.8, "decel_mps2": 1.5, "gap_s": 1.0, "arrival_rate_vph": 60.0,
              "grid_step_s": 2.0, "v0_mps": RunParams().v0_mps, "v_cap_mps": 40 * MPH_TO_MPS,
              "max_platoon_size": 10}
    for key, value in inputs.items():
        assert d[key] == value, key
    assert d["table"][1]["headway_s"] == 2.0
    assert {"delta_f1_g", "delta_f2_g", "delta_tc_g", "meets"} <= set(d["table"][0])


def test_plot_is_written(tmp_path, capsys):
    target = tmp_path / "dtc.png"
    assert main(["threshold", "--plot", str(target), "--arrival-rate-vph", "100"]) == 0
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["dtc.png"]


@pytest.mark.parametrize(
    ("args", "option", "allowed"),
    [
        (["--d1-m", "-5"], "--d1-m", "(0, 5000]"),
        (["--d2-m", "0"], "--d2-m", "(0, 50000]"),
        (["--v-cap-mps", "13"], "--v-cap-mps", "(13.4112, 60]"),
        (["--v0-mps", "20", "--v-cap-mps", "20"], "--v-cap-mps", "(20, 60]"),
        (["--eta", "1"], "--eta", "[0, 1)"),
        (["--eta", "-0.01"], "--eta", "[0, 1)"),
        (["--emission-class", "HBEFA3/NOPE"], "--emission-class", "HDV_D_EU6"),
        (["--emission-class", "PHEMlight/HDV"], "--emission-class", "HBEFA3/{"),
        (["--arrival-rate-vph", "0"], "--arrival-rate-vph", "(0, 36000]"),
        (["--grid-step-s", "-1"], "--grid-step-s", "(0, 60]"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_no_plot(tmp_path, capsys, args, option, allowed):
    target = tmp_path / "never.png"
    assert main(["threshold", *args, "--plot", str(target)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err
    assert lines[0].startswith(f"platoonopt threshold: error: {option}: ") and allowed in lines[0]
    assert captured.out == ""
    assert list(tmp_path.iterdir()) == []


def test_bad_plot_path(tmp_path, capsys):
    assert main(["threshold", "--plot", str(tmp_path / "missing" / "x.png")]) == 2
    assert main(["threshold", "--plot", str(tmp_path / "x.txt")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("platoonopt threshold: error: --plot: directory")
    assert ".png, .svg, .pdf" in err[1]


def test_module_entry_point_in_a_real_process():
    proc = subprocess.run(
        [sys.executable, "-m", "platoonopt", "threshold", "--json", "--emission-class", "HBEFA3/PC_G_EU4",
         "--variant", "paper", "--d2-m", "5000"],
        capture_output=True, text=True, check=False, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    # c4 > 0 but the saving over 5 km outweighs ΔF1 up to h_max: always
    assert d["case"] == "always" and d["optimal_threshold_s"] == pytest.approx(d["h_max_s"])
    bad = subprocess.run([sys.executable, "-m", "platoonopt", "threshold", "--eta", "2"],
                         capture_output=True, text=True, check=False, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--eta" in bad.stderr
