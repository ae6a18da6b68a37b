"""``platoonopt run SCENARIO``: simulate a scenario in closed loop under a controller.

A thin layer over :func:`platoonopt.sumo.executor.run`. Prints a readable summary (or, with
``--json``, one JSON object: scenario, controller, seed, every summary metric at the top level and
the parameters under ``params``); ``--out DIR`` also saves the result tables (Parquet) and
``summary.json``. Progress goes to stderr as one updating line unless ``--quiet``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from platoonopt.cli import options
from platoonopt.errors import ConfigError, check_output_folder, check_range
from platoonopt.params import BOUNDS

#: Summary lines of the readable output: (key, label, format).
_LINES: tuple[tuple[str, str, str], ...] = (
    ("total_fuel_g", "total fuel", "{:.1f} g"),
    ("fuel_d1_g", "  in coordination zones (D1)", "{:.1f} g"),
    ("fuel_d2_g", "  in cruising zones (D2)", "{:.1f} g"),
    ("delta_f1_g", "ΔF1 vs uncoordinated", "{:+.1f} g"),
    ("delta_f2_g", "ΔF2 vs uncoordinated", "{:+.1f} g"),
    ("delta_total_g", "Δtotal vs uncoordinated", "{:+.1f} g"),
    ("platoons_formed", "platoons formed", "{}"),
    ("platoon_size_mean", "mean platoon size", "{:.2f}"),
    ("platooned_km", "platooned distance", "{:.2f} km"),
    ("mean_travel_time_s", "mean travel time", "{:.1f} s"),
    ("collisions", "collisions", "{}"),
    ("teleports", "teleports", "{}"),
    ("emergency_brakes", "emergency brakes", "{}"),
    ("vehicles", "vehicles (CAVs)", "{}"),
    ("sim_time_s", "simulated", "{:.0f} s"),
    ("wall_time_s", "wall time", "{:.2f} s"),
)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "run",
        help="simulate a scenario in closed loop under a controller",
        description="Simulate a scenario (shipped name or .toml path) in SUMO under a controller.",
    )
    options.add_scenario_argument(parser)
    parser.add_argument(
        "--controller",
        default="none",
        metavar="NAME",
        help="none (default), threshold, or another registered one",
    )
    parser.add_argument(
        "--threshold-s",
        default=None,
        metavar="R",
        help="headway threshold r (s) at every junction, or 'auto': each junction's closed-loop optimum "
        "(with --controller threshold-size: its thresholds by platoon position)",
    )
    options.add_set_option(parser)
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="controller_params",
        help="keyword argument of the controller (repeatable), e.g. late_join_s=10 for mpc",
    )
    parser.add_argument(
        "--seed", type=options.seed, default=0, help="seed of the demand and of SUMO (default 0)"
    )
    parser.add_argument("--out", type=Path, default=None, metavar="DIR", help="save the result tables here")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    parser.add_argument(
        "--baseline", action="store_true", help="also run the uncoordinated twin and report ΔF1/ΔF2"
    )
    parser.add_argument("--gui", action="store_true", help="watch the run in sumo-gui (slow)")
    parser.add_argument("--gui-junction", metavar="J", help="with --gui: centre the view on junction J")
    parser.add_argument(
        "--screenshot-at",
        type=float,
        metavar="T",
        help="with --screenshot: save the view at simulated time T (s)",
    )
    parser.add_argument(
        "--screenshot", type=Path, metavar="FILE.png", help="save the sumo-gui view, then end"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from platoonopt.params import parse_set_options
    from platoonopt.scenario.spec import load_scenario
    from platoonopt.sumo.executor import run as run_scenario

    if args.seed < 0:
        raise ConfigError("--seed", f"must be a non-negative integer, got {args.seed}")
    if args.out is not None:
        check_output_folder("--out", args.out)
    overrides: dict[str, object] = dict(parse_set_options(args.overrides))
    scenario = load_scenario(args.scenario)
    if args.threshold_s is not None:
        r = _threshold_option(args.threshold_s)
        # the size-aware rule's "auto" is its thresholds by platoon position
        key = "threshold_s_by_size" if r == "auto" and args.controller == "threshold-size" else "threshold_s"
        overrides[key] = r
        for jid in scenario.junction_ids:
            overrides[f"{key}.{jid}"] = r
    scenario = scenario.with_overrides(overrides)
    controller_params = _controller_params(args.controller, args.controller_params)
    result = run_scenario(
        scenario,
        args.controller,
        controller_params=controller_params or None,
        seed=args.seed,
        baseline=args.baseline,
        progress=not args.quiet,
        gui=_gui_options(args),
    )
    saved = result.save(args.out) if args.out is not None else None
    if args.json:
        payload = result.to_json_dict()
        out = {"scenario": payload["scenario"], "controller": payload["controller"], "seed": payload["seed"]}
        out.update(payload["summary"])
        out["params"] = payload["params"]
        if saved is not None:
            out["out"] = str(saved)
        print(json.dumps(out, indent=2))
    else:
        print(format_summary(result.scenario, result.controller, result.seed, result.summary))
        if saved is not None:
            print(f"saved to {saved}")
    sys.stdout.flush()
    return 0


def format_summary(scenario: str, controller: str, seed: int, summary: dict[str, Any]) -> str:
    """The readable summary printed by ``platoonopt run``."""
    lines = [f"{scenario} · controller {controller} · seed {seed}"]
    width = max(len(label) for _, label, _ in _LINES)
    for key, label, fmt in _LINES:
        value = summary.get(key)
        if value is None:
            continue
        if key == "vehicles":
            text = f"{value} ({summary.get('cavs', 0)})"
        else:
            text = fmt.format(value)
        lines.append(f"  {label:<{width}}  {text}")
    return "\n".join(lines)


def _threshold_option(raw: str) -> float | str:
    """``--threshold-s``: a number of seconds in the allowed range, or ``auto``."""
    from platoonopt.scenario.thresholds import AUTO

    if raw.strip().lower() == AUTO:
        return AUTO
    b = BOUNDS["threshold_s"]
    try:
        value = float(raw)
    except ValueError:
        raise ConfigError(
            "--threshold-s", f"expected seconds in [{b.lo:g}, {b.hi:g}] or 'auto', got {raw!r}"
        ) from None
    return check_range("--threshold-s", value, b.lo, b.hi)


def _controller_params(controller: str, items: list[str]) -> dict[str, object]:
    """``KEY=VALUE`` items as controller keyword arguments, checked by building the controller once."""
    from platoonopt.controllers.base import check_controller_params
    from platoonopt.params import parse_set_options
    from platoonopt.sweep.plan import parse_literal

    params = {k: parse_literal(v) for k, v in parse_set_options(items, "--param").items()}
    if params:
        check_controller_params(controller, params, "--param")
    return params


def _gui_options(args: argparse.Namespace) -> Any:
    """``--gui`` and its view options (``--screenshot`` implies ``--gui``)."""
    from platoonopt.sumo.gui import GuiOptions

    wants_view = (
        args.gui_junction is not None or args.screenshot is not None or args.screenshot_at is not None
    )
    if not (args.gui or wants_view):
        return False
    if args.screenshot is not None:
        check_output_folder("--screenshot", args.screenshot.parent)
    return GuiOptions(
        junction_id=args.gui_junction, screenshot_at_s=args.screenshot_at, screenshot_file=args.screenshot
    )
