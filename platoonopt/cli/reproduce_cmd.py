"""``platoonopt reproduce``: the paper's experiments, figures and a findings report."""

from __future__ import annotations

import argparse

from platoonopt.cli.options import add_workers_options, html_file, workers


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reproduce",
        help="rerun the paper's experiments (Figs. 3-6) and write figures and a findings report",
        description=(
            "Run the paper's evaluation (Fig. 3, 4a, 4b, 5, 6; at least 3 seeds each) as resumable sweeps "
            "under OUT/sweeps/, draw each figure as OUT/<fig>.png and .svg, and write OUT/report.md: each "
            "finding of the paper, ours beside it, and whether it reproduced. --quick finishes in about 10 "
            "minutes on 2 cores; the full run states its expected time before it starts."
        ),
    )
    parser.add_argument("--quick", action="store_true", help="fewer points and shorter simulations")
    add_workers_options(parser)
    parser.add_argument("--seeds", type=int, default=3, metavar="N", help="seeds per point (at least 3)")
    parser.add_argument(
        "--only",
        metavar="FIGS",
        help="comma-separated subset: fig3,fig4a,fig4b,fig5,fig6; or 'electric' alone: the electric-truck "
        "study (SUMO's drafting physics, D2 = 500-5000 m and I-210, r = 0-80 s and r*, 120 runs)",
    )
    parser.add_argument("--estimate", action="store_true", help="only print the expected wall time")
    parser.add_argument("--html", metavar="FILE.html", help="also write the findings and figures as one page")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (reused to resume)")
    parser.set_defaults(func=handle)


def handle(args: argparse.Namespace) -> int:
    from platoonopt.errors import check_output_folder
    from platoonopt.experiments.reproduce import estimate_reproduction, reproduce

    only = _only(args.only)
    check_output_folder("--out", args.out)
    if only is not None and ELECTRIC in only:
        return _electric(args, only)
    html_path = html_file(args.html)
    if args.estimate:
        estimate_reproduction(args.out, quick=args.quick, workers=workers(args), seeds=args.seeds, only=only)
        return 0
    result = reproduce(
        args.out,
        quick=args.quick,
        workers=workers(args),
        dask=args.dask,
        seeds=args.seeds,
        only=only,
        progress=not args.quiet,
    )
    if html_path is not None:
        from platoonopt.files import atomic_write_text
        from platoonopt.plots.html import reproduction_page

        atomic_write_text(html_path, reproduction_page(result))
    for f in result.findings:
        print(f"[{f.verdict:>6}] {f.figure}: {f.claim}")
    print(result.report_path)
    return 0


ELECTRIC = "electric"


def _electric(args: argparse.Namespace, only: list[str]) -> int:
    """``--only electric``: the electric-truck study (:mod:`platoonopt.experiments.electric`)."""
    from platoonopt.errors import ConfigError
    from platoonopt.experiments.electric import run_study

    if len(only) > 1:
        raise ConfigError("--only", "electric runs alone, not with figure names")
    for flag, given in (("--quick", args.quick), ("--estimate", args.estimate), ("--html", args.html)):
        if given:
            raise ConfigError(flag, "not available with --only electric (the study has one size)")
    result = run_study(
        args.out, seeds=args.seeds, workers=workers(args), dask=args.dask, progress=not args.quiet
    )
    for f in result.findings:
        print(f"[{f.verdict:>12}] {f.figure}: {f.claim}")
    print(result.report_path)
    return 0


def _only(raw: str | None) -> list[str] | None:
    """``--only fig3,fig5``: the named figures; an empty list or an empty name is an error."""
    from platoonopt.errors import ConfigError

    if raw is None:
        return None
    names = [k.strip() for k in raw.split(",")]
    if not any(names) or not all(names):
        raise ConfigError("--only", f"expected comma-separated figure names (fig3,fig4a,...), got {raw!r}")
    return names
