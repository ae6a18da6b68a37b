"""The Markdown page of a validation (``validation.md``): what ran, the table, and per-case fuel by r."""

from __future__ import annotations

from typing import TYPE_CHECKING

from platoonopt.experiments.verdicts import CONFIDENCE, fmt_num

if TYPE_CHECKING:
    from platoonopt.experiments.validate import CaseResult, ValidationResult

__all__ = ["markdown", "summary_rows"]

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

    prov = provenance()
    mode = "quick" if result.quick else "full"
    grid = ", ".join(f"{r:g}" for r in result.grid_s)
    lines = [
        f"# Validation ({mode}): the analytic threshold against the simulated best",
        "",
        f"Made by platoonopt {prov.get('platoonopt_version', '?')} at commit {prov.get('git_commit', '?')}"
        f" with SUMO {prov.get('sumo_version', '?')}.",
        "",
        f"Every case: no coordination, the threshold rule at r = {grid} s and at the analytic r* (each "
        f"junction's closed-loop threshold), {result.seeds} seeds, {DURATION_S:g} s of demand, every trip "
        "driven to its end. Fuel is the seed mean of total fuel (g), or of battery energy (Wh) with the "
        "electric powertrain. Lost share = (F(r*) − F(best)) / "
        f"(F(none) − F(best)); target ≤ {100 * LOST_SHARE_TARGET:g} %. 'best r, CI range' spans the grid "
        f"thresholds whose seed-paired difference to the best has a {CONFIDENCE:.0%} t interval "
        "containing 0.",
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
