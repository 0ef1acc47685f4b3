"""Jobs and the executors that run them (a local process pool by default, a Dask
cluster when configured). Jobs are plain importable functions on arrays and paths that
never open the database, so they run unchanged on a remote worker.

Scan conversion takes milliseconds for a real scan (docs/PERFORMANCE.md) and at most
seconds for the largest accepted one (SCANDET_MAX_SCAN_CELLS), so the service renders
scan images in its own thread pool. The first jobs here are detector training and
detection.
"""
