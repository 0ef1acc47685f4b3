"""RGB-D recognition (paper 001): what a frame costs, and the 3-D descriptor against the
one a user would otherwise pick, Open3D's FPFH.

    .venv/bin/python bench/bench_recognition.py [--frames N] [--no-write]

On the cached ``fusion`` preset (53 objects, 7 classes; every ``--frames``-th frame of
the recognition split's train and test halves and of the generalisation test views):

* per annotated object (its matched segment): our surflet-pair histogram (20 000 pairs,
  625 cells) against Open3D's FPFH (``compute_fpfh_feature``, 33 bins per point, on the
  segment voxel-downsampled to 1 cm with our normals, 5 cm radius), averaged over the
  points into one global 33-bin descriptor, the usual way to make FPFH describe a whole
  object; time per object, and the accuracy of the paper's perceptron on each alone
  (trained on the recognition train half, tested on the recognition test half and on
  the unseen views);
* per frame: ``Recognizer.recognize`` (segmentation, the three descriptors of every
  hypothesis, the perceptron) with a fused recognizer trained on the same train half.

Writes section "recognition" of docs/PERFORMANCE.md.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import open3d  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, update_section  # noqa: E402

from models.dataset.labelme import read_annotation  # noqa: E402
from models.detection.training import read_split  # noqa: E402
from models.rgbd.frame import read_frame  # noqa: E402
from models.rgbd.fusion import RejectingMLPClassifier  # noqa: E402
from models.rgbd.recognition import (  # noqa: E402
    RecognitionSettings,
    fit_recognizer,
    hypothesis_surface,
    match_objects,
)
from models.rgbd.segmentation import segment_frame  # noqa: E402
from models.rgbd.surflets import surflet_histogram  # noqa: E402
from workers.experiments.datasets import ensure_preset  # noqa: E402
from workers.recognizers import dataset_examples  # noqa: E402

VOXEL_M, FPFH_RADIUS_M, FPFH_MAX_NN = 0.01, 0.05, 100
SPLITS = ("train", "test", "generalization_test")


def _fpfh(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    cloud = open3d.geometry.PointCloud(open3d.utility.Vector3dVector(points))
    cloud.normals = open3d.utility.Vector3dVector(normals)
    cloud = cloud.voxel_down_sample(VOXEL_M)
    cloud.normalize_normals()
    search = open3d.geometry.KDTreeSearchParamHybrid(radius=FPFH_RADIUS_M, max_nn=FPFH_MAX_NN)
    feature = np.asarray(open3d.pipelines.registration.compute_fpfh_feature(cloud, search).data)
    return feature.mean(axis=1) / max(feature.mean(axis=1).sum(), 1e-12)


def _describe_3d(args) -> list[tuple[str, np.ndarray, np.ndarray, float, float]]:
    """(label, surflet, fpfh, surflet ms, fpfh ms) of each matched object of a frame."""
    folder, name = args
    frame = read_frame(folder / name)
    points = frame.points()
    segmentation = segment_frame(points, frame.floor_plane())
    annotation = read_annotation(folder / f"{name}.json")
    min_iou = RecognitionSettings().min_match_iou
    pairs, _ = match_objects(name, annotation, segmentation.hypotheses, min_iou)
    rows = []
    for obj, hypothesis in pairs:
        cloud, normals = hypothesis_surface(points, segmentation, hypothesis)
        start = time.perf_counter()
        surflet = surflet_histogram(cloud, normals)
        middle = time.perf_counter()
        fpfh = _fpfh(cloud, normals)
        end = time.perf_counter()
        rows.append((obj.label, surflet, fpfh, (middle - start) * 1e3, (end - middle) * 1e3))
    return rows


def _accuracy(train, test, column: int) -> float:
    X = np.array([r[column] for r in train])
    model = RejectingMLPClassifier().fit(X, [r[0] for r in train])
    return float(
        (model.predict(np.array([r[column] for r in test])) == [r[0] for r in test]).mean()
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1, help="every N-th frame of each split")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    begin = time.perf_counter()
    folder = ensure_preset("fusion")
    names = {split: read_split(folder, split)[:: args.frames] for split in SPLITS}

    described = {}
    with ProcessPoolExecutor(2) as pool:
        for split in SPLITS:
            jobs = [(folder, name) for name in names[split]]
            described[split] = [
                row for rows in pool.map(_describe_3d, jobs, chunksize=4) for row in rows
            ]
    train = described["train"]
    results = {
        "surflet": (625, 1, 3),
        "FPFH (Open3D), mean over points": (33, 2, 4),
    }
    table = []
    for descriptor, (dims, column, timing) in results.items():
        times = [r[timing] for split in SPLITS for r in described[split]]
        table.append(
            f"| {descriptor} | {dims} | {np.median(times):.1f} | "
            f"{_accuracy(train, described['test'], column):.3f} | "
            f"{_accuracy(train, described['generalization_test'], column):.3f} |"
        )

    settings = RecognitionSettings()
    examples, _ = dataset_examples(folder, names["train"], settings, workers=2)
    recognizer = fit_recognizer(examples, settings)
    shown = names["test"][:: max(1, len(names["test"]) // 20)]
    recognised = [recognizer.recognize(read_frame(folder / name)) for name in shown]
    timings = [r["timings_ms"] for r in recognised]
    frame_ms = {key: float(np.median([t[key] for t in timings])) for key in timings[0]}
    hypotheses = float(np.median([len(r["hypotheses"]) for r in recognised]))

    objects = {split: len(described[split]) for split in SPLITS}
    lines = [
        "## RGB-D recognition: the 3-D descriptor and a whole frame",
        "",
        f"`bench/bench_recognition.py`, {machine()}, Open3D {open3d.__version__}. "
        "`fusion` preset, "
        f"{objects['train']} training objects, {objects['test']} test objects of the trained "
        f"views, {objects['generalization_test']} of unseen views (7 classes).",
        "",
        "| 3-D descriptor | dims | ms per object | accuracy, trained views "
        "| accuracy, unseen views |",
        "|---|---|---|---|---|",
        *table,
        "",
        f"A whole frame through `Recognizer.recognize` (fused SIFT + hue + surflet recognizer, "
        f"median of {len(timings)} test frames, one core): segmentation "
        f"{frame_ms['segmentation']:.0f} ms, descriptors of every hypothesis "
        f"{frame_ms['descriptors']:.0f} ms, perceptron {frame_ms['classification']:.1f} ms, "
        f"total {frame_ms['total']:.0f} ms (median {hypotheses:.0f} hypotheses per frame).",
        "",
        "The surflet histogram is the paper's choice and costs a few milliseconds whatever "
        "the segment's size (a fixed number of pairs); FPFH needs a neighbourhood search per "
        "point, even on the 1 cm voxel grid.",
    ]
    markdown = "\n".join(lines)
    print(markdown)
    print(f"\n(bench ran {time.perf_counter() - begin:.0f} s)")
    if not args.no_write:
        update_section("recognition", markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
