"""The same sweep through a local Dask cluster and through the local process pool gives the same table."""

from __future__ import annotations

import distributed
import pandas as pd
import pytest

from platoonopt.sweep.run import sweep

GRID = {"threshold_s": [0, 12], "d2_m": [500, 3000]}


def _timing(table: pd.DataFrame) -> list[str]:
    """Columns that measure wall time, which differs between any two executions."""
    return [c for c in table.columns if "wall" in c or "latency" in c]


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None, silence_logs=40
    ) as c:
        yield c


def test_dask_and_process_pool_give_the_same_table(tmp_path, cluster):
    kw = dict(seeds=2, controller="threshold", overrides={"duration_s": 90})
    pool = sweep("single-junction", GRID, workers=2, out=tmp_path / "pool", **kw)
    dask = sweep("single-junction", GRID, dask=cluster.scheduler_address, out=tmp_path / "dask", **kw)
    assert len(pool) == 8 and set(pool["status"]) == {"ok"}
    assert _timing(pool) == _timing(dask) and "wall_time_s" in _timing(pool)
    pd.testing.assert_frame_equal(pool.drop(columns=_timing(pool)), dask.drop(columns=_timing(dask)))
    on_disk = pd.read_parquet(tmp_path / "dask" / "results.parquet")
    pd.testing.assert_frame_equal(on_disk, dask)
    assert sorted(p.name for p in (tmp_path / "dask" / "runs").iterdir()) == sorted(dask["run_id"])


def test_dask_client_object_and_resume(tmp_path, cluster):
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        first = sweep(
            "single-junction",
            {"threshold_s": [0, 12]},
            controller="threshold",
            overrides={"duration_s": 60},
            dask=client,
            out=tmp_path / "out",
        )
        stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out" / "runs").iterdir()}
        second = sweep(
            "single-junction",
            {"threshold_s": [0, 12, 24]},
            controller="threshold",
            overrides={"duration_s": 60},
            dask=client,
            out=tmp_path / "out",
        )
    assert list(second["threshold_s"]) == [0.0, 12.0, 24.0]
    pd.testing.assert_frame_equal(second.iloc[:2], first)
    after = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out" / "runs").iterdir()}
    assert {k: after[k] for k in stamps} == stamps and len(after) == 3


@pytest.mark.parametrize(
    "argv",
    [
        ("sweep", "single-junction", "--grid", "threshold_s=5"),
        ("compare", "single-junction"),
        ("validate", "--quick"),
        ("reproduce", "--quick"),
        ("reproduce", "--only", "electric"),
    ],
    ids=lambda a: "-".join(a[:3:2]),
)
def test_an_unreachable_scheduler_is_one_line_and_leaves_no_folder(argv, tmp_path, capsys):
    from platoonopt.cli import main

    out = tmp_path / "out"
    # Port 1 on the loopback: nothing listens there, so the connection is refused or times out.
    code = main([*argv, "--dask", "tcp://127.0.0.1:1", "--out", str(out), "--quiet"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2 and len(err) == 1 and "--dask" in err[0] and "cannot connect" in err[0]
    assert not out.exists()
