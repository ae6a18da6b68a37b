"""``platoonopt validate``: the analytic threshold against the simulated best on a stated set of cases.

A thin layer over :func:`platoonopt.experiments.validate.validate`. ``--quick`` runs the short grid
on 3 seeds; ``--out DIR`` keeps every run (a repeated validation into DIR reuses them) and writes
``validation.json`` and ``validation.md``. The exit status is 0 when it ran, whether or not every case
met the target (``passed`` in the JSON says that).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from platoonopt.cli import options


def register(subparsers: Any) -> None:
    from platoonopt.experiments.validate import LOST_SHARE_TARGET, case_names

    parser = subparsers.add_parser(
        "validate",
        help="check the analytic threshold r* against the simulated best threshold on a set of cases",
        description=(
            "For each case (" + ", ".join(case_names()) + "), run no coordination, the threshold rule "
            "over r = 0..80 s and at the analytic r* on the same seeds; print r*, the simulated best r "
            "with the range of thresholds not distinguishable from it, fuel at none / best / r*, and "
            f"the lost share (target ≤ {100 * LOST_SHARE_TARGET:g} %)."
        ),
    )
    parser.add_argument("--quick", action="store_true", help="short grid (0,5,10,20,40,80 s), 3 seeds")
    parser.add_argument(
        "--case", dest="cases", action="append", metavar="NAME", help="run only this case (repeatable)"
    )
    parser.add_argument("--seeds", type=int, metavar="N", help="seeds 0..N-1 (default 5, 3 with --quick)")
    options.add_set_option(parser, "parameter added to every case (repeatable), e.g. powertrain=electric")
    options.add_workers_options(parser)
    output = parser.add_mutually_exclusive_group()
    output.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    output.add_argument("--markdown", action="store_true", help="print the Markdown page")
    parser.add_argument("--out", metavar="DIR", help="keep the runs and write validation.json/.md here")
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.add_argument(
        "--report",
        action="store_true",
        help="run nothing: rebuild the pages of the validation saved in --out",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from platoonopt.experiments.validate_report import markdown

    if args.report:
        from platoonopt.errors import ConfigError
        from platoonopt.experiments.validate_report import report

        if args.out is None:
            raise ConfigError("--report", "needs --out, the folder of a saved validation")
        result = report(args.out)
    else:
        result = _validate(args)
    if args.json:
        print(result.to_json())
    elif args.markdown:
        print(markdown(result), end="")
    else:
        print(result.table().to_string(index=False, float_format=lambda v: f"{v:.2f}"))
        if args.out is not None:
            print(f"saved to {args.out}")
    sys.stdout.flush()
    return 0


def _validate(args: argparse.Namespace) -> Any:
    from platoonopt.experiments.validate import validate
    from platoonopt.params import parse_set_options

    return validate(
        quick=args.quick,
        cases=args.cases,
        seeds=args.seeds,
        overrides=dict(parse_set_options(args.overrides)),
        workers=options.workers(args),
        dask_address=args.dask,
        out=args.out,
        progress=not args.quiet,
    )


__all__ = ["register", "run"]
