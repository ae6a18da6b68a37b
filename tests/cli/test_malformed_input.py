"""A corpus of malformed input across every subcommand: each case exits 2 with one line naming the
field, no traceback, and leaves nothing behind.

Cases are built from families (every numeric option and ``--set`` key with values outside its
range or not numbers at all, grids, seeds, controller parameters, scenario files, network and O-D
files, result folders, output paths) and run in-process through :func:`platoonopt.cli.main`.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from platoonopt.cli import main
from platoonopt.params import BOUNDS
from tests.helpers import EXAMPLES

BAD_NUMBERS = ("nan", "abc", "", "1e400", "-1e9")
SCENARIO = "single-junction"


@dataclass(frozen=True)
class Case:
    """``argv`` (``{tmp}`` is the case's own folder), the texts (``a|b``) of which the error must name
    one, and the files to make first."""

    argv: tuple[str, ...]
    names: str
    setup: Callable[[Path], None] | None = field(default=None, compare=False)


def _set_cases() -> list[Case]:
    cases = []
    for command in ("build", "run", "compare", "sweep"):
        for key, bound in BOUNDS.items():
            values = list(BAD_NUMBERS)
            if bound.hi is not None:
                values.append(f"{bound.hi * 10 + 1:g}")
            for value in values:
                argv = (command, SCENARIO, "--set", f"{key}={value}", "--out", "{tmp}/out")
                cases.append(Case(argv, key))
        for value in ("", "NOPE/NO_CLASS", "HBEFA3/"):
            cases.append(
                Case(
                    (command, SCENARIO, "--set", f"cav_emission_class={value}", "--out", "{tmp}/out"),
                    "cav_emission_class",
                )
            )
        for item in (
            "oops",
            "=5",
            "no_such_key=1",
            "threshold_s.J99=5",
            "threshold_s.J1=-3",
            "d1_m",
            "threshold_s_by_size=5,x",
            "threshold_s_by_size=30,-1",
            "threshold_s_by_size.J99=5",
            "threshold_s_by_size.J1=" + ",".join(["5"] * 50),
        ):
            cases.append(
                Case(
                    (command, SCENARIO, "--set", item, "--out", "{tmp}/out"),
                    f"set|{item.split('=')[0] or 'set'}",
                )
            )
    return cases


def _option_cases() -> list[Case]:
    cases = []
    threshold_options = (
        "--d1-m",
        "--d2-m",
        "--v0-mps",
        "--v-cap-mps",
        "--eta",
        "--accel-mps2",
        "--decel-mps2",
        "--arrival-rate-vph",
        "--gap-s",
        "--max-platoon-size",
        "--grid-step-s",
    )
    for option in threshold_options:
        for value in (*BAD_NUMBERS, "-5"):
            cases.append(Case(("threshold", option, value), option.lstrip("-").replace("-", "_")[:6]))
    cases += [
        Case(("threshold", "--emission-class", "HBEFA3/NOPE"), "emission"),
        Case(("threshold", "--emission-class", ""), "emission"),
        Case(("threshold", "--variant", "exact"), "variant"),
        Case(("threshold", "--plot", "{tmp}/tc.xyz"), "plot"),
        Case(("threshold", "--plot", "{tmp}/afile/tc.png"), "plot", _write("afile", "occupied")),
    ]
    for command, option in (
        ("build", "--seed"),
        ("run", "--seed"),
        ("compare", "--seeds"),
        ("sweep", "--seeds"),
        ("reproduce", "--seeds"),
    ):
        for value in ("-1", "abc", "", "1.5", "1e99", "0" if option == "--seeds" else "99999999999"):
            argv = (
                (command,)
                + ((SCENARIO,) if command != "reproduce" else ())
                + (option, value, "--out", "{tmp}/out")
            )
            cases.append(Case(argv, "seed"))
    for command in ("compare", "sweep", "reproduce"):
        for value in ("0", "-2", "abc", "", "1.5"):
            argv = (
                (command,)
                + ((SCENARIO,) if command != "reproduce" else ())
                + ("--workers", value, "--out", "{tmp}/out")
            )
            cases.append(Case(argv, "workers"))
        argv = (
            (command,)
            + ((SCENARIO,) if command != "reproduce" else ())
            + ("--dask", "", "--out", "{tmp}/out")
        )
        cases.append(Case(argv, "dask"))
    for value in ("", "a,b", "-5", "5,,10", "nan", "5,5"):
        cases.append(Case(("compare", SCENARIO, "--grid-s", value, "--out", "{tmp}/out"), "grid"))
    for value in ("", "0", "-10", "abc", "nan"):
        cases.append(Case(("compare", SCENARIO, "--duration-s", value, "--out", "{tmp}/out"), "duration"))
    cases.append(Case(("compare", SCENARIO, "--variant", "exact", "--out", "{tmp}/out"), "variant"))
    for value in ("-1", "abc", "", "nan"):
        cases.append(Case(("run", SCENARIO, "--threshold-s", value, "--out", "{tmp}/out"), "threshold"))
    for value in ("nonesuch", ""):
        cases.append(Case(("run", SCENARIO, "--controller", value, "--out", "{tmp}/out"), "controller"))
        cases.append(Case(("sweep", SCENARIO, "--controller", value, "--out", "{tmp}/out"), "controller"))
    for param in (
        "late_jon_s=3",
        "late_join_s=-3",
        "late_join_s",
        "=3",
        "hard_braking=maybe",
        "hard_braking=",
        "chase_beyond_platoon=2",
        "n_steps=abc",
        "n_steps=1",
        "jerk_mps3=0",
    ):
        for command in ("run", "sweep"):
            argv = (command, SCENARIO, "--controller", "mpc", "--param", param, "--out", "{tmp}/out")
            cases.append(Case(argv, f"param|{param.split('=')[0] or 'param'}"))
    for grid in (
        "",
        "threshold_s=",
        "=1",
        "no_such_key=1",
        "threshold_s=a:b:c",
        "threshold_s=5:1:1",
        "threshold_s=0:10",
        "threshold_s=1,,2",
        "threshold_s=1,1",
        "threshold_s=-5",
        "controller=nonesuch",
    ):
        cases.append(
            Case(
                ("sweep", SCENARIO, "--grid", grid, "--out", "{tmp}/out"),
                f"grid|{grid.split('=')[0] or 'grid'}",
            )
        )
    for only in ("", "fig9", ",", "fig3,,fig4"):
        cases.append(Case(("reproduce", "--only", only, "--out", "{tmp}/out"), "only"))
    for command in ("build", "run", "compare", "sweep", "threshold"):
        if command != "threshold":
            cases.append(Case((command, "no-such-scenario", "--out", "{tmp}/out"), "scenario"))
    return cases


def _write(rel: str, text: str | bytes) -> Callable[[Path], None]:
    def setup(tmp: Path) -> None:
        path = tmp / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text)

    return setup


def _scenario_file_cases() -> list[Case]:
    base = (EXAMPLES / "custom-network" / "custom.toml").read_text()
    net = (EXAMPLES / "custom-network" / "custom.net.xml").read_text()

    def scenario(text: str, extra: dict[str, str] | None = None) -> Callable[[Path], None]:
        def setup(tmp: Path) -> None:
            (tmp / "s").mkdir(parents=True, exist_ok=True)
            (tmp / "s" / "custom.net.xml").write_text(net)
            (tmp / "s" / "scen.toml").write_text(text)
            for name, content in (extra or {}).items():
                (tmp / "s" / name).write_text(content)

        return setup

    variants = {
        "not toml": "this is = = not toml [",
        "unknown top-level key": base + "\ncolour = 'red'\n",
        "unknown param": base.replace("[params]", "[params]\nd3_m = 5.0"),
        "param of wrong type": base.replace("d1_m = 1000.0", "d1_m = 'far'"),
        "param out of range": base.replace("d1_m = 1000.0", "d1_m = -1000.0"),
        "missing net file": base.replace('net_file = "custom.net.xml"', 'net_file = "nope.net.xml"'),
        "no junctions": base.split("[[junctions]]")[0] + "[[flows]]" + base.split("[[flows]]", 1)[1],
        "unknown edge": base.replace('main_edge = "main3"', 'main_edge = "nowhere"'),
        "ramp equals main": base.replace('ramp_edge = "ramp2"', 'ramp_edge = "main3"'),
        "negative flow": base.replace("vph = 1800.0", "vph = -1800.0"),
        "flow of wrong type": base.replace("vph = 1800.0", "vph = 'lots'"),
        "flow from unknown edge": base.replace('from = "in_main"', 'from = "atlantis"'),
        "speed limit string": base.replace("speed_limit_mps = 29.06", "speed_limit_mps = 'fast'"),
        "speed limit zero": base.replace("speed_limit_mps = 29.06", "speed_limit_mps = 0"),
        "duplicate junction": base.replace(
            "[[flows]]",
            '[[junctions]]\nid = "J1"\nmain_edge = "main3"\nramp_edge = "ramp2"\n'
            'merge_edge = "merge"\n\n[[flows]]',
            1,
        ),
        "empty file": "",
    }
    cases = []
    for text in variants.values():
        for command in ("build", "run"):
            cases.append(Case((command, "{tmp}/s/scen.toml", "--out", "{tmp}/out"), "", scenario(text)))
    bad_nets = {"empty net": "", "not xml": "<net><edge", "not a net": "<routes/>"}
    for text in bad_nets.values():

        def setup(tmp: Path, text: str = text) -> None:
            (tmp / "s").mkdir(parents=True, exist_ok=True)
            (tmp / "s" / "custom.net.xml").write_text(text)
            (tmp / "s" / "scen.toml").write_text(base)

        cases.append(Case(("build", "{tmp}/s/scen.toml", "--out", "{tmp}/out"), "", setup))
    return cases


def _results_cases() -> list[Case]:
    good_header = "run_id,scenario,controller,seed,status,error,threshold_s,total_fuel_g\n"
    folders = {
        "empty csv": _write("res/results.csv", ""),
        "header only": _write("res/results.csv", good_header),
        "binary csv": _write("res/results.csv", b"\x00\xff\xfe" * 50),
        "corrupt parquet": _write("res/results.parquet", b"PAR1" + b"\x01" * 64),
        "truncated parquet": _write("res/results.parquet", b"PAR1"),
        "empty folder": lambda tmp: (tmp / "res").mkdir(parents=True),
        "wrong extension": _write("res.txt", "a,b\n1,2\n"),
    }
    cases = [
        Case(
            (
                "plot",
                "{tmp}/res" if "extension" not in k else "{tmp}/res.txt",
                "--x",
                "threshold_s",
                "--y",
                "total_fuel_g",
                "--out",
                "{tmp}/out.png",
            ),
            "RESULTS",
            s,
        )
        for k, s in folders.items()
    ]
    cases.append(Case(("plot", "{tmp}/nowhere", "--x", "threshold_s", "--y", "total_fuel_g"), "RESULTS"))
    table = _write("res/results.csv", good_header + "a,single-junction,threshold,0,ok,,5,100\n")
    for args, names in (
        (("--x", "nope", "--y", "total_fuel_g"), "--x"),
        (("--x", "threshold_s", "--y", "nope"), "--y"),
        (("--x", "threshold_s", "--y", "total_fuel_g", "--hue", "nope"), "--hue"),
        (("--x", "threshold_s", "--y", "total_fuel_g", "--where", "oops"), "--where"),
        (("--x", "threshold_s", "--y", "total_fuel_g", "--where", "threshold_s=999"), "--where"),
        (("--x", "threshold_s", "--y", "total_fuel_g", "--out", "{tmp}/fig.xyz"), "--out"),
        (("--x", "threshold_s", "--y", "total_fuel_g", "--out", "{tmp}/res/results.csv/fig.png"), "--out"),
    ):
        cases.append(Case(("plot", "{tmp}/res", *args), names, table))
    return cases


def _validate_cases() -> list[Case]:
    """``platoonopt validate``: every case's parameters are checked before its first run."""
    cases = []
    for key in ("d2_m", "v0_mps", "threshold_s.J9", "no_such_key"):
        for value in ("-5", "abc"):
            cases.append(Case(("validate", "--quick", "--set", f"{key}={value}", "--out", "{tmp}/out"), key))
    cases += [
        Case(("validate", "--quick", "--case", "nope", "--out", "{tmp}/out"), "case"),
        Case(("validate", "--quick", "--seeds", "1", "--out", "{tmp}/out"), "seeds"),
        Case(("validate", "--quick", "--seeds", "abc", "--out", "{tmp}/out"), "seeds"),
        Case(("validate", "--quick", "--workers", "0", "--out", "{tmp}/out"), "workers"),
        Case(("validate", "--quick", "--dask", "", "--out", "{tmp}/out"), "dask"),
        Case(("validate", "--quick", "--out", "{tmp}/afile"), "out", _write("afile", "occupied")),
    ]
    return cases


def _output_path_cases() -> list[Case]:
    cases = []
    for command in ("build", "run", "compare", "sweep"):
        cases.append(Case((command, SCENARIO, "--out", "{tmp}/afile"), "out", _write("afile", "occupied")))
    cases.append(Case(("reproduce", "--quick", "--out", "{tmp}/afile"), "out", _write("afile", "occupied")))
    return cases


CASES = (
    _set_cases()
    + _option_cases()
    + _scenario_file_cases()
    + _results_cases()
    + _output_path_cases()
    + _validate_cases()
)


def _listing(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


def test_the_corpus_has_at_least_300_cases() -> None:
    assert len(CASES) >= 300


@pytest.mark.parametrize("case", CASES, ids=lambda c: " ".join(c.argv).replace("{tmp}/", "")[:90])
def test_malformed_input_is_one_line_exit_2_and_leaves_nothing(
    case: Case, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if case.setup is not None:
        case.setup(tmp_path)
    before = _listing(tmp_path)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in case.argv]
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert code == 2, f"exit {code}; stderr: {captured.err[-500:]}"
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and "error:" in lines[0]
    said = lines[0].lower().replace("-", "_")
    assert any(name.lower().replace("-", "_").lstrip("_") in said for name in case.names.split("|")), lines[0]
    assert _listing(tmp_path) == before, "files left behind"
    shutil.rmtree(tmp_path, ignore_errors=True)
