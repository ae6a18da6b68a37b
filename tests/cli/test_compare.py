"""``platoonopt compare``: JSON keys, the readable table, saved tables, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from platoonopt.cli.compare_cmd import DEFAULT_DURATION_S, parse_grid_s

ARGS = ["--seeds", "1", "--duration-s", "200", "--grid-s", "0,5", "--workers", "2", "--quiet"]
#: The policies of a comparison on the grid 0, 5 s, in the order of its table and JSON.
POLICIES = [
    "none",
    "threshold_0",
    "threshold_5",
    "threshold_best",
    "threshold_r*",
    "threshold_size",
    "mpc",
    "mpc_network",
]


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "platoonopt", "compare", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> tuple[Path, dict]:
    cwd = tmp_path_factory.mktemp("cli")
    proc = _cli("single-junction", *ARGS, "--json", "--out", "out", cwd=cwd)
    assert proc.returncode == 0, proc.stderr
    return cwd, json.loads(proc.stdout)


def test_json_maps_every_policy_to_fuel_and_saving(saved) -> None:
    _, data = saved
    assert list(data["policies"]) == POLICIES
    for row in data["policies"].values():
        assert isinstance(row["total_fuel_g"], float) and row["total_fuel_g"] > 0
        assert isinstance(row["saving_vs_none_pct"], float)
    assert data["policies"]["none"]["saving_vs_none_pct"] == 0.0
    assert data["best_threshold_s"] in (0.0, 5.0)
    assert data["best_threshold_at_grid_top"] == (data["best_threshold_s"] == 5.0)
    assert data["analytic_threshold_s"] > 0 and data["clairvoyant_bound_g"] > 0
    assert data["inputs"]["params"]["duration_s"] == 200.0
    assert data["inputs"]["threshold_grid_s"] == [0.0, 5.0] and data["seeds"] == [0]


def test_out_holds_tables_and_json_and_a_rerun_reuses_the_runs(saved) -> None:
    cwd, data = saved
    out = cwd / "out"
    names = {p.name for p in out.iterdir()}
    assert {"runs.parquet", "runs.csv", "summary.parquet", "summary.csv", "comparison.json", "sweep"} <= names
    assert json.loads((out / "comparison.json").read_text())["policies"] == data["policies"]
    proc = _cli("single-junction", *ARGS, "--out", "out", cwd=cwd)  # every run is already saved
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("single-junction · seeds 0 · 200 s simulated")
    table = [ln.split()[0] for ln in lines[3:11]]
    assert table == POLICIES
    assert any(ln.startswith("clairvoyant bound:") for ln in lines)
    assert any(ln.startswith("network bound:") for ln in lines)
    assert any(ln.startswith("best threshold on the grid:") for ln in lines)
    warned = any("the best threshold is the grid's largest" in ln for ln in lines)
    assert warned == (data["best_threshold_s"] == 5.0)


def test_markdown_prints_the_same_table_as_a_markdown_table(saved) -> None:
    cwd, data = saved
    proc = _cli("single-junction", *ARGS, "--out", "out", "--markdown", cwd=cwd)  # the runs are saved
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("single-junction · seeds 0 · 200 s simulated")
    header, rule, *rest = lines[2:]
    cells = [c.strip() for c in header.strip("|").split("|")]
    assert cells[:3] == ["policy", "r_s", "fuel_g"]
    assert rule == "|---|" + "|".join(["---:"] * (len(cells) - 1)) + "|"
    rows = rest[: len(data["policies"])]
    assert all(r.startswith("| `") and r.count("|") == len(cells) + 1 for r in rows)
    fuel = {r.split("|")[1].strip(" `"): float(r.split("|")[3]) for r in rows}
    assert fuel == {k: pytest.approx(v["total_fuel_g"], abs=0.5) for k, v in data["policies"].items()}
    assert rest[len(rows)] == "" and rest[len(rows) + 1].startswith("clairvoyant bound:")
    both = _cli("single-junction", *ARGS, "--json", "--markdown", cwd=cwd)
    assert both.returncode == 2 and "not allowed with" in both.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--grid-s", "0,x"], "--grid-s: expected numbers"),
        (["--grid-s", "0,,5"], "--grid-s: expected comma-separated"),
        (["--grid-s", "5000"], "--grid-s: 5000 is outside the allowed range [0, 3600]"),
        (["--seeds", "0"], "--seeds: number of seeds must be in [1, 100000], got 0"),
        (["--workers", "0"], "--workers: must be a positive integer, got 0"),
        (["--set", "d2_m=-5"], "d2_m: -5 is outside the allowed range"),
        (["--duration-s", "100", "--set", "duration_s=50"], "--duration-s: given together with --set"),
        (["--workers", "2", "--dask", "tcp://x:1"], "not allowed with argument"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message, tmp_path) -> None:
    proc = _cli("single-junction", *args, "--out", "out", "--quiet", cwd=tmp_path)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert proc.stdout == "" and not (tmp_path / "out").exists()


def test_unknown_scenario_is_one_line(tmp_path) -> None:
    proc = _cli("no-such-scenario", "--quiet", cwd=tmp_path)
    assert proc.returncode == 2 and "scenario" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_grid_parsing_and_default_duration() -> None:
    assert parse_grid_s("0, 5,12.5") == (0.0, 5.0, 12.5)
    assert 0 < DEFAULT_DURATION_S <= 900
