"""HOG-LBP features for reclassification (paper 000, Section IV), side by side with
scikit-image run once per window in a Python loop, which is what a user would write.

    .venv/bin/python bench/bench_hog_lbp.py [--repeats 15] [--no-write] [--strict]

2000 float32 BA-like windows of 32 x 32 (chair) and of 28 x 56 (sofa), and 100 boxes
from a 361 x 361 BA image of the benchmark room (window_stack + hog_lbp). Writes
section "hog-lbp" of docs/PERFORMANCE.md. Prints "missed" for a target that is missed;
exits 1 on a missed target only with --strict.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np
from skimage.feature import hog as skimage_hog
from skimage.feature import local_binary_pattern

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, median_ms, update_section  # noqa: E402
from scenes import room_scan  # noqa: E402

from models.reclassify.features import (  # noqa: E402
    WINDOW_SHAPES,
    hog_lbp,
    hog_lbp_size,
    window_stack,
)
from models.reclassify.hog import hog  # noqa: E402
from models.reclassify.lbp import lbp_histograms  # noqa: E402
from models.scan.bearing_angle import bearing_angle_image  # noqa: E402

#: Issue targets: HOG >= 10x the scikit-image loop; 100 boxes (features included) <= 20 ms.
TARGET_HOG_SPEEDUP = 10.0
TARGET_BOXES_MS = 20.0
N_WINDOWS, N_BOXES = 2000, 100


def skimage_hogs(windows):
    return np.array(
        [skimage_hog(w, pixels_per_cell=(8, 8), cells_per_block=(3, 3)) for w in windows]
    )


def skimage_lbps(windows, cell=8):
    """local_binary_pattern per window, then np.histogram per cell (density: sums to 1)."""
    out = []
    with warnings.catch_warnings():  # "floating-point images may give unexpected results"
        warnings.simplefilter("ignore", UserWarning)
        for w in windows:
            codes = local_binary_pattern(w, P=8, R=1, method="uniform")
            rows, cols = w.shape[0] // cell, w.shape[1] // cell
            out.append(
                np.concatenate(
                    [
                        np.histogram(
                            codes[r * cell : (r + 1) * cell, c * cell : (c + 1) * cell],
                            bins=10,
                            range=(0, 10),
                            density=True,
                        )[0]
                        for r in range(rows)
                        for c in range(cols)
                    ]
                )
            )
    return np.array(out)


def skimage_boxes(image, boxes, shape):
    """The user's version: round each box, crop, cv2.resize INTER_AREA, scikit-image."""
    windows = []
    for x0, y0, x1, y1 in boxes:
        x0, y0 = max(int(np.floor(x0)), 0), max(int(np.floor(y0)), 0)
        x1, y1 = min(int(np.ceil(x1)), image.shape[1]), min(int(np.ceil(y1)), image.shape[0])
        crop = image[y0:y1, x0:x1]
        windows.append(cv2.resize(crop, shape[::-1], interpolation=cv2.INTER_AREA))
    windows = np.array(windows)
    return np.hstack([skimage_hogs(windows), skimage_lbps(windows)])


def ba_image():
    """361 x 361 BA image of the benchmark room, NaN (no return) set to 0 as detection does."""
    return np.nan_to_num(bearing_angle_image(room_scan(361, 361)), nan=0.0)


def ba_windows(image, shape, n, rng):
    """``n`` float32 windows cut at random places of the BA image, plus noise so that the
    windows differ (the room alone has large smooth walls)."""
    rows, cols = shape
    r = rng.integers(0, image.shape[0] - rows, n)
    c = rng.integers(0, image.shape[1] - cols, n)
    windows = np.stack([image[i : i + rows, j : j + cols] for i, j in zip(r, c, strict=True)])
    noise = rng.normal(0, 0.05, windows.shape).astype(np.float32)
    return np.clip(windows + noise, 0, np.pi).astype(np.float32)


def random_boxes(image, n, rng):
    """Fractional boxes of 20 .. 120 px, some reaching past the border."""
    size = rng.uniform(20, 120, (n, 2))
    corner = rng.uniform(-10, image.shape[1] - 10, (n, 2))
    return np.hstack([corner, corner + size])


