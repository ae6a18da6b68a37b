"""``platoonopt threshold``: the analytic ΔF1/ΔF2/ΔTC over headways and the optimal threshold r*.

A thin layer over :mod:`platoonopt.analysis.threshold`; with ``--scenario`` (and ``--set``) over
:func:`platoonopt.scenario.thresholds.scenario_thresholds` instead: every junction's closed-loop
threshold (``{"junctions": {"J1": {"optimal_threshold_s": ..., "case": ...}}}`` with ``--json``).
Options are validated here under their own names, the table and r* come from
:func:`platoonopt.analysis.threshold_table` and :func:`platoonopt.analysis.optimal_threshold`.
``--json`` prints one object; ``--plot`` writes a figure atomically. ``--powertrain electric`` (or
``--set powertrain=electric`` with ``--scenario``) prices the electric truck's battery energy instead of
fuel: every ``_g`` key is then ``_wh`` and the output says ``"cost_unit": "Wh"``.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from platoonopt.cli import options
from platoonopt.errors import ConfigError, check_range, describe_range
from platoonopt.files import jsonable
from platoonopt.params import BOUNDS, DEFAULT_POWERTRAIN, MPH_TO_MPS, POWERTRAINS, RunParams

_DEFAULTS = RunParams()
DEFAULT_EMISSION_CLASS = "HBEFA3/HDV_D_EU6"

#: option -> (lo, hi, lo_open, hi_open)
_RANGES: dict[str, tuple[float, float, bool, bool]] = {
    "--d1-m": (BOUNDS["d1_m"].lo, BOUNDS["d1_m"].hi, True, False),
    "--d2-m": (BOUNDS["d2_m"].lo, BOUNDS["d2_m"].hi, True, False),
    "--v0-mps": (BOUNDS["v0_mps"].lo, BOUNDS["v0_mps"].hi, True, False),
    "--v-cap-mps": (BOUNDS["v_cap_mps"].lo, BOUNDS["v_cap_mps"].hi, True, False),
    "--eta": (0.0, 1.0, False, True),
    "--accel-mps2": (BOUNDS["accel_mps2"].lo, BOUNDS["accel_mps2"].hi, True, False),
    "--decel-mps2": (BOUNDS["decel_mps2"].lo, BOUNDS["decel_mps2"].hi, True, False),
    "--arrival-rate-vph": (0.0, 36000.0, True, False),
    "--gap-s": (BOUNDS["platoon_gap_s"].lo, BOUNDS["platoon_gap_s"].hi, False, False),
    "--max-platoon-size": (2, BOUNDS["max_platoon_size"].hi, False, False),
    "--grid-step-s": (0.01, 60.0, False, False),
}


def _number(option: str, *, integer: bool = False) -> Any:
    """An argparse ``type`` that parses a number and, if it cannot, names the allowed range."""
    lo, hi, lo_open, hi_open = _RANGES[option]
    kind = "an integer" if integer else "a number"

    def parse(raw: str) -> float | int:
        try:
            value = float(raw)
            if integer:
                if not math.isfinite(value) or value != int(value):
                    raise ValueError(raw)
                return int(value)
            return value
        except ValueError:
            allowed = describe_range(lo, hi, lo_open, hi_open)
            raise argparse.ArgumentTypeError(f"expected {kind} in {allowed}, got {raw!r}") from None

    return parse


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "threshold",
        help="analytic fuel trade-off over headways and the optimal threshold r*",
        description=(
            "Tabulate ΔF1 (coordination zone), ΔF2 = −ηθD2 (cruising) and ΔTC = ΔF1 + ΔF2 in grams over a "
            "headway grid, and find the threshold r* below which coordinating a follower saves fuel. "
            "'paper' is the paper's printed ΔF1 (constant speeds, c0 dropped); 'complete' integrates SUMO's "
            "full fuel rate over the accelerate/cruise/slow-down profile the threshold controller drives."
        ),
    )
    parser.add_argument(
        "--emission-class",
        default=None,
        help=f"SUMO HBEFA3 class of the trucks (default {DEFAULT_EMISSION_CLASS})",
    )
    parser.add_argument(
        "--powertrain",
        choices=POWERTRAINS,
        default=DEFAULT_POWERTRAIN,
        help="hbefa: diesel fuel of --emission-class (g); electric: the electric truck's battery energy "
        "(Wh), the platoon saving from its drag reduction at the settled CACC gap (η not used)",
    )
    parser.add_argument(
        "--d1-m", type=_number("--d1-m"), default=_DEFAULTS.d1_m, help="coordination radius D1 (m)"
    )
    parser.add_argument(
        "--d2-m", type=_number("--d2-m"), default=_DEFAULTS.d2_m, help="cruising distance D2 (m)"
    )
    parser.add_argument(
        "--v0-mps",
        type=_number("--v0-mps"),
        default=_DEFAULTS.v0_mps,
        help=f"cruise speed V0 (m/s, default {_DEFAULTS.v0_mps:.4f} = 30 mph)",
    )
    parser.add_argument(
        "--v-cap-mps",
        type=_number("--v-cap-mps"),
        default=40 * MPH_TO_MPS,
        help=f"catch-up speed cap V̂f (m/s, default {40 * MPH_TO_MPS:.4f} = 40 mph)",
    )
    parser.add_argument(
        "--eta",
        type=_number("--eta"),
        default=0.1,
        help="fraction of fuel a trailing truck saves, in [0, 1) (default 0.1)",
    )
    parser.add_argument(
        "--variant", choices=("paper", "complete"), default="complete", help="ΔF1 model (default complete)"
    )
    parser.add_argument(
        "--accel-mps2",
        type=_number("--accel-mps2"),
        default=_DEFAULTS.accel_mps2,
        help=f"catch-up acceleration (complete variant; default {_DEFAULTS.accel_mps2:g})",
    )
    parser.add_argument(
        "--decel-mps2",
        type=_number("--decel-mps2"),
        default=_DEFAULTS.decel_mps2,
        help=f"deceleration back to V0 (complete variant; default {_DEFAULTS.decel_mps2:g})",
    )
    parser.add_argument(
        "--arrival-rate-vph",
        type=_number("--arrival-rate-vph"),
        default=None,
        help="CAV arrivals per hour at the junction: minimize expected fuel per vehicle "
        "with Poisson arrivals and chained platoons instead of the pair break-even",
    )
    parser.add_argument(
        "--gap-s",
        type=_number("--gap-s"),
        default=0.0,
        help="arrival spacing behind the leader (complete variant; default 0, "
        f"simulations use platoon_gap_s = {_DEFAULTS.platoon_gap_s:g})",
    )
    parser.add_argument(
        "--max-platoon-size",
        type=_number("--max-platoon-size", integer=True),
        default=_DEFAULTS.max_platoon_size,
        help=f"largest platoon in the Poisson mode (default {_DEFAULTS.max_platoon_size})",
    )
    parser.add_argument(
        "--grid-step-s",
        type=_number("--grid-step-s"),
        default=1.0,
        help="headway step of the table (s, in [0.01, 60], default 1)",
    )
    parser.add_argument(
        "--scenario",
        default=None,
        metavar="SCENARIO",
        help="instead: every junction's closed-loop threshold from this scenario's built geometry and "
        f"demand ({options.SCENARIO_HELP}); takes --set, ignores the pair options above",
    )
    options.add_set_option(parser, "parameter of --scenario (repeatable), e.g. d2_m=5000")
    parser.add_argument(
        "--by-size",
        action="store_true",
        help="with --scenario: also each junction's thresholds by platoon position r(1), r(2), ... "
        "(threshold_s_by_size=auto of --controller threshold-size)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    parser.add_argument("--plot", metavar="FILE.png", default=None, help="also draw ΔTC(h) to this file")
    parser.set_defaults(func=run)


def _run_scenario(args: argparse.Namespace) -> int:
    """``--scenario``: the closed-loop threshold of every junction of a scenario."""
    from platoonopt.params import parse_set_options
    from platoonopt.scenario.spec import load_scenario
    from platoonopt.scenario.thresholds import scenario_thresholds

    if args.plot is not None:
        raise ConfigError("--plot", "draws the pair table; it does not combine with --scenario")
    scenario = load_scenario(args.scenario, parse_set_options(args.overrides))
    result = scenario_thresholds(scenario, by_size=args.by_size)
    if args.json:
        print(json.dumps(jsonable(result.as_dict()), indent=2, allow_nan=False))
        return 0
    print(f"Closed-loop thresholds: {result.scenario}, {result.emission_class}")
    for jid, j in result.junctions.items():
        print(
            f"  {jid}: r = {j.optimal_threshold_s:.2f} s ({j.case}); D1 {j.d1_m:.0f} m, D2 {j.d2_m:.0f} m, "
            f"{j.truck_rate_vph:.0f} trucks/h, "
            f"{j.expected_cost_g_per_truck:+.2f} {result.cost_unit} per truck"
        )
        if j.expected_cost_g_per_truck_by_size is not None:
            table = ", ".join(f"{r:.2f}" for r in j.thresholds_s_by_size) or "-"
            print(
                f"      by position r(1..): {table} s; {j.expected_cost_g_per_truck_by_size:+.2f} g per truck"
            )
    return 0


def _validate(args: argparse.Namespace) -> dict[str, float]:
    values: dict[str, float] = {}
    for option, (lo, hi, lo_open, hi_open) in _RANGES.items():
        raw = getattr(args, option[2:].replace("-", "_"))
        if raw is None:
            continue
        values[option] = check_range(option, raw, lo, hi, lo_open=lo_open, hi_open=hi_open)
    v0, cap = values["--v0-mps"], values["--v-cap-mps"]
    if cap <= v0:
        allowed = describe_range(v0, _RANGES["--v-cap-mps"][1], True, False)
        raise ConfigError("--v-cap-mps", f"{cap:g} is outside the allowed range {allowed} (above --v0-mps)")
    return values


def _fuel_model(emission_class: str | None, powertrain: str):  # noqa: ANN202 - a CostModel, imported lazily
    from platoonopt.fuel import FuelModel, known_classes_hint

    if powertrain == "electric":
        if emission_class is not None:
            raise ConfigError(
                "--emission-class", "sets the HBEFA class; it does not combine with --powertrain electric"
            )
        from platoonopt.scenario.drafting import cost_model

        return cost_model(RunParams(powertrain="electric"))
    emission_class = DEFAULT_EMISSION_CLASS if emission_class is None else emission_class
    try:
        return FuelModel.from_sumo(emission_class)
    except ConfigError:
        message = f"{emission_class!r} is not a SUMO HBEFA3 or HBEFA4 class; {known_classes_hint()}"
        raise ConfigError("--emission-class", message) from None


def run(args: argparse.Namespace) -> int:
    from platoonopt.analysis.threshold import optimal_threshold, threshold_table

    if args.scenario is not None:
        return _run_scenario(args)
    if args.overrides:
        raise ConfigError("--set", "sets parameters of --scenario; give a scenario or use the pair options")
    if args.by_size:
        raise ConfigError(
            "--by-size", "gives the thresholds by platoon position of --scenario; give a scenario"
        )
    values = _validate(args)
    if args.plot is not None:
        from platoonopt.plots.save import check_figure_path

        check_figure_path(args.plot)
    fm = _fuel_model(args.emission_class, args.powertrain)
    if args.variant == "paper" and fm.cost_unit != "g":
        raise ConfigError(
            "--variant",
            "'paper' is the HBEFA3 polynomial's printed ΔF1; use complete with --powertrain electric",
        )
    common = dict(
        fuel_model=fm,
        d1_m=values["--d1-m"],
        d2_m=values["--d2-m"],
        v0_mps=values["--v0-mps"],
        v_cap_mps=values["--v-cap-mps"],
        eta=values["--eta"],
        variant=args.variant,
        accel_mps2=values["--accel-mps2"],
        decel_mps2=values["--decel-mps2"],
        gap_s=values["--gap-s"],
    )
    result = optimal_threshold(
        **common,
        arrival_rate_vph=values.get("--arrival-rate-vph"),
        max_platoon_size=int(values["--max-platoon-size"]),
    )
    table_kw = {
        k: v
        for k, v in common.items()
        if k not in ("fuel_model", "d1_m", "d2_m", "v0_mps", "v_cap_mps", "eta")
    }
    pos = (fm, common["d1_m"], common["d2_m"], common["v0_mps"], common["v_cap_mps"], common["eta"])
    table = threshold_table(
        _grid(result, values["--grid-step-s"], common["d1_m"] / common["v0_mps"]), *pos, **table_kw
    )
    if args.plot is not None:
        from platoonopt.plots.save import save_figure
        from platoonopt.plots.threshold import plot_threshold

        top = min(max(result.h_max_s, result.feasible_headway_s) * 1.25, common["d1_m"] / common["v0_mps"])
        dense = threshold_table(np.linspace(0.0, top * (1 - 1e-9), 801), *pos, **table_kw)
        save_figure(plot_threshold(dense, result), args.plot, option="--plot")
    if args.json:
        out = {
            **result.as_dict(),
            "grid_step_s": values["--grid-step-s"],
            "plot": args.plot,
            "table": table.to_dict(orient="records"),
        }
        if fm.cost_unit != "g":
            from platoonopt.consumption import in_cost_unit

            out = {**in_cost_unit(out, fm.cost_unit), "cost_unit": fm.cost_unit, "platoon_gap_m": fm.gap_m}
        print(json.dumps(jsonable(out), indent=2, allow_nan=False))
    else:
        print(_render(result, table, fm.cost_unit))
    return 0


def _grid(result: Any, step_s: float, t0_s: float) -> np.ndarray:
    """0, step, ... a couple of steps past the last meeting headway, never at or past D1/V0."""
    top = max(result.h_max_s, result.feasible_headway_s)
    n = int(math.ceil(top / step_s)) + 2
    h = np.arange(n + 1) * step_s
    return h[h < t0_s]


_CASES = {
    "interior": "coordinating pays below r and costs fuel above it",
    "never": "coordinating never saves fuel: do not coordinate",
    "always": "coordinating saves fuel for every headway that can still meet",
}


def _render(result: Any, table: Any, unit: str = "g") -> str:
    p = result.inputs
    what = "Fuel" if unit == "g" else "Battery energy"
    u = unit.lower()
    lines = [
        f"{what} increments of coordinating a follower: {p['emission_class']}, variant {result.variant}",
        f"D1 {p['d1_m']:g} m, D2 {p['d2_m']:g} m, V0 {p['v0_mps']:.4g} m/s, V̂f {p['v_cap_mps']:.4g} m/s, "
        f"η {p['eta']:g}, a {p['accel_mps2']:g} m/s², b {p['decel_mps2']:g} m/s², gap {p['gap_s']:g} s",
        "",
        f"{'headway_s':>9}  {'V_f_mps':>8}  {'meets':>5}  {'ΔF1_' + u:>9}  {'ΔF2_' + u:>9}  {'ΔTC_' + u:>9}",
    ]
    for row in table.itertuples(index=False):
        meets = "yes" if row.meets else "no"
        lines.append(
            f"{row.headway_s:9.2f}  {row.catch_up_speed_mps:8.3f}  {meets:>5}  "
            f"{row.delta_f1_g:9.3f}  {row.delta_f2_g:9.3f}  {row.delta_tc_g:9.3f}"
        )
    lines += [
        "",
        f"h_max (paper, D1/V0 - D1/V̂f) = {result.h_max_s:.3f} s; "
        f"largest meeting headway ({result.variant}) = {result.feasible_headway_s:.3f} s",
        f"break-even r* = {result.break_even_s:.3f} s "
        f"({result.break_even_case}: {_CASES[result.break_even_case]})",
    ]
    if result.arrival_rate_vph is not None:
        lines.append(
            f"Poisson arrivals {result.arrival_rate_vph:g} CAV/h, platoons up to {p['max_platoon_size']}: "
            f"optimal r = {result.optimal_threshold_s:.3f} s ({result.case}), "
            f"expected ΔTC {result.expected_cost_g_per_vehicle:.3f} {unit} per vehicle"
        )
    return "\n".join(lines)
