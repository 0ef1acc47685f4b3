"""The worker pool: the local one, and ``scandet worker`` joining a separate scheduler."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
from pathlib import Path

from distributed import Client, LocalCluster

from app.cli import main
from workers.pool import pool_workers, start_pool, stop_pool


def test_local_pool_runs_tasks_in_its_own_processes():
    client = start_pool(n_workers=2)
    try:
        assert pool_workers(client) == 2
        futures = [client.submit(os.getpid, pure=False) for _ in range(8)]
        pids = set(client.gather(futures))
        assert os.getpid() not in pids and 1 <= len(pids) <= 2
        cluster = client.cluster
    finally:
        stop_pool(client)
    assert client.status == "closed" and cluster.status.name == "closed"


def test_scandet_worker_joins_a_scheduler_and_runs_its_tasks():
    cluster = LocalCluster(
        n_workers=0, dashboard_address=None, silence_logs=logging.WARNING, processes=True
    )
    client = Client(cluster, set_as_default=False)
    scandet = Path(sys.executable).parent / "scandet"
    worker = subprocess.Popen([str(scandet), "worker", cluster.scheduler_address])
    try:
        client.wait_for_workers(1, timeout=120)
        assert client.submit(os.getpid, pure=False).result(timeout=60) not in (
            os.getpid(),
            worker.pid,  # the nanny; the task runs in its child process
        )
    finally:
        worker.send_signal(signal.SIGTERM)
        worker.wait(timeout=60)  # raises if the worker does not stop
        client.close()
        cluster.close()


def test_scandet_worker_refuses_a_bad_thread_count(capsys):
    assert main(["worker", "tcp://127.0.0.1:8786", "--nthreads", "0"]) == 2
    assert "--nthreads must be at least 1, got 0" in capsys.readouterr().err


def test_a_dataset_folder_never_trains_on_its_test_items(tmp_path):
    import hashlib

    from workers.tasks import write_dataset_folder

    items = []
    for name, split in (("a", "test"), ("b", None), ("c", "train")):
        data = name.encode()
        (tmp_path / name).write_bytes(data)
        sha = hashlib.sha256(data).hexdigest()
        items.append(
            {
                "name": name,
                "scan_path": str(tmp_path / name),
                "scan_sha256": sha,
                "annotation": {"shapes": []},
                "split": split,
            }
        )
    folder = write_dataset_folder(str(tmp_path / "d"), items, n_views=4)
    assert (folder / "train.txt").read_text().split() == ["b", "c"]
    assert (folder / "test.txt").read_text().split() == ["a"]
    assert (folder / "a.npz").read_bytes() == b"a"
    assert json.loads((folder / "dataset.json").read_text())["n_views"] == 4
    unmarked = [{**item, "split": None} for item in items]
    plain = write_dataset_folder(str(tmp_path / "e"), unmarked, n_views=12)
    assert not (plain / "train.txt").exists() and not (plain / "test.txt").exists()