def run(repeats: int) -> tuple[str, dict[str, float]]:
    rng = np.random.default_rng(0)
    image = ba_image()
    peer_repeats = max(3, repeats // 5)
    lines, timings = [], {}
    for name, shape in WINDOW_SHAPES.items():
        windows = ba_windows(image, shape, N_WINDOWS, rng)
        label = f"{N_WINDOWS} x {shape[0]} x {shape[1]} ({name})"
        for task, ours, peer, peer_name in (
            ("HOG", hog, skimage_hogs, "`skimage.feature.hog` per window"),
            (
                "LBP histograms",
                lbp_histograms,
                skimage_lbps,
                "`local_binary_pattern` + `np.histogram` per cell, per window",
            ),
            (
                "HOG-LBP",
                hog_lbp,
                lambda w: np.hstack([skimage_hogs(w), skimage_lbps(w)]),
                "both of the above",
            ),
        ):
            ours_ms = median_ms(lambda o=ours, w=windows: o(w), repeats=repeats)
            peer_ms = median_ms(lambda p=peer, w=windows: p(w), repeats=peer_repeats, warmup=1)
            error = float(np.abs(ours(windows) - peer(windows)).max())
            timings[f"{task} {name}"] = ours_ms
            timings[f"{task} {name} speed-up"] = peer_ms / ours_ms
            lines.append(
                f"| {task}, {label} | {ours_ms:.1f} | {peer_name} | {peer_ms:.1f} | "
                f"{peer_ms / ours_ms:.1f}x | max difference {error:.1e} |"
            )
    for name, shape in WINDOW_SHAPES.items():
        boxes = random_boxes(image, N_BOXES, rng)
        ours_ms = median_ms(lambda b=boxes, s=shape: hog_lbp(window_stack(image, b, s)), repeats)
        peer_ms = median_ms(lambda b=boxes, s=shape: skimage_boxes(image, b, s), peer_repeats, 1)
        timings[f"boxes {name}"] = ours_ms
        lines.append(
            f"| {N_BOXES} boxes of a 361 x 361 BA image -> {shape[0]} x {shape[1]} "
            f"({hog_lbp_size(shape)} features): `window_stack` + `hog_lbp` | {ours_ms:.1f} | "
            f"rounded box, `cv2.resize` INTER_AREA, both scikit-image loops | {peer_ms:.1f} | "
            f"{peer_ms / ours_ms:.1f}x | (fractional boxes: not the same windows) |"
        )
    hog_speedups = [timings[f"HOG {name} speed-up"] for name in WINDOW_SHAPES]
    box_ms = [timings[f"boxes {name}"] for name in WINDOW_SHAPES]
    hog_met = min(hog_speedups) >= TARGET_HOG_SPEEDUP
    boxes_met = max(box_ms) <= TARGET_BOXES_MS
    timings["met"] = float(hog_met and boxes_met)
    markdown = "\n".join(
        [
            "## HOG-LBP features (reclassification)",
            "",
            f"Machine: {machine()}. Median of {repeats} runs (peers: of {peer_repeats}), "
            "`OMP_NUM_THREADS=1` advised; `bench/bench_hog_lbp.py`. Windows are float32 "
            "crops of the benchmark room's 361 x 361 BA image plus noise; scikit-image runs "
            "once per window in a Python loop, as a user would.",
            "",
            "| task | scandet ms | peer | peer ms | speed-up | check |",
            "|---|---|---|---|---|---|",
            *lines,
            "",
            f"Targets (issue 5): HOG >= {TARGET_HOG_SPEEDUP:.0f}x the scikit-image loop: "
            + ", ".join(f"{s:.1f}x" for s in hog_speedups)
            + f", {'met' if hog_met else 'missed'}; {N_BOXES} boxes with features <= "
            f"{TARGET_BOXES_MS:.0f} ms: "
            + ", ".join(f"{ms:.1f} ms" for ms in box_ms)
            + f", {'met' if boxes_met else 'missed'} (the classifier is not included).",
        ]
    )
    return markdown, timings


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--no-write", action="store_true", help="print only")
    parser.add_argument("--strict", action="store_true", help="exit 1 when a target is missed")
    args = parser.parse_args()
    markdown, timings = run(args.repeats)
    print(markdown)
    if not args.no_write:
        update_section("hog-lbp", markdown)
    if not timings["met"]:
        print("\nmissed: see the targets line above")
        return 1 if args.strict else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
