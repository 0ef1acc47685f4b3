"""``segmentation``: paper 001's depth segmentation (Sec. 2.1, Fig. 2) on simulated
frames against their ground truth and on real labelled Kinect frames.

The paper shows its segmentation only as examples (Fig. 2: floor green, walls beige,
objects blue, ignored white) and notes that objects close together or stacked come out
as one. Here :func:`models.rgbd.segmentation.segment_frame` (default settings) runs on

- simulated ``fusion`` frames (one per sample, every ``step``-th sample), with the
  camera's pose from the frame: the best IoU of a hypothesis with the target object's
  truth pixels that have depth, the angle between the fitted and the true floor, and
  the time per frame;
- the 12 real mOSD tabletop frames of ``../shared/data/real/pcl_data/mosd`` (skipped
  when absent), with the supporting table (labels 1-9) as the floor, its plane fitted to
  the labelled table as a calibrated mounting would give it: the share of table pixels
  removed, of object pixels kept in a hypothesis, each labelled object's best IoU, and
  the objects per hypothesis (how many merge).

Writes ``segmentation.json`` and ``segmentation.png`` (Fig. 2's colour code on three
simulated and up to three real frames). Reduced: 6 simulated frames and 4 real ones.
"""

from __future__ import annotations

import io
import json
import time
from pathlib import Path

import cv2
import numpy as np

from models.evaluation.plots import figure, save_png
from models.rgbd.frame import floor_plane_from_pose
from models.rgbd.segmentation import Segmentation, fit_plane, segment_frame
from models.sim.rgbd import back_project
from models.sim.rgbd_dataset import fusion_catalogue, fusion_sample
from workers.experiments.realism import REAL_DATA

MOSD_FRAMES = ("test0", "test5", "test10", "test15", "test20", "test30", "test40")
MOSD_FRAMES += ("test45", "test50", "test55", "test60", "test62")
SHOWN_REAL = ("test0", "test20", "test55")
#: Fig. 2's colours (RGB, 0-1): ignored, floor, structure (walls), objects.
COLOURS = {"ignored": (1.0, 1.0, 1.0), "floor": (0.2, 0.7, 0.2), "structure": (0.9, 0.8, 0.6)}
OBJECT_COLOURS = ((0.15, 0.35, 0.9), (0.3, 0.6, 1.0), (0.1, 0.2, 0.6), (0.5, 0.75, 1.0))


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 0.0


