"""``foreground``: the object's points segmented from its box (paper 000, end of Sec. I).

The paper segments the foreground object of every final detection box "by using depth
information and agglomerative hierarchical clustering" and shows it only in figures.
Here every annotated object of the four classes in the dut3d test scans is segmented
from its truth box (:func:`models.reclassify.foreground.segment_box`, default settings,
background mask computed once per scan) and compared with the simulator's truth:

- mask IoU within the box against the object's truth instance pixels that have a
  return (a pixel without a point cannot be segmented);
- centroid error: distance (m) from the segment's centroid to the truth 3-D box centre
  (the centroid of the visible surface lies off the box centre by construction, by up
  to half the object's depth: a bias, reported as it is);
- box3d centre error (m), same reference.

Alternatives (cluster rules, cut distances, no wall / no background removal) are run on
the same boxes and reported as mean IoU, so that the default's choice can be checked.
Reduced: the first 10 scans (any split: nothing is trained) of a 30-scan dut3d set;
full: the first 100 test scans of the 400-scan set.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from models.evaluation.plots import figure, save_png
from models.reclassify.foreground import (
    background_mask,
    estimate_floor_height,
    segment_box,
)
from models.scan.formats import read_scan
from models.scan.geometry import organized_points
from workers.experiments.datasets import ensure_preset

CLASSES = ("chair", "monitor", "desk", "sofa")
#: Alternatives measured beside the default: name -> (segment_box keywords, background).
ALTERNATIVES = {
    "rule=central": ({"rule": "central"}, "full"),
    "rule=nearest": ({"rule": "nearest"}, "full"),
    "cut=0.1m": ({"distance_threshold_m": 0.1}, "full"),
    "cut=0.15m": ({"distance_threshold_m": 0.15}, "full"),
    "no wall removal": ({}, "floor"),
    "no background removal": ({}, None),
}


def _mask_iou(mask: np.ndarray, truth: np.ndarray, box) -> float:
    x0, y0, x1, y1 = box
    inter = np.count_nonzero((mask & truth)[y0:y1, x0:x1])
    union = np.count_nonzero((mask | truth)[y0:y1, x0:x1])
    return inter / union if union else 0.0


def _summary(values) -> dict:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return {"n": 0, "mean": None, "median": None}
    return {
        "n": int(values.size),
        "mean": round(float(values.mean()), 4),
        "median": round(float(np.median(values)), 4),
    }


def _plot(per_class: dict, path: Path) -> None:
    fig, axes = figure(ncols=len(CLASSES), size=(12, 3))
    bins = np.linspace(0, 1, 21)
    for ax, label in zip(axes, CLASSES, strict=True):
        ious = per_class[label]
        ax.hist(ious, bins=bins, color="tab:blue")
        if ious:
            ax.axvline(np.mean(ious), color="tab:red", label=f"mean {np.mean(ious):.2f}")
            ax.legend(loc="upper left")
        ax.set_title(f"{label} (n={len(ious)})")
        ax.set_xlabel("mask IoU in the truth box")
    axes[0].set_ylabel("objects")
    fig.suptitle("Foreground segmentation of truth boxes, dut3d test scans")
    fig.tight_layout()
    save_png(fig, path)


def run(out_dir: Path, reduced: bool) -> dict:
    """Segment every truth box of ``10`` (full: ``100``) dut3d test scans; write
    ``foreground.json`` and ``foreground.png`` into ``out_dir`` and return the report."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    folder = ensure_preset("dut3d", n_scenes=30 if reduced else 400)
    n_scans = 10 if reduced else 100
    # No training here, so the reduced run takes any 10 scans of the small set (its
    # test split holds only a couple).
    split = ("train.txt", "test.txt") if reduced else ("test.txt",)
    names = sorted(n for f in split for n in (folder / f).read_text().split())[:n_scans]

    iou = {label: [] for label in CLASSES}
    centroid_error = {label: [] for label in CLASSES}
    box_error = {label: [] for label in CLASSES}
    empty = {label: 0 for label in CLASSES}
    alternative_iou = {name: [] for name in ALTERNATIVES}
    segment_ms, background_ms, floor_error = [], [], []
    for name in names:
        scan = read_scan(folder / f"{name}.npz")
        points = organized_points(scan)
        truth = json.loads((folder / "truth" / f"{name}.json").read_text())
        with np.load(folder / "truth" / f"{name}.npz") as masks:
            instance = masks["instance"]
        valid = scan.to_image(scan.valid)
        start = time.perf_counter()
        floor = estimate_floor_height(points)
        background = background_mask(points, floor_height_m=floor)
        background_ms.append(1000 * (time.perf_counter() - start))
        if floor is not None:  # None: no floor found in the scan (background is walls only)
            floor_error.append(floor + truth["sensor"]["position"][2])
        backgrounds = {
            "full": background,
            "floor": background_mask(points, floor_height_m=floor, wall_tolerance_m=0.0),
            None: None,
        }
        for obj in truth["objects"]:
            label = obj["label"]
            if label not in CLASSES:
                continue
            target = (instance == obj["instance"]) & valid
            start = time.perf_counter()
            segment = segment_box(points, obj["box"], background=background)
            segment_ms.append(1000 * (time.perf_counter() - start))
            iou[label].append(_mask_iou(segment.mask, target, obj["box"]))
            centre = np.asarray(obj["box3d_sensor"]["center"])
            if segment.n_points == 0:
                empty[label] += 1
            else:
                centroid_error[label].append(float(np.linalg.norm(segment.centroid - centre)))
                box_error[label].append(float(np.linalg.norm(segment.box3d.center - centre)))
            for alt, (keywords, kind) in ALTERNATIVES.items():
                other = segment_box(points, obj["box"], background=backgrounds[kind], **keywords)
                alternative_iou[alt].append(_mask_iou(other.mask, target, obj["box"]))

    all_iou = [v for label in CLASSES for v in iou[label]]
    report = {
        "experiment": "foreground",
        "paper": "000, Sec. I (foreground by depth + agglomerative clustering; no number)",
        "setup": {
            "dataset": folder.name,
            "scans": len(names),
            "boxes": "truth boxes (visible extent) of the four classes",
            "segment_box": "defaults (single linkage, 0.25 m cut, rule=largest, "
            "floor + walls removed per scan)",
            "truth_mask": "instance pixels with a return, inside the box",
        },
        "per_class": {
            label: {
                "iou": _summary(iou[label]),
                "iou_at_least_0.5": round(float(np.mean(np.asarray(iou[label]) >= 0.5)), 4)
                if iou[label]
                else None,
                "centroid_error_m": _summary(centroid_error[label]),
                "box3d_center_error_m": _summary(box_error[label]),
                "empty_segments": empty[label],
            }
            for label in CLASSES
        },
        "all": {
            "iou": _summary(all_iou),
            "centroid_error_m": _summary([v for k in CLASSES for v in centroid_error[k]]),
        },
        "alternatives_mean_iou": {
            "default": _summary(all_iou)["mean"],
            **{alt: _summary(values)["mean"] for alt, values in alternative_iou.items()},
        },
        "timing_ms": {
            "segment_box_median": round(float(np.median(segment_ms)), 2) if segment_ms else None,
            "segment_box_p95": round(float(np.percentile(segment_ms, 95)), 2)
            if segment_ms
            else None,
            "background_mask_per_scan_median": round(float(np.median(background_ms)), 1),
        },
        "floor_height_error_m_max": round(float(np.max(np.abs(floor_error))), 4),
    }
    (out_dir / "foreground.json").write_text(json.dumps(report, indent=1))
    _plot(iou, out_dir / "foreground.png")
    return report
