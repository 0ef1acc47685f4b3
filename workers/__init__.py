"""What runs in the worker pool: detector training, detection and evaluation on files
(:mod:`workers.detectors`), the service's tasks (:mod:`workers.tasks`), the pool itself
(:mod:`workers.pool`: a local Dask cluster by default, a remote one when configured) and
the experiments. Tasks are plain importable functions on paths and plain values that
never open the database, so they run unchanged on a remote worker.

Scan conversion takes milliseconds for a real scan (docs/PERFORMANCE.md) and at most
seconds for the largest accepted one (SCANDET_MAX_SCAN_CELLS), so the service renders
scan images in its own thread pool; detection and training go to the pool.
"""
