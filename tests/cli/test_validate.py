"""``platoonopt validate``: the JSON the issue asks for, and the Markdown page, from a short real run."""

from __future__ import annotations

import json

import pytest

from platoonopt.cli import main

KEYS = {"name", "analytic_r_s", "best_r_s", "fuel_none_g", "fuel_best_g", "fuel_at_analytic_g", "lost_share"}


@pytest.mark.slow
def test_validate_json_and_markdown(tmp_path, capsys):
    argv = ["validate", "--quick", "--case", "single-junction-d2-500", "--seeds", "2"]
    argv += ["--set", "duration_s=120", "--workers", "2", "--quiet", "--out", str(tmp_path)]
    assert main([*argv, "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    (case,) = payload["cases"]
    assert KEYS <= set(case)
    assert case["name"] == "single-junction-d2-500" and payload["seeds"] == 2
    assert case["fuel_best_g"] <= case["fuel_none_g"]
    assert case["best_r_s"] in payload["grid_s"]
    # The second call reuses every run and prints the page.
    assert main([*argv, "--markdown"]) == 0
    page = capsys.readouterr().out
    assert page.startswith("# Validation (quick)") and "| single-junction-d2-500 |" in page
    assert page == (tmp_path / "validation.md").read_text()
    # --report rebuilds the same cases from the saved tables without running anything.
    runs = sorted((tmp_path / "cases" / "single-junction-d2-500" / "runs").iterdir())
    assert main(["validate", "--report", "--out", str(tmp_path), "--json"]) == 0
    rebuilt = json.loads(capsys.readouterr().out)
    assert rebuilt["cases"] == payload["cases"]
    assert sorted((tmp_path / "cases" / "single-junction-d2-500" / "runs").iterdir()) == runs
    assert "loss_significant" in rebuilt["cases"][0]


def test_report_without_a_saved_validation_is_one_line(tmp_path, capsys):
    assert main(["validate", "--report", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "validation.json" in err[0]
    assert main(["validate", "--report"]) == 2
    assert "--report" in capsys.readouterr().err
