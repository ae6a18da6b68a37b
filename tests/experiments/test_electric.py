"""The electric study: its three rules on tables whose answer is known both ways, the CLI's bad input,
and a short real study on SUMO."""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from platoonopt.errors import ConfigError
from platoonopt.experiments.electric import (
    CASES,
    GRID_S,
    QUESTIONS,
    CaseData,
    energy_by_seed,
    energy_rises,
    interior_optimum,
    r_star_finds_best,
    run_study,
    study_findings,
)
from platoonopt.experiments.electric_report import command_text
from tests.helpers.analytic import policy_row

OFFSETS = (0.0, 40_000.0, -30_000.0)  # the demand differs by seed; the rules pair it away
WIGGLE = (0.0, 3.0, -3.0)


def table(energy, r_star_s: float = 7.0) -> pd.DataFrame:
    """A sweep table; ``energy(policy, seed)`` gives a run's total battery energy (Wh), policy being
    ``"none"``, a grid r (s) or ``"r*"``."""
    rows = [
        {
            **policy_row(policy, seed, r_star_s),
            "total_energy_wh": 200_000.0 + OFFSETS[seed] + energy(policy, seed),
        }
        for seed in range(3)
        for policy in ["none", *GRID_S, "r*"]
    ]
    return pd.DataFrame(rows)


def frame(energy, r_star_s: float = 7.0) -> pd.DataFrame:
    return energy_by_seed(table(energy, r_star_s), {"J1": r_star_s})


def r_of(policy, r_star_s: float = 7.0) -> float:
    return 0.0 if policy == "none" else r_star_s if policy == "r*" else float(policy)


def test_energy_that_rises_is_yes_and_energy_that_falls_is_no():
    rises = energy_rises(frame(lambda p, s: 300.0 * r_of(p) + WIGGLE[s] * r_of(p)))
    assert rises.verdict == "yes" and rises.seeds == 3
    assert "slope" in rises.ours and "Wh/s" in rises.ours
    falls = energy_rises(frame(lambda p, s: -300.0 * r_of(p) + WIGGLE[s] * r_of(p)))
    assert falls.verdict == "no"
    mixed = energy_rises(frame(lambda p, s: (100.0, -100.0, 5.0)[s] * r_of(p)))
    assert mixed.verdict == "inconclusive"


def test_an_interior_minimum_is_yes_and_a_minimum_at_either_end_is_no():
    bowl = interior_optimum(frame(lambda p, s: 10.0 * (r_of(p) - 20.0) ** 2 + WIGGLE[s]))
    assert bowl.verdict == "yes"
    assert "b = 20 s" in bowl.ours
    at_zero = interior_optimum(frame(lambda p, s: 50.0 * r_of(p) + WIGGLE[s]))
    assert at_zero.verdict == "no" and "best r on the grid 0 s" in at_zero.ours
    at_top = interior_optimum(frame(lambda p, s: -50.0 * r_of(p) + WIGGLE[s]))
    assert at_top.verdict == "no" and "best r on the grid 80 s" in at_top.ours
    # the interior best beats 0 on every seed but ties 80 s within the seeds' spread
    shelf = interior_optimum(frame(lambda p, s: 0.0 if r_of(p) >= 20 else 500.0 + 0.0 * s))
    noisy_top = interior_optimum(
        frame(lambda p, s: (500.0 if r_of(p) < 20 else 0.0) + ((0, 50, -60)[s] if r_of(p) == 80 else 0))
    )
    assert shelf.verdict == "inconclusive"  # the top ties b exactly: no side
    assert noisy_top.verdict == "inconclusive"


def test_r_star_within_three_percent_of_the_saving_is_yes_and_beyond_it_no():
    def saving(extra_at_r_star, spread=WIGGLE):
        # no coordination 1000 Wh above the best, r = 20 s: the margin is 30 Wh
        def energy(p, s):
            if p == "none":
                return 0.0
            if p == "r*":
                return -1000.0 + extra_at_r_star + spread[s]
            return -1000.0 + abs(r_of(p) - 20.0)

        return energy

    near = r_star_finds_best(frame(saving(10.0)), 7.0)
    assert near.verdict == "yes" and "margin 30 Wh" in near.ours and "lost share 1.0 %" in near.ours
    assert near.seeds == 3
    assert r_star_finds_best(frame(saving(400.0)), 7.0).verdict == "no"
    assert r_star_finds_best(frame(saving(30.0, (0.0, 40.0, -40.0))), 7.0).verdict == "inconclusive"


