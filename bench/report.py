"""Shared benchmark plumbing: timing, machine description, docs/PERFORMANCE.md sections."""

from __future__ import annotations

import os
import platform
import re
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

PERFORMANCE_MD = Path(__file__).resolve().parents[1] / "docs" / "PERFORMANCE.md"
PERFORMANCE_INTRO = """# Performance

Figures measured by the scripts in `bench/`, each against the peer a user would
otherwise pick, side by side in one run on the machine named in its section. Each
script rewrites only its own section; re-run it after changing the code it measures.
Tests never assert times; the benchmarks check the targets and exit non-zero when one
is missed.
"""


def median_ms(function: Callable[[], object], repeats: int = 30, warmup: int = 2) -> float:
    """Median wall time of ``function()`` in milliseconds."""
    for _ in range(warmup):
        function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return float(np.median(times) * 1e3)


def machine() -> str:
    """One line naming the CPU, cores and library versions the figures come from."""
    import cv2
    import scipy

    cpu = platform.processor() or "unknown CPU"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        found = re.search(r"model name\s*:\s*(.+)", cpuinfo.read_text())
        cpu = found.group(1).strip() if found else cpu
    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}, scipy {scipy.__version__}, OpenCV {cv2.__version__}"
    )


def update_section(name: str, markdown: str, path: Path = PERFORMANCE_MD) -> None:
    """Replace the ``<!-- bench:name -->`` ... ``<!-- /bench:name -->`` block of the
    performance page (appending it when absent), leaving other benchmarks' blocks alone."""
    begin, end = f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"
    block = f"{begin}\n{markdown.strip()}\n{end}"
    text = path.read_text() if path.exists() else PERFORMANCE_INTRO
    if begin in text and end in text:
        text = text[: text.index(begin)] + block + text[text.index(end) + len(end) :]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
