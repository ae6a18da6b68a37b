"""``platoonopt compare SCENARIO``: every policy on identical demand and seeds, in one table.

A thin layer over :func:`platoonopt.experiments.compare.compare`. The simulated duration defaults to
:data:`DEFAULT_DURATION_S` (short, so that ``platoonopt compare i210`` finishes in a few minutes on
two cores); ``--duration-s`` or ``--set duration_s=...`` choose another. ``--json`` prints one object
(``policies`` maps each policy to its summary row), ``--markdown`` the table as Markdown (for the
README and the design notes); ``--out DIR`` keeps the runs and writes the tables.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from platoonopt.cli import options
from platoonopt.errors import ConfigError, check_range
from platoonopt.params import BOUNDS
from platoonopt.plots.comparison import caption, notes, table_cells

#: Simulated seconds of each run unless ``--duration-s`` or ``--set duration_s=...`` says otherwise.
DEFAULT_DURATION_S = 600.0


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare no control, the threshold rule (grid and r*) and the MPC on identical demand",
        description=(
            "Run, on the same demand and seeds: no coordination (none), the threshold rule at every "
            "threshold of --grid-s (threshold_<r>; the best by mean total fuel is threshold_best), at the "
            "optimum r* (threshold_r*: each junction's closed-loop threshold unless --variant says "
            "otherwise), the size-aware rule at each junction's thresholds by platoon position "
            "(threshold_size), the MPC (mpc) and the network MPC (mpc_network); print one table with fuel, "
            "savings against none, ΔF1/ΔF2, platoons, travel time and solver latency, plus the clairvoyant "
            "bound and the network bound. "
            f"Runs last {DEFAULT_DURATION_S:g} simulated seconds unless --duration-s says otherwise."
        ),
    )
    options.add_scenario_argument(parser)
    parser.add_argument("--seeds", type=int, default=3, metavar="N", help="run seeds 0..N-1 (default 3)")
    options.add_set_option(parser, "parameter of every run (repeatable), e.g. d2_m=5000 or cav_ratio=0.2")
    parser.add_argument(
        "--grid-s",
        default="0,5,10,15,20,25",
        metavar="R1,R2,...",
        help="thresholds (s) of the threshold grid (default 0,5,10,15,20,25)",
    )
    parser.add_argument(
        "--duration-s",
        type=float,
        default=None,
        metavar="S",
        help=f"simulated time of every run (default {DEFAULT_DURATION_S:g} s; the scenario files say more)",
    )
    parser.add_argument(
        "--variant",
        choices=("closed-loop", "complete", "paper"),
        default="closed-loop",
        help="model of r*: closed-loop (default: each junction's closed-loop threshold) or the pair "
        "break-even with the complete or the paper's ΔF1",
    )
    options.add_workers_options(parser)
    output = parser.add_mutually_exclusive_group()
    output.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    output.add_argument("--markdown", action="store_true", help="print the table as a Markdown table")
    parser.add_argument(
        "--out", default=None, metavar="DIR", help="keep the runs and write the tables and JSON here"
    )
    parser.add_argument(
        "--html",
        default=None,
        metavar="FILE.html",
        help="also write a self-contained HTML page of the results",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from platoonopt.experiments.compare import compare
    from platoonopt.params import parse_set_options

    overrides: dict[str, Any] = dict(parse_set_options(args.overrides))
    if args.duration_s is not None:
        if "duration_s" in overrides:
            raise ConfigError("--duration-s", "given together with --set duration_s=...; use one")
        b = BOUNDS["duration_s"]
        overrides["duration_s"] = check_range("--duration-s", args.duration_s, b.lo, b.hi, lo_open=b.lo_open)
    overrides.setdefault("duration_s", DEFAULT_DURATION_S)
    html_path = options.html_file(args.html)
    result = compare(
        args.scenario,
        seeds=options.seeds(args),
        overrides=overrides,
        threshold_grid_s=parse_grid_s(args.grid_s),
        workers=options.workers(args),
        dask_address=args.dask,
        out=args.out,
        variant=args.variant,
        progress=not args.quiet,
    )
    if html_path is not None:
        from platoonopt.files import atomic_write_text

        atomic_write_text(html_path, result.to_html())
    if args.json:
        payload = result.to_json_dict()
        if args.out is not None:
            payload["out"] = str(args.out)
        import json

        print(json.dumps(payload, indent=2, allow_nan=False))
    else:
        print(format_markdown(result) if args.markdown else format_table(result))
        if args.out is not None:
            print(f"saved to {args.out}")
    sys.stdout.flush()
    return 0


def parse_grid_s(text: str) -> tuple[float, ...]:
    """``"0,5,10"`` -> ``(0.0, 5.0, 10.0)``, each in the allowed range of ``threshold_s``."""
    parts = [t.strip() for t in str(text).split(",")]
    if not parts or any(not t for t in parts):
        raise ConfigError("--grid-s", f"expected comma-separated thresholds in seconds, got {text!r}")
    b = BOUNDS["threshold_s"]
    values = []
    for t in parts:
        try:
            value = float(t)
        except ValueError:
            raise ConfigError("--grid-s", f"expected numbers (s), got {t!r} in {text!r}") from None
        values.append(check_range("--grid-s", value, b.lo, b.hi))
    if len(set(values)) != len(values):
        raise ConfigError("--grid-s", f"repeated threshold in {text!r}")
    return tuple(values)


def format_table(result: Any) -> str:
    """The readable comparison printed by ``platoonopt compare``."""
    header, rows = table_cells(result)
    widths = [max(len(header[i]), *(len(row[i]) for row in rows)) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(widths[0]) if i == 0 else c.rjust(widths[i]) for i, c in enumerate(cells))

    return "\n".join([caption(result), "", *(line(cells) for cells in [header, *rows]), "", *notes(result)])


def format_markdown(result: Any) -> str:
    """The same comparison as a Markdown table (``platoonopt compare ... --markdown``), with its
    caption above and its notes below as paragraphs."""
    header, rows = table_cells(result)
    table = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" if i == 0 else "---:" for i in range(len(header))) + "|",
        *("| " + " | ".join([f"`{row[0]}`", *row[1:]]) + " |" for row in rows),
    ]
    return "\n".join([caption(result), "", *table, "", *(f"{note}  " for note in notes(result))]).rstrip()
