"""Population studies from Python: the table equals the CLI's, a Dask cluster of two workers
gives the local table row for row, and a worker killed mid-study loses no case."""

import os
import signal

import pandas as pd
import pytest

from mannequin import MannequinError
from mannequin.study import Study, accommodation, chunks, plot_accommodation, run, write_table

from conftest import ROOT, run_cli


def workstation(bodies, heights):
    return {
        "scene": str(ROOT / "examples/workstation/scene.json"),
        "population": {"bodies": bodies, "seed": 7},
        "design": [
            {"name": "shelf_height_m", "values": heights,
             "set": [{"pointer": "/targets/0/target/2", "offset": 0.05},
                     {"pointer": "/obstacles/1/center/2", "offset": -0.015}]},
            {"name": "shelf_depth_m", "values": [0.45, 0.6],
             "set": [{"pointer": "/targets/0/target/0"},
                     {"pointer": "/obstacles/1/center/0", "offset": 0.17}]},
        ],
    }


def test_the_table_equals_the_command_lines(cli, tmp_path):
    spec = workstation(5, [1.5, 2.05])
    path = tmp_path / "spec.json"
    import json

    path.write_text(json.dumps(spec))
    run_cli(cli, "study", path, "--csv", tmp_path / "cli.csv", "--quiet")
    # pandas 3 parses floats to the nearest double by default (its `float_precision` is
    # deprecated), so the CLI's shortest round-trip numbers read back exactly.
    cli_table = pd.read_csv(tmp_path / "cli.csv", keep_default_na=False)
    study = Study(spec)
    table = run(study, progress=False)
    assert list(table.columns) == list(cli_table.columns)
    assert len(table) == study.cases == 20
    for col in table.columns:
        a, b = table[col].tolist(), cli_table[col].tolist()
        assert a == b, col
    summary = accommodation(table, study)
    assert summary["cases"].tolist() == [5] * 4
    write_table(table, parquet=tmp_path / "t.parquet", csv=tmp_path / "t.csv")
    back = pd.read_parquet(tmp_path / "t.parquet")
    pd.testing.assert_frame_equal(back, table)
    plot_accommodation(summary, study, tmp_path / "acc.png")
    assert (tmp_path / "acc.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_chunks_cover_every_case_once():
    assert chunks(10, 4) == [(0, 4), (4, 8), (8, 10)]
    assert chunks(0, 4) == []
    with pytest.raises(ValueError):
        chunks(5, 0)


def test_bad_specs_and_ranges_raise():
    with pytest.raises(MannequinError):
        Study({"scene": "missing.json", "population": {"bodies": 3}, "design": []})
    with pytest.raises(MannequinError):
        Study({**workstation(3, [1.5]), "population": {"bodies": -3}})
    study = Study(workstation(2, [1.5]))
    with pytest.raises(MannequinError):
        study.run_cases(0, 99)
    with pytest.raises(MannequinError):
        study.design(7)


@pytest.fixture(scope="module")
def cluster():
    from dask import distributed

    c = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                 dashboard_address=None, silence_logs=40)
    client = distributed.Client(c)
    yield c, client
    client.close()
    c.close()


def test_a_cluster_of_two_workers_gives_the_local_table(cluster):
    _, client = cluster
    study = Study(workstation(25, [1.4, 1.6, 1.8, 2.0]))
    assert study.cases == 200
    local = run(study, progress=False)
    remote = run(study, scheduler=client, chunk=10, progress=False)
    pd.testing.assert_frame_equal(remote, local)


def test_a_worker_killed_mid_study_loses_no_case(cluster):
    c, client = cluster
    study = Study(workstation(25, [1.3, 1.5, 1.7, 1.9]))
    local = run(study, progress=False)
    killed = []

    def kill_one(done, total):
        if not killed and done < total:
            pids = [w.process.process.pid for w in c.workers.values()
                    if getattr(w, "process", None) is not None and w.process.process is not None]
            assert pids, "the cluster's workers are processes"
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    remote = run(study, scheduler=client, chunk=4, progress=False, on_chunk=kill_one)
    assert killed, "a worker was killed while cases were left"
    pd.testing.assert_frame_equal(remote, local)
