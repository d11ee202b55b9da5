"""Study throughput and call overhead of the Python package.

    .venv/bin/python crates/python/bench/bench_study.py [--cases 1000] [--repeats 3]

Prints medians: cases per second of a study of the workstation scene run locally (threads on
every core) and on a Dask LocalCluster (one worker process per core), and the wall time of
``mannequin.solve`` on reach-one-hand against ``mannequin solve --json`` (a process per call)
and the engine's own solve time (the ``solve_secs`` it reports; the Rust API's whole call,
session included, is ``cargo bench -p stage --bench solve``). Build the package with
``MANNEQUIN_PY_RELEASE=1 scripts/python.sh install`` and the CLI with ``cargo build
--release`` first: a debug build measures the debug engine.
"""

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

import mannequin
from mannequin.study import Study, run_rows

ROOT = Path(__file__).resolve().parents[3]


def spec(cases):
    heights = [1.3 + 0.1 * k for k in range(8)]
    return {
        "scene": str(ROOT / "examples/workstation/scene.json"),
        "population": {"bodies": max(1, cases // len(heights)), "seed": 1},
        "design": [{"name": "shelf_height_m", "values": heights,
                    "set": [{"pointer": "/targets/0/target/2", "offset": 0.05},
                            {"pointer": "/obstacles/1/center/2", "offset": -0.015}]}],
    }


def median_time(f, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cli", default=str(ROOT / "target/release/mannequin"))
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    print(f"machine: {cores} cores, load {os.getloadavg()[0]:.2f}")
    study = Study(spec(args.cases))
    n = study.cases
    local = median_time(lambda: run_rows(study, progress=False), args.repeats)
    print(f"local ({cores} threads): {n} cases in {local:.2f} s = {n / local:.0f} cases/s")

    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=cores, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as client:
        run_rows(Study(spec(16)), scheduler=client, progress=False)  # workers warm
        dask = median_time(lambda: run_rows(study, scheduler=client, progress=False), args.repeats)
    print(f"Dask LocalCluster ({cores} workers): {n} cases in {dask:.2f} s = {n / dask:.0f} cases/s"
          f" ({dask / local:.2f}x the local time)")

    scene_path = ROOT / "assets/scenes/reach-one-hand.json"
    scene = mannequin.Scene.load(scene_path)
    mannequin.solve(scene)
    reps = 20
    py, engine = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        r = mannequin.solve(scene)
        py.append(time.perf_counter() - t0)
        engine.append(r["solve_secs"])
    cli = []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = subprocess.run([args.cli, "solve", str(scene_path), "--json"], capture_output=True, check=True)
        cli.append(time.perf_counter() - t0)
    json.loads(out.stdout)
    mp, me, mc = (statistics.median(v) * 1e3 for v in (py, engine, cli))
    print(f"solve reach-one-hand, medians of {reps}: Python mannequin.solve {mp:.2f} ms, "
          f"CLI process {mc:.2f} ms, engine solve_secs {me:.2f} ms "
          f"(Python adds {mp - me:.2f} ms, the CLI {mc - me:.2f} ms)")


if __name__ == "__main__":
    main()
