"""The electric study's files: ``report.md``, ``findings.csv``, ``runs.csv`` and the energy figure."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from platoonopt.experiments.report import VERDICTS, Finding, software_text
from platoonopt.experiments.verdicts import CONFIDENCE, fmt_num, t_interval
from platoonopt.files import atomic_write_text
from platoonopt.progress import format_duration

if TYPE_CHECKING:
    from platoonopt.experiments.electric import CaseData

__all__ = ["COMMAND", "command_text", "energy_tables_md", "markdown", "write_outputs"]

#: The command that makes the study (``OUT`` is the output folder).
COMMAND = "platoonopt reproduce --only electric --workers 2 --out OUT"


def command_text(seeds: int, cases: Sequence[str], overrides: Mapping[str, object]) -> str:
    """The command that made a study with these seeds, or the call for other cases or parameters."""
    from platoonopt.experiments.electric import CASES, SEEDS

    if list(cases) != [c.name for c in CASES] or overrides:
        shown = ", ".join(f"{k}={v}" for k, v in overrides.items()) or "none"
        return (
            f"`platoonopt.experiments.electric.run_study` with seeds={seeds}, cases "
            f"{', '.join(cases)} and overrides {shown}"
        )
    more = "" if seeds == SEEDS else f" --seeds {seeds}"
    return f"`{COMMAND.replace(' --out', more + ' --out')}` (saved runs in `OUT/cases/<case>/` are reused)"


FIGURE = "electric"


def write_outputs(
    folder: Path,
    cases: Mapping[str, CaseData],
    found: Sequence[Finding],
    wall_s: float,
    workers: int | str,
    seeds: int,
    overrides: Mapping[str, object] | None = None,
) -> tuple[Path, tuple[Path, ...]]:
    """Write every file of the study into ``folder``: (report path, figure files)."""
    from platoonopt import __version__
    from platoonopt.plots.electric import energy_change_figure
    from platoonopt.plots.save import save_figure
    from platoonopt.sweep.store import write_table_atomic

    folder.mkdir(parents=True, exist_ok=True)
    runs = pd.concat([d.table.assign(case=name) for name, d in cases.items()], ignore_index=True)
    runs = runs[["case", *[c for c in runs.columns if c != "case"]]]
    write_table_atomic(runs, folder / "runs.csv")
    write_table_atomic(pd.DataFrame([f.__dict__ for f in found]), folder / "findings.csv")
    fig = energy_change_figure({n: (d.by_seed(), d.r_star_s) for n, d in cases.items()})
    figures = tuple(save_figure(fig, folder / FIGURE, ("png", "svg")))
    sim_s = float(pd.to_numeric(runs.get("wall_time_s"), errors="coerce").fillna(0.0).sum())
    meta = [
        ("Command", command_text(seeds, list(cases), dict(overrides or {}))),
        (
            "Runs",
            f"{len(runs)} simulations ({int((runs['status'] != 'ok').sum())} failed), seeds 0–{seeds - 1}",
        ),
        (
            "Wall time",
            f"{format_duration(wall_s)} on {workers} workers for this invocation; the runs' own "
            f"simulation wall times add up to {format_duration(sim_s)}",
        ),
        ("Software", software_text(__version__)),
    ]
    text = markdown(cases, found, meta, [p.name for p in figures if p.suffix == ".png"])
    return atomic_write_text(folder / "report.md", text), figures


def markdown(
    cases: Mapping[str, CaseData],
    found: Sequence[Finding],
    meta: Sequence[tuple[str, str]],
    figures: Sequence[str] = (),
) -> str:
    """The report: header facts, the verdicts, energy by threshold per case, the figure, the cases."""
    from platoonopt.experiments.electric import GRID_S, QUESTIONS
    from platoonopt.experiments.validate import DURATION_S, LOST_SHARE_TARGET

    grid = ", ".join(f"{r:g}" for r in GRID_S)
    out = ["# Electric trucks: what SUMO's own drafting physics says", ""]
    out += [f"- {k}: {v}" for k, v in meta]
    out += [
        "",
        "Every case runs the trucks on SUMO's Energy model (`--set powertrain=electric`): platoon members "
        "drive drag-reduced gap-band vTypes, so the drafting saving is SUMO's own "
        "(`docs/design/drafting-in-sumo.md`). Each case: no coordination, the threshold rule at "
        f"r = {grid} s and at the analytic r* (each junction's closed-loop threshold on the battery's "
        f"cost model), on the same seeds, {DURATION_S:g} s of demand, every trip driven to its end. "
        "E is the total battery energy of all trucks (`total_energy_wh`).",
        "",
        "## Verdicts",
        "",
        f"The three questions: {_counts(found[: len(QUESTIONS)])}.",
        "",
        *_findings_md(found[: len(QUESTIONS)], 1),
        "",
        f"The same rules on the other cases: {_counts(found[len(QUESTIONS) :])}.",
        "",
        *_findings_md(found[len(QUESTIONS) :], len(QUESTIONS) + 1),
    ]
    out += [
        "",
        f"Every interval is the {CONFIDENCE:.0%} t interval of the mean over seeds of a per-seed statistic "
        "(the same seed is the same demand). Energy rises: the least-squares slope of E on r, yes/no "
        "when its interval lies above/below zero. Interior optimum: b is the interior grid r of least "
        "seed-mean E; yes when E(0) − E(b) and E(top) − E(b) both lie above zero, no when the end "
        "nearer to b in energy lies below zero (an end beats every interior r). r* finds the optimum: "
        "the loss E(r*) − E(best r) against a margin of "
        f"{100 * LOST_SHARE_TARGET:g} % of the achievable saving E(none) − E(best r) (the lost-share "
        "target; the margin is 0 when no threshold saves): yes when the loss's interval lies at or "
        "below the margin, no when it lies above it. The best r is chosen on the same seeds, so the "
        "loss leans slightly against r*.",
        "",
    ]
    out += energy_tables_md(cases)
    for name in figures:
        out += [f"![Battery energy against the threshold, change against no coordination (kWh)]({name})", ""]
    out += ["## Cases", ""]
    for name, d in cases.items():
        rs = ", ".join(f"{j} {r:.2f} s" for j, r in d.r_by_junction_s.items())
        out.append(f"- `{name}`: {d.case.description} (scenario `{d.case.scenario}`); analytic r*: {rs}.")
    out += ["", "Data: `runs.csv` (one row per run, its case in `case`), `findings.csv` (the verdicts).", ""]
    return "\n".join(out)


def _counts(found: Sequence[Finding]) -> str:
    return ", ".join(f"{sum(f.verdict == v for f in found)} {v}" for v in VERDICTS if v != "partly")


def _findings_md(found: Sequence[Finding], first: int) -> list[str]:
    lines = ["| # | Case | Claim | We find | Test | Seeds | Verdict |", "|---|---|---|---|---|---|---|"]
    for i, f in enumerate(found, first):
        cells = [str(i), f.figure, f.claim, f.ours, f.test, str(f.seeds), f"**{f.verdict}**"]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return lines


def energy_tables_md(cases: Mapping[str, CaseData]) -> list[str]:
    """Two tables: E in kWh with its interval over seeds, and E minus none on the same seed in Wh."""
    from platoonopt.experiments.electric import GRID_S

    policies: list[object] = ["none", *[float(r) for r in GRID_S], "r*"]
    names = ["none", *(f"r = {r:g} s" for r in GRID_S), "r*"]
    level = [
        "## Battery energy by threshold",
        "",
        f"E (kWh): seed mean and {CONFIDENCE:.0%} t interval over seeds (its width is mostly the demand's "
        "spread between seeds).",
        "",
        "| case | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    change = [
        "",
        f"E − E(none) on the same seed (Wh): mean and {CONFIDENCE:.0%} t interval; r* in s.",
        "",
        "| case | r* (s) | " + " | ".join(names[1:]) + " |",
        "|---|---|" + "---|" * (len(names) - 1),
    ]
    for name, d in cases.items():
        frame = d.by_seed()
        cells = []
        for p in policies:
            iv = t_interval(frame[p].to_numpy() / 1000.0)
            cells.append(f"{iv.mean:.1f} [{iv.low:.1f}, {iv.high:.1f}]")
        level.append(f"| {name} | " + " | ".join(cells) + " |")
        deltas = []
        for p in policies[1:]:
            iv = t_interval((frame[p] - frame["none"]).to_numpy())
            deltas.append(f"{fmt_num(iv.mean)} [{fmt_num(iv.low)}, {fmt_num(iv.high)}]")
        change.append(f"| {name} | {d.r_star_s:.2f} | " + " | ".join(deltas) + " |")
    return [*level, *change, ""]