def _overlay(color: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Fig. 2's colour code blended over the colour image, float RGB (H, W, 3)."""
    paint = np.empty(labels.shape + (3,))
    paint[labels == Segmentation.IGNORED] = COLOURS["ignored"]
    paint[labels == Segmentation.FLOOR] = COLOURS["floor"]
    paint[labels == Segmentation.STRUCTURE] = COLOURS["structure"]
    objects = labels >= Segmentation.FIRST_OBJECT
    shades = np.asarray(OBJECT_COLOURS)
    paint[objects] = shades[(labels[objects] - Segmentation.FIRST_OBJECT) % len(shades)]
    return 0.35 * color.astype(np.float64) / 255.0 + 0.65 * paint


def _simulated(index: int) -> dict:
    sample = fusion_sample(0, index, frames_per_view=1)
    stem = next(n for n in sample.files if n.endswith(".depth.png"))[: -len(".depth.png")]
    depth = cv2.imdecode(np.frombuffer(sample.files[f"{stem}.depth.png"], np.uint8), -1) / 1e3
    color = cv2.imdecode(np.frombuffer(sample.files[f"{stem}.color.png"], np.uint8), 1)
    intrinsics = json.loads(sample.files[f"{stem}.intrinsics.json"])
    truth_plane = floor_plane_from_pose(json.loads(sample.files[f"{stem}.pose.json"]))
    masks = next(
        v for n, v in sample.files.items() if n.startswith("truth/") and n.endswith(".npz")
    )
    target = np.load(io.BytesIO(masks))["object"].astype(bool) & (depth > 0)
    start = time.perf_counter()
    segmentation = segment_frame(back_project(depth, intrinsics), truth_plane)
    elapsed = time.perf_counter() - start
    angle = np.degrees(np.arccos(np.clip(segmentation.floor_plane[:3] @ truth_plane[:3], -1, 1)))
    return {
        "name": stem,
        "best_iou": max((_iou(h.mask, target) for h in segmentation.hypotheses), default=0.0),
        "hypotheses": len(segmentation.hypotheses),
        "floor_angle_deg": float(angle),
        "floor_offset_m": float(abs(segmentation.floor_plane[3] - truth_plane[3])),
        "ms": elapsed * 1e3,
        "_overlay": _overlay(cv2.cvtColor(color, cv2.COLOR_BGR2RGB), segmentation.labels),
    }


def _real(name: str, folder: Path) -> dict:
    import open3d as o3d

    cloud = o3d.t.io.read_point_cloud(str(folder / f"{name}.pcd"), remove_nan_points=False)
    points = cloud.point["positions"].numpy().reshape(480, 640, 3).astype(np.float64)
    labels = cloud.point["label"].numpy().reshape(480, 640)
    colors = cloud.point["colors"].numpy().reshape(480, 640, 3)
    colors = colors if colors.dtype == np.uint8 else np.clip(colors * 255, 0, 255).astype(np.uint8)
    table = (labels >= 1) & (labels <= 9)
    objects = labels >= 20
    start = time.perf_counter()
    segmentation = segment_frame(points, fit_plane(points[table], np.array([0.0, -1.0, 0.0])))
    elapsed = time.perf_counter() - start
    ids = np.unique(labels[objects] // 10)
    best, owners = [], []
    for obj in ids:
        mask = objects & (labels // 10 == obj)
        ious = [_iou(h.mask, mask) for h in segmentation.hypotheses]
        best.append(max(ious, default=0.0))
        owners.append(int(np.argmax(ious)) if max(ious, default=0.0) > 0 else -1)
    hypotheses_with_objects = len({o for o in owners if o >= 0})
    return {
        "name": name,
        "objects": len(ids),
        "hypotheses": len(segmentation.hypotheses),
        "table_removed": float((segmentation.labels[table] == Segmentation.FLOOR).mean()),
        "objects_kept": float((segmentation.labels[objects] >= Segmentation.FIRST_OBJECT).mean()),
        "best_iou": [round(v, 3) for v in best],
        "mean_best_iou": float(np.mean(best)) if best else 0.0,
        "objects_per_hypothesis": len(ids) / max(hypotheses_with_objects, 1),
        "ms": elapsed * 1e3,
        "_overlay": _overlay(colors, segmentation.labels),
    }


def run(out_dir: Path, reduced: bool = False, real: Path = REAL_DATA) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    n_samples = len(fusion_catalogue()) * 6
    step = n_samples // 6 if reduced else 5
    simulated = [_simulated(index) for index in range(0, n_samples, step)]
    folder = real / "pcl_data" / "mosd"
    frames = MOSD_FRAMES[:4] if reduced else MOSD_FRAMES
    measured = [_real(name, folder) for name in frames] if folder.is_dir() else []

    def median(rows, key):
        return float(np.median([r[key] for r in rows])) if rows else None

    report = {
        "setup": {
            "simulated_frames": len(simulated),
            "real_frames": len(measured),
            "reduced": reduced,
        },
        "simulated": {
            "median_best_iou": median(simulated, "best_iou"),
            "share_best_iou_over_0.8": float(np.mean([r["best_iou"] > 0.8 for r in simulated])),
            "median_floor_angle_deg": median(simulated, "floor_angle_deg"),
            "median_floor_offset_m": median(simulated, "floor_offset_m"),
            "median_ms": median(simulated, "ms"),
            "frames": [{k: v for k, v in r.items() if not k.startswith("_")} for r in simulated],
        },
        "real": {
            "median_table_removed": median(measured, "table_removed"),
            "median_objects_kept": median(measured, "objects_kept"),
            "median_ms": median(measured, "ms"),
            "frames": [{k: v for k, v in r.items() if not k.startswith("_")} for r in measured],
        },
    }
    # A frame where objects stand apart, and ones where they touch and merge (Sec. 2.1).
    shown = simulated[:3] + [r for r in measured if r["name"] in SHOWN_REAL]
    fig, axes = figure(ncols=len(shown), size=(3.2 * len(shown), 2.8))
    for ax, row in zip(axes, shown, strict=True):
        ax.imshow(row["_overlay"])
        ax.set_title(row["name"], fontsize=8)
        ax.axis("off")
    fig.suptitle("green floor / table, beige structure, blue objects, white ignored", fontsize=9)
    save_png(fig, out_dir / "segmentation.png")
    (out_dir / "segmentation.json").write_text(json.dumps(report, indent=1) + "\n")
    return report
