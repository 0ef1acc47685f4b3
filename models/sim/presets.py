"""Dataset presets and their parallel, deterministic generation.

- ``dut3d``: about 400 laser scans of offices and household rooms with more than 600
  chairs, monitors, desks and sofas, at least the per-class image counts of Tables III
  and IV of paper 000, and train / test splits of Table III (20 training images per
  class);
- ``dut3d-multiview``: 120 chair scans, 10 at each of 12 views 30 deg apart (Fig. 9);
- ``fusion``: RGB-D frames of 53 objects of 7 classes from 6 views 60 deg apart
  (paper 001, section 2.3), see :mod:`models.sim.rgbd_dataset`.

Every sample is a pure function of (preset, seed, index), so the same seed gives the
same bytes whatever the number of worker processes.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.atomic_write import write_bytes_atomic
from models.sim.laser import LaserConfig, simulate_laser
from models.sim.laser_dataset import (
    N_VIEWS,
    Sample,
    annotate_capture,
    check_difficult,
    dut3d_sample,
    furnished_room_and_pose,
    sample_rng,
)
from models.sim.objects import make_object
from models.sim.rgbd_dataset import N_FUSION_VIEWS, fusion_catalogue, fusion_sample, fusion_splits
from models.sim.scenes import place_if_free
from models.sim.world import TARGET_LABELS

#: Images per class in paper 000: Table III (multiclass detection) and IV (BA vs depth).
TABLE_III_IMAGES = {"chair": 140, "monitor": 83, "desk": 130, "sofa": 80}
TABLE_IV_IMAGES = {"chair": 140, "monitor": 60, "desk": 92, "sofa": 60}
TRAINING_IMAGES_PER_CLASS = 20


def multiview_sample(
    seed: int, index: int, config: LaserConfig | None = None, difficult: float | None = None
) -> Sample:
    """Sample ``index`` of ``dut3d-multiview``: a chair at view ``index // 10`` (of 12),
    free-standing 1.5-4 m in front of the robot in a furnished room; ``difficult``: see
    :func:`~models.sim.laser_dataset.is_difficult`."""
    rng = sample_rng(seed, index, stream=1)
    view = (index // 10) % N_VIEWS
    for _ in range(50):
        scene, pose = furnished_room_and_pose(rng)
        distance = rng.uniform(1.5, 4.0)
        bearing = pose.heading + rng.normal(0, np.deg2rad(15))
        chair = make_object("chair", rng)
        x = pose.position[0] + distance * np.cos(bearing)
        y = pose.position[1] + distance * np.sin(bearing)
        # Facing the sensor is yaw = bearing + pi; view v turns it by v * 30 deg.
        jitter = rng.uniform(-0.4, 0.4) * np.deg2rad(360 / N_VIEWS)
        chair.position = (float(x), float(y), 0.0)
        chair.yaw = float(bearing + np.pi + np.deg2rad(view * 360 / N_VIEWS) + jitter)
        if place_if_free(scene, chair, rng):
            capture = simulate_laser(scene, pose, config or LaserConfig(), rng)
            name = f"chair_v{view:02d}_{index % 10:02d}"
            return annotate_capture(scene, capture, name, rng, difficult)
    raise RuntimeError(f"could not place the chair of multiview sample {index}")


def split_train_test(
    images: dict[str, dict], seed: int, per_class: int = TRAINING_IMAGES_PER_CLASS
) -> dict[str, list[str]]:
    """Table III's split: ``per_class`` training images for each class (an image counts
    for every class it shows), the rest for testing; rarest class picked first."""
    image_classes = {name: set(info["labels"]) for name, info in images.items()}
    rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
    train: set[str] = set()
    totals = {label: sum(label in c for c in image_classes.values()) for label in TARGET_LABELS}
    for label in sorted(TARGET_LABELS, key=lambda lab: totals[lab]):
        have = sum(label in image_classes[name] for name in train)
        candidates = sorted(n for n, c in image_classes.items() if label in c and n not in train)
        need = max(0, per_class - have)
        chosen = rng.choice(len(candidates), size=min(need, len(candidates)), replace=False)
        train.update(candidates[i] for i in chosen)
    test = sorted(set(image_classes) - train)
    return {"train": sorted(train), "test": test}


@dataclass(frozen=True)
class Preset:
    """``make_sample(seed, index, **options)`` builds sample ``index``; ``split(images,
    seed)`` names the images of each split (written as ``SPLIT.txt``)."""

    name: str
    sensor: str
    default_scenes: int
    make_sample: Callable[..., Sample]
    split: Callable[[dict[str, dict], int], dict[str, list[str]]]
    n_views: int
    description: str


PRESETS = {
    "dut3d": Preset(
        "dut3d",
        "laser",
        400,
        dut3d_sample,
        split_train_test,
        N_VIEWS,
        "~400 office and household scans, four classes (Tables III, IV)",
    ),
    "dut3d-multiview": Preset(
        "dut3d-multiview",
        "laser",
        120,
        multiview_sample,
        split_train_test,
        N_VIEWS,
        "120 chair scans, 10 at each of 12 views (Fig. 9)",
    ),
    "fusion": Preset(
        "fusion",
        "rgbd",
        len(fusion_catalogue()) * N_FUSION_VIEWS,
        fusion_sample,
        lambda images, seed: fusion_splits(images),
        N_FUSION_VIEWS,
        "53 objects of 7 classes x 6 views, RGB-D frames (paper 001, 2.3)",
    ),
}


def _make(args) -> Sample:
    preset, seed, index, options = args
    return PRESETS[preset].make_sample(seed, index, **options)


def generate(
    preset: str,
    out_dir: Path,
    seed: int,
    n_scenes: int | None = None,
    workers: int = 2,
    progress: Callable[[int], None] | None = None,
    **options,
) -> dict:
    """Generate a preset into ``out_dir``; returns the manifest (also written as
    ``dataset.json``). ``progress(n)`` is called as samples complete; ``options`` go to
    the preset's sample function (``frames_per_view`` for ``fusion``). For ``fusion`` a
    sample is one (object, view) pair, so ``n_scenes`` counts those."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; expected one of {sorted(PRESETS)}")
    spec = PRESETS[preset]
    if "difficult" in options:  # checked here, before any folder or process exists
        if spec.sensor != "laser":
            raise ValueError(f"difficult flags apply to the laser presets, not {preset!r}")
        check_difficult(options["difficult"])
    count = spec.default_scenes if n_scenes is None else n_scenes
    if count < 1:
        raise ValueError(f"--scenes must be at least 1, got {count}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(preset, seed, index, options) for index in range(count)]
    images: dict[str, dict] = {}
    objects: dict[str, int] = {}
    with ProcessPoolExecutor(max_workers=workers) if workers > 1 else _Inline() as pool:
        for sample in pool.map(_make, jobs, chunksize=1):
            for name, data in sample.files.items():
                write_bytes_atomic(out_dir / name, data)
            images.update(sample.images)
            for label, n in sample.counts.items():
                objects[label] = objects.get(label, 0) + n
            if progress is not None:
                progress(1)
    splits = spec.split(images, seed)
    for split, names in splits.items():
        write_bytes_atomic(out_dir / f"{split}.txt", "".join(f"{n}\n" for n in names).encode())
    labels = sorted({label for info in images.values() for label in info["labels"]})
    manifest = {
        "preset": preset,
        "description": spec.description,
        "seed": seed,
        "samples": count,
        "options": options,
        "n_views": spec.n_views,
        "images": len(images),
        "objects_per_class": dict(sorted(objects.items())),
        "images_per_class": {
            label: sum(label in info["labels"] for info in images.values()) for label in labels
        },
        "splits": {split: len(names) for split, names in splits.items()},
    }
    write_bytes_atomic(out_dir / "dataset.json", json.dumps(manifest, indent=1).encode())
    return manifest


class _Inline:
    """A stand-in for a process pool that runs jobs in this process (workers=1)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    @staticmethod
    def map(function, jobs, chunksize=1):
        return map(function, jobs)