def test_when_nothing_saves_only_a_cost_free_r_star_finds_the_best():
    def costly(r_star_s):  # energy grows with r: the best is r = 0, which is no coordination
        return lambda p, s: 100.0 * r_of(p, r_star_s) + WIGGLE[s]

    assert r_star_finds_best(frame(costly(4.5), 4.5), 4.5).verdict == "no"
    at_zero = r_star_finds_best(frame(costly(0.0), 0.0), 0.0)
    assert at_zero.verdict == "yes"  # r* = 0 is the best itself, to the Wh
    assert "undefined (nothing saves)" in at_zero.ours


def test_findings_name_their_test_and_seeds_and_a_missing_case_is_n_a():
    bowl = table(lambda p, s: 10.0 * (r_of(p) - 20.0) ** 2 + WIGGLE[s])
    data = {c.name: CaseData(c, {"J1": 7.0}, bowl) for c in CASES if c.name != "i210"}
    rows = study_findings(data)
    assert [r.figure for r in rows[:3]] == [
        "single-junction-d2-500",
        "single-junction-d2-1000",
        "single-junction-d2-1000",
    ]
    assert len(rows) == 3 * len(CASES)  # the three questions, then each rule on every other case
    assert all(r.test and r.seeds == 3 for r in rows if r.figure != "i210")
    assert rows[0].verdict == "yes"  # the bowl's far side (80 s) lifts the slope on every seed
    assert rows[1].verdict == "yes"
    assert [r.claim for r in rows[:3]] == [claim for claim, _ in QUESTIONS]
    assert {(r.figure, r.claim) for r in rows} == {(c.name, claim) for c in CASES for claim, _ in QUESTIONS}
    i210 = [r for r in rows if r.figure == "i210"]
    assert len(i210) == 3 and all(r.verdict == "n/a" and r.seeds == 0 for r in i210)


def test_the_report_names_the_command_that_made_it():
    names = [c.name for c in CASES]
    assert command_text(3, names, {}).startswith(
        "`platoonopt reproduce --only electric --workers 2 --out OUT`"
    )
    assert "--workers 2 --seeds 6 --out OUT`" in command_text(6, names, {})
    assert "run_study` with seeds=3, cases i210 and overrides none" in command_text(3, ["i210"], {})


def test_cli_bad_input_is_a_one_line_error_and_writes_nothing(tmp_path):
    for extra in (
        ["--only", "electric,fig3"],
        ["--only", "electric", "--quick"],
        ["--only", "electric", "--seeds", "2"],
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "platoonopt", "reproduce", "--out", "r", *extra],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        assert proc.returncode == 2, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and "error" in proc.stderr
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ConfigError, match="seeds"):
        run_study(tmp_path / "x", seeds=2)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_short_real_study_writes_its_report_in_wh_and_is_resumable(tmp_path):
    one = [c for c in CASES if c.name == "single-junction-d2-500"]
    kwargs = dict(cases=one, overrides={"duration_s": 120.0}, workers=2, progress=False)
    first = run_study(tmp_path, **kwargs)
    runs = sorted((tmp_path / "cases" / "single-junction-d2-500" / "runs").iterdir())
    assert len(runs) == 3 * (len(GRID_S) + 2)
    stamps = [p.stat().st_mtime_ns for p in runs]
    again = run_study(tmp_path, **kwargs)
    assert [p.stat().st_mtime_ns for p in runs] == stamps  # nothing recomputed
    assert [f.verdict for f in again.findings] == [f.verdict for f in first.findings]
    frame_ = first.cases["single-junction-d2-500"].by_seed()
    assert (frame_[0.0] == frame_["none"]).all()  # r = 0 never coordinates: the uncoordinated run
    assert (frame_["none"] > 0).all()
    report = (tmp_path / "report.md").read_text()
    assert "| single-junction-d2-500 |" in report and "(Wh)" in report and "(kWh)" in report
    assert "run_study` with seeds=3, cases single-junction-d2-500 and overrides duration_s=120.0" in report
    assert {p.name for p in first.figures} == {"electric.png", "electric.svg"}
    csv = pd.read_csv(tmp_path / "runs.csv")
    assert set(csv["case"]) == {"single-junction-d2-500"} and "total_energy_wh" in csv.columns
    assert len(pd.read_csv(tmp_path / "findings.csv")) == 3 * len(CASES)
