"""Jobs and the executors that run them (a local process pool by default, a Dask
cluster when configured). Jobs are plain importable functions on arrays and paths that
never open the database, so they run unchanged on a remote worker.

Scan conversion is synchronous and cheap (milliseconds, see docs/PERFORMANCE.md), so
the service renders scan images in its own thread pool; the first jobs here are
detector training and detection.
"""
