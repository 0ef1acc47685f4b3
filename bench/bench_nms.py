"""Greedy NMS: ours against OpenCV's ``cv2.dnn.NMSBoxes``, on the candidate counts a scan gives.

    .venv/bin/python bench/bench_nms.py [--repeats 5] [--no-write]

A whole-scan detection runs one NMS per class over the peaks of all pyramid levels:
20-130 above threshold 0 on a gated dut3d scan (unsmoothed score maps; smoothed, about 50
above -2), about 1000 with the gates skipped, and
tens of thousands at a very low threshold. Two synthetic candidate sets (seeded):

* ``scattered``: boxes of 10-60 px anywhere in a 722 x 722 image (a 2x pyramid level),
  normal scores;
* ``peaks``: one 40 x 40 box on every fourth pixel of that image, as the local maxima of
  a score map at a threshold below all its values, normal scores.

Writes section "nms" of docs/PERFORMANCE.md.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, median_ms, update_section  # noqa: E402

from models.detection.detector import DetectionSettings  # noqa: E402
from models.evaluation.boxes import nms  # noqa: E402

IMAGE_SIDE = 722
IOU = 0.5
MAX_KEPT = DetectionSettings().max_detections


def scattered(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` boxes ``(n, 4)`` of 10-60 px sides anywhere in the image, and scores."""
    corner = rng.uniform(0, IMAGE_SIDE - 60, (n, 2))
    boxes = np.hstack([corner, corner + rng.uniform(10, 60, (n, 2))])
    return boxes, rng.standard_normal(n)


def peaks(step: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A 40 x 40 box centred on every ``step``-th pixel of the image, and scores."""
    centres = np.arange(20, IMAGE_SIDE - 20, step, dtype=np.float64)
    cy, cx = (a.ravel() for a in np.meshgrid(centres, centres, indexing="ij"))
    boxes = np.stack([cx - 20, cy - 20, cx + 20, cy + 20], axis=1)
    return boxes, rng.standard_normal(len(boxes))


def opencv_nms(boxes: np.ndarray, scores: np.ndarray) -> np.ndarray:
    """``cv2.dnn.NMSBoxes`` on the same boxes: it takes (x, y, w, h) and float32 scores at
    or above a non-negative threshold, so the scores go in as their ranks (order kept
    exactly, ties by input order, as ours)."""
    ranks = np.empty(len(scores), dtype=np.float32)
    ranks[np.argsort(-scores, kind="stable")] = np.arange(len(scores), 0, -1)
    rects = np.hstack([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]])
    return np.ravel(cv2.dnn.NMSBoxes(rects, ranks, 0.0, IOU)).astype(np.intp)


def run(repeats: int) -> str:
    rng = np.random.default_rng(0)
    cases = [
        ("scattered", scattered(1000, rng)),
        ("scattered", scattered(10000, rng)),
        ("peaks", peaks(4, rng)),
    ]
    lines = []
    for name, (boxes, scores) in cases:
        ours = nms(boxes, scores, IOU)
        same = np.array_equal(ours, opencv_nms(boxes, scores))
        capped = nms(boxes, scores, IOU, MAX_KEPT)
        ours_ms = median_ms(lambda b=boxes, s=scores: nms(b, s, IOU), repeats, 1)
        peer_ms = median_ms(lambda b=boxes, s=scores: opencv_nms(b, s), repeats, 1)
        cap_ms = median_ms(lambda b=boxes, s=scores: nms(b, s, IOU, MAX_KEPT), repeats, 1)
        lines.append(
            f"| {name} | {len(boxes)} | {len(ours)} | {ours_ms:.1f} | {peer_ms:.1f} | "
            f"{peer_ms / ours_ms:.1f}x | {'same kept boxes' if same else 'DIFFERENT'} | "
            f"{cap_ms:.1f} ({len(capped)} kept, the first {len(capped)} of ours: "
            f"{np.array_equal(capped, ours[:MAX_KEPT])}) |"
        )
    return "\n".join(
        [
            "## Non-maximum suppression",
            "",
            f"Machine: {machine()}. Median of {repeats} runs; `bench/bench_nms.py`. Greedy "
            f"NMS at IoU {IOU}, `models.evaluation.boxes.nms` against OpenCV's "
            "`cv2.dnn.NMSBoxes` (the scores given as ranks: it takes float32 scores above "
            "a non-negative threshold); the candidate sets are described in the script.",
            "",
            "| candidates | boxes | kept | scandet ms | OpenCV ms | speed-up | check | "
            f"scandet, `max_kept={MAX_KEPT}` ms |",
            "|---|---|---|---|---|---|---|---|",
            *lines,
            "",
            "Ours drops the boxes each kept box suppresses, so later boxes are compared with "
            "fewer; OpenCV compares each box with every box kept so far. Both cost "
            "O(kept x boxes) at worst; `max_kept` (the detector's `max_detections`) bounds "
            "the kept count, and with it the work at a very low peak threshold.",
        ]
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    markdown = run(args.repeats)
    print(markdown)
    if not args.no_write:
        update_section("nms", markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
