"""Simulated datasets shared by the experiments and benchmarks, generated once and cached.

A preset is generated into ``$SCANDET_CACHE_DIR/datasets/PRESET-seedS-nN`` (default
``~/.cache/scandet``) the first time an experiment asks for it; later runs reuse the
folder when its ``dataset.json`` says it is complete and was made from the same preset,
seed and size. Generation goes to a temporary sibling folder renamed into place at the
end, so an interrupted run never leaves a half dataset that looks finished.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from models.progress import Progress, counter
from models.sim.presets import PRESETS, generate


def cache_dir() -> Path:
    """``$SCANDET_CACHE_DIR`` or ``~/.cache/scandet``."""
    return Path(os.environ.get("SCANDET_CACHE_DIR", Path.home() / ".cache" / "scandet"))


def _complete(folder: Path, preset: str, seed: int, count: int, options: dict) -> bool:
    try:
        manifest = json.loads((folder / "dataset.json").read_text())
    except (OSError, ValueError):
        return False
    return (
        manifest.get("preset") == preset
        and manifest.get("seed") == seed
        and manifest.get("samples") == count
        and manifest.get("options", {}) == options
    )


def ensure_preset(
    preset: str,
    seed: int = 0,
    n_scenes: int | None = None,
    workers: int = 2,
    root: Path | None = None,
    progress: Progress | None = None,
    difficult: float | None = None,
) -> Path:
    """The folder of ``preset`` generated with ``seed`` and ``n_scenes`` samples (default:
    the preset's size), generating it first when it is not cached. Folders live under
    ``root`` (default: ``cache_dir() / "datasets"``). ``difficult`` (a laser preset's
    option, :func:`~models.sim.laser_dataset.is_difficult`; none or 0: no flags) gives
    the folder a name of its own. ``progress`` (:data:`models.progress.Progress`) hears
    of each sample generated."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; expected one of {sorted(PRESETS)}")
    count = PRESETS[preset].default_scenes if n_scenes is None else int(n_scenes)
    root = cache_dir() / "datasets" if root is None else Path(root)
    options = {"difficult": difficult} if difficult else {}
    suffix = f"-difficult{difficult:g}" if difficult else ""
    folder = root / f"{preset}-seed{seed}-n{count}{suffix}"
    if _complete(folder, preset, seed, count, options):
        return folder
    partial = folder.with_name(folder.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    step = counter(progress, "simulating scans", count)
    generate(preset, partial, seed, n_scenes=count, workers=workers, progress=step, **options)
    shutil.rmtree(folder, ignore_errors=True)
    partial.rename(folder)
    return folder
