"""The Markdown page of a validation (``validation.md``): what ran, the table, and per-case fuel by r;
and :func:`report`, which rebuilds a validation from the runs saved in its folder."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from platoonopt.experiments.verdicts import CONFIDENCE, fmt_num

if TYPE_CHECKING:
    from platoonopt.experiments.validate import CaseResult, ValidationResult

__all__ = ["markdown", "report", "summary_rows"]

_HEADER = (
    "case",
    "analytic r* (s)",
    "best r (s)",
    "best r, CI range (s)",
    "none",
    "best",
    "at r*",
    "lost (seed-paired CI)",
    "lost share",
    "≤ target",
    "r* worse beyond the spread",
)


#: A case's unit (``CaseResult.unit``) as the page writes it.
UNIT_TEXT = {"g": "g", "wh": "Wh"}


def summary_rows(result: ValidationResult) -> list[tuple[str, ...]]:
    """One row of cells per case (fuel in the case's unit, g or Wh)."""
    return [_row(c) for c in result.cases]


def _row(c: CaseResult) -> tuple[str, ...]:
    share = "undefined" if c.lost_share is None else f"{100.0 * c.lost_share:.1f} %"
    unit = UNIT_TEXT.get(c.unit, c.unit)
    lost = f"{fmt_num(c.lost_g.mean)} [{fmt_num(c.lost_g.low)}, {fmt_num(c.lost_g.high)}] {unit}"
    lo, hi = c.best_r_range_s
    return (
        c.name,
        _r_text(c),
        f"{c.best_r_s:g}",
        f"{lo:g}–{hi:g}",
        f"{c.fuel_none_g:,.0f} {unit}".replace(",", " "),
        f"{c.fuel_best_g:,.0f} {unit}".replace(",", " "),
        f"{c.fuel_at_analytic_g:,.0f} {unit}".replace(",", " "),
        lost,
        share,
        "yes" if c.passed else "no",
        "yes" if c.loss_significant else "no",
    )


def _r_text(c: CaseResult) -> str:
    values = sorted(set(round(v, 2) for v in c.analytic_r_by_junction_s.values()))
    if len(values) == 1:
        return f"{values[0]:g}"
    return ", ".join(f"{j} {r:.2f}" for j, r in c.analytic_r_by_junction_s.items())


def markdown(result: ValidationResult) -> str:
    """The whole page: header (commit, version, SUMO), the case table, fuel by threshold per case."""
    from platoonopt.experiments.validate import DURATION_S, LOST_SHARE_TARGET
    from platoonopt.provenance import provenance

    prov = dict(result.inputs.get("provenance") or provenance())
    mode = "quick" if result.quick else "full"
    grid = ", ".join(f"{r:g}" for r in result.grid_s)
    made = (
        f"Made by platoonopt {prov.get('platoonopt_version', '?')} at commit {prov.get('git_commit', '?')}"
        f" with SUMO {prov.get('sumo_version', '?')}"
    )
    runs_fp = result.inputs.get("runs_code_fingerprint")
    if runs_fp is not None and runs_fp != prov.get("code_fingerprint"):
        made += f"; the runs were made by the code with fingerprint {runs_fp}"
    lines = [
        f"# Validation ({mode}): the analytic threshold against the simulated best",
        "",
        made + ".",
        "",
        f"Every case: no coordination, the threshold rule at r = {grid} s and at the analytic r* (each "
        f"junction's closed-loop threshold), {result.seeds} seeds, {DURATION_S:g} s of demand, every trip "
        "driven to its end. Fuel is the seed mean of total fuel (g), or of battery energy (Wh) with the "
        "electric powertrain. Lost share = (F(r*) − F(best)) / "
        f"(F(none) − F(best)); target ≤ {100 * LOST_SHARE_TARGET:g} %. 'best r, CI range' spans the grid "
        f"thresholds whose seed-paired difference to the best has a {CONFIDENCE:.0%} t interval "
        "containing 0; 'r* worse beyond the spread' says whether the seed-paired interval of the loss lies "
        "above 0 (the best of a grid is the minimum of noisy means, so a flat optimum shows a loss even "
        "where r* is as good).",
        "",
        "| " + " | ".join(_HEADER) + " |",
        "|" + "---|" * len(_HEADER),
    ]
    lines += ["| " + " | ".join(row) + " |" for row in summary_rows(result)]
    units = sorted({UNIT_TEXT.get(c.unit, c.unit) for c in result.cases})
    lines += ["", f"## Fuel by threshold ({', '.join(units)})", ""]
    header = ["case", "none", *(f"r = {r:g} s" for r in result.grid_s), "r*"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for c in result.cases:
        cells = [c.name, f"{c.fuel_none_g:.0f}"]
        cells += [f"{c.fuel_by_threshold_g[float(r)]:.0f}" for r in result.grid_s]
        cells.append(f"{c.fuel_at_analytic_g:.0f}")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Cases", ""]
    lines += [f"- `{c.name}`: {c.description} (scenario `{c.scenario}`)." for c in result.cases]
    return "\n".join(lines) + "\n"


def report(out: str | os.PathLike[str]) -> ValidationResult:
    """Rebuild the validation saved in ``out`` from its cases' results tables, running nothing, and
    write ``validation.json`` and ``validation.md`` again. What ran (quick, seeds, overrides, the
    provenance of the runs) is read from the ``validation.json`` already there."""
    import json

    import pandas as pd

    from platoonopt.errors import ConfigError
    from platoonopt.experiments.validate import CASES, ValidationResult, summarise
    from platoonopt.experiments.validate_tables import saved_r_star

    folder = Path(out)
    saved = folder / "validation.json"
    if not saved.is_file():
        raise ConfigError("--out", f"{folder} holds no validation.json to report on")
    before = json.loads(saved.read_text())
    by_name = {c.name: c for c in CASES}
    results = []
    for name in before["inputs"]["cases"]:
        table = pd.read_parquet(folder / "cases" / name / "results.parquet")
        results.append(summarise(by_name[name], table, before["grid_s"], saved_r_star(table)))
    inputs = dict(before["inputs"])
    inputs["runs_code_fingerprint"] = _runs_fingerprint(folder / "cases" / inputs["cases"][0] / "runs")
    result = ValidationResult(
        cases=tuple(results),
        quick=bool(before["quick"]),
        grid_s=tuple(float(r) for r in before["grid_s"]),
        seeds=int(before["seeds"]),
        inputs=inputs,
    )
    result.save(folder)
    return result


def _runs_fingerprint(runs: Path) -> str:
    """The code fingerprint the saved runs were made with (``run.json``'s ``code``)."""
    import json

    for path in sorted(runs.glob("*/run.json")):
        return str(json.loads(path.read_text()).get("code", "?"))
    return "?"
