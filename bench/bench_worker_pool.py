"""What the service's worker pool costs and gives: detection on stored scans through the
local Dask pool, against the same task in-process and on the pool a user would
otherwise pick, ``concurrent.futures.ProcessPoolExecutor``.

    .venv/bin/python bench/bench_worker_pool.py [--scans 8] [--no-write]

Trains a small voting-stage detector once (``bench_detection``'s ``--quick``
configuration) on the cached dut3d preset and stores it as the service does, then runs
``workers.tasks.detect_stored_scan`` (read and verify the scan, detect, segment) on
``--scans`` test scans:

* in this process, one after the other (the floor);
* on each pool (two worker processes, one thread each): one request at a time (what a
  lone client waits: the task plus the pool's overhead) and all at once (throughput);
* on a Dask pool with Dask's default worker environment (``MALLOC_TRIM_THRESHOLD_``
  set), to show why :data:`workers.pool.WORKER_ENVIRONMENT` drops it.

Writes section "worker-pool" of docs/PERFORMANCE.md.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import logging  # noqa: E402
import multiprocessing  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import dask  # noqa: E402
import numpy as np  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_detection import QUICK  # noqa: E402
from report import machine, update_section  # noqa: E402

from models.detection.training import read_split  # noqa: E402
from workers.detectors import train_detector  # noqa: E402
from workers.experiments.datasets import ensure_preset  # noqa: E402
from workers.pool import start_pool, stop_pool  # noqa: E402
from workers.tasks import detect_stored_scan, store_detector_files  # noqa: E402

LIMIT = 1 << 30  # max_uncompressed_bytes
DASK_DEFAULT = "Dask local pool, Dask's default worker environment"
#: Round trips of an empty task (``os.getpid``) timed per pool: its own overhead.
EMPTY_TASKS = 50


def _time_each(run, jobs) -> list[float]:
    """Seconds of ``run(job)`` for each job, one after the other."""
    times = []
    for job in jobs:
        start = time.perf_counter()
        run(job)
        times.append(time.perf_counter() - start)
    return times


def _time_all(submit, gather, jobs) -> float:
    """Seconds to finish every job submitted at once."""
    start = time.perf_counter()
    gather([submit(job) for job in jobs])
    return time.perf_counter() - start


def _measure(submit, result, gather, jobs, warm, empty) -> dict:
    gather([submit(job) for job in warm])  # each worker loads the detector once
    each = _time_each(lambda job: result(submit(job)), jobs)
    trips = _time_each(lambda _: result(empty()), range(EMPTY_TASKS))
    return {
        "latency_ms": float(np.median(each) * 1e3),
        "all_s": _time_all(submit, gather, jobs),
        "empty_ms": float(np.median(trips) * 1e3),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scans", type=int, default=8)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    begin = time.perf_counter()

    dataset = ensure_preset("dut3d", seed=0)
    work = Path(tempfile.mkdtemp(prefix="bench-pool-"))
    summary = train_detector(dataset, work / "model.npz", reclassify=None, **QUICK)
    model = str(store_detector_files(Path(summary["model"]), work / "detectors"))
    jobs = []
    for name in read_split(dataset, "test")[: args.scans]:
        data = (dataset / f"{name}.npz").read_bytes()
        sha = hashlib.sha256(data).hexdigest()
        (work / sha).write_bytes(data)
        jobs.append((model, "bench:1", str(work / sha), sha, LIMIT))
    warm = jobs[:2]

    dask_default_environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
    rows = {}
    detect_stored_scan(*warm[0])
    each = _time_each(lambda job: detect_stored_scan(*job), jobs)
    rows["in this process, one at a time"] = {
        "latency_ms": float(np.median(each) * 1e3),
        "all_s": sum(each),
        "empty_ms": float("nan"),
    }

    client = start_pool(n_workers=2)
    try:
        rows["Dask local pool (ours)"] = _measure(
            lambda job: client.submit(detect_stored_scan, *job, pure=False),
            lambda future: future.result(),
            client.gather,
            jobs,
            warm,
            lambda: client.submit(os.getpid, pure=False),
        )
    finally:
        stop_pool(client)

    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(2, mp_context=spawn) as pool:
        rows["ProcessPoolExecutor (peer)"] = _measure(
            lambda job: pool.submit(detect_stored_scan, *job),
            lambda future: future.result(),
            lambda futures: [f.result() for f in futures],
            jobs,
            warm,
            lambda: pool.submit(os.getpid),
        )

    # start_pool set our worker environment; put Dask's default back for this one.
    dask.config.set({"distributed.nanny.pre-spawn-environ": dask_default_environ})
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, dashboard_address=None, silence_logs=logging.ERROR
    )
    client = Client(cluster, set_as_default=False)
    try:
        rows[DASK_DEFAULT] = _measure(
            lambda job: client.submit(detect_stored_scan, *job, pure=False),
            lambda future: future.result(),
            client.gather,
            jobs,
            warm,
            lambda: client.submit(os.getpid, pure=False),
        )
    finally:
        client.close()
        cluster.close()

    floor = rows["in this process, one at a time"]["latency_ms"]
    lines = [
        "## Worker pool: detection on stored scans",
        "",
        f"`bench/bench_worker_pool.py --scans {args.scans}`, {machine()}. A small detector "
        f"({summary['n_fragments']} fragments, {summary['n_rounds']} rounds, voting stage), "
        "`workers.tasks.detect_stored_scan` (read and verify the scan, detect on the trained "
        "pyramid, segment each box) on dut3d test scans. Pools: two worker processes, one "
        "thread each. Latency: median of one request at a time; all at once: every scan "
        "submitted together.",
        "",
        "| where | latency per scan (ms) | all scans at once (s) | empty task round trip (ms) |",
        "|---|---|---|---|",
    ]
    for where, row in rows.items():
        trip = "-" if np.isnan(row["empty_ms"]) else f"{row['empty_ms']:.1f}"
        lines.append(f"| {where} | {row['latency_ms']:.0f} | {row['all_s']:.1f} | {trip} |")
    ours, peer = rows["Dask local pool (ours)"], rows["ProcessPoolExecutor (peer)"]
    lines += [
        "",
        f"A lone request through our pool takes {ours['latency_ms'] / floor:.2f}x the "
        f"in-process time (the process pool: {peer['latency_ms'] / floor:.2f}x); the pool's own "
        f"cost, an empty task's round trip, is {ours['empty_ms']:.1f} ms against "
        f"{peer['empty_ms']:.1f} ms. Both run two scans at a time on the two cores "
        f"({rows['in this process, one at a time']['all_s'] / ours['all_s']:.2f}x the "
        "in-process throughput here). With Dask's default worker environment "
        "(`MALLOC_TRIM_THRESHOLD_=65536`) a request takes "
        f"{rows[DASK_DEFAULT]['latency_ms'] / ours['latency_ms']:.2f}x as long as with ours "
        "(`workers.pool.WORKER_ENVIRONMENT`).",
        "",
        "Why Dask all the same: its ~10 ms per task is under 1 % of a detection, a worker "
        "that dies is restarted by its nanny and fails only its own task (one dead worker "
        "breaks a whole `ProcessPoolExecutor`: every later submission raises "
        "`BrokenProcessPool`), and the same code runs on a cluster of machines "
        "(`SCANDET_DASK_SCHEDULER`).",
    ]
    markdown = "\n".join(lines)
    print(markdown)
    print(f"\n(bench ran {time.perf_counter() - begin:.0f} s)")
    if not args.no_write:
        update_section("worker-pool", markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
