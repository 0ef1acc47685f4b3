"""Scan -> points, depth (+ hole filling) and BA images on a 361 x 400 scan, side by
side with the plain references a user would otherwise write or pick.

    .venv/bin/python bench/bench_scan_images.py [--repeats 30] [--no-write]

Writes its table into docs/PERFORMANCE.md (section "scan-images").
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, median_ms, update_section  # noqa: E402
from scenes import room_scan  # noqa: E402

from models.scan.bearing_angle import Direction, bearing_angle_image  # noqa: E402
from models.scan.geometry import organized_points  # noqa: E402
from models.scan.hole_filling import fill_holes  # noqa: E402
from models.scan.images import depth_image  # noqa: E402

# Paper 000, section III-D: C++ on a 2-core 2.33 GHz CPU.
PAPER_MS = {"ba": 70.0, "depth": 50.0}
TARGET_MS = {"ba": 2.0, "depth": 5.0}


def textbook_points(scan):
    """Eq. (1) written the obvious way: float64 meshgrids, then transposed to image layout."""
    theta, phi = np.meshgrid(scan.theta, scan.phi)
    rho = np.where(scan.valid, scan.range, np.nan).astype(np.float64)
    x = rho * np.cos(theta) * np.sin(phi - scan.epsilon) + scan.c * np.sin(phi)
    y = rho * np.cos(theta) * np.cos(phi - scan.epsilon) + scan.c * np.cos(phi)
    z = rho * np.sin(theta)
    return scan.to_image(np.stack([x, y, z], axis=-1))


def textbook_hole_filling(image, valid):
    """The recursive valid-median filter with numpy's nanmedian over full 5x5 windows."""
    filled = np.where(valid, image, np.nan)
    passes = 0
    while np.isnan(filled).any():
        windows = sliding_window_view(np.pad(filled, 2, constant_values=np.nan), (5, 5))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows stay holes
            medians = np.nanmedian(windows, axis=(-2, -1))
        holes = np.isnan(filled)
        filled[holes] = medians[holes]
        passes += 1
    return filled, passes


def textbook_bearing_angle(scan, rho_image):
    """Scaramuzza's arccos formula along the scan line, float64."""
    rho_q = np.full_like(rho_image, np.nan)
    rho_q[1:] = rho_image[:-1]
    delta = np.abs(np.diff(scan.image_theta, prepend=np.nan))[:, None]
    p, q = rho_image, rho_q
    with np.errstate(invalid="ignore"):
        return np.arccos(
            (p - q * np.cos(delta)) / np.sqrt(p * p + q * q - 2 * p * q * np.cos(delta))
        )


def textbook_bearing_angle_3d(points, origins, offset):
    """Angle between beam and segment from 3-D points, arccos of normalised dot, float64."""
    d_row, d_col = offset
    q = np.full_like(points, np.nan)
    n_rows, n_cols = points.shape[:2]
    dst = (
        slice(max(0, -d_row), n_rows - max(0, d_row)),
        slice(max(0, -d_col), n_cols - max(0, d_col)),
    )
    src = (
        slice(max(0, d_row), n_rows - max(0, -d_row)),
        slice(max(0, d_col), n_cols - max(0, -d_col)),
    )
    q[dst] = points[src]
    back, seg = origins[None, :, :] - points, q - points
    with np.errstate(invalid="ignore"):
        cosine = np.einsum("ijk,ijk->ij", back, seg) / (
            np.linalg.norm(back, axis=-1) * np.linalg.norm(seg, axis=-1)
        )
        return np.arccos(np.clip(cosine, -1, 1))


def run(repeats: int) -> tuple[str, dict]:
    scan = room_scan(n_beam=361, n_rot=400)
    rho_image = scan.to_image(np.where(scan.valid, scan.range, np.nan)).astype(np.float64)
    valid_image = scan.to_image(scan.valid)
    filled = depth_image(scan)
    origins = np.stack([scan.c * np.sin(scan.phi), scan.c * np.cos(scan.phi), 0 * scan.phi], -1)
    points64 = textbook_points(scan)

    # Outputs agree before anything is timed.
    reference, reference_passes = textbook_hole_filling(rho_image, valid_image)
    assert reference_passes == filled.hole_fill_passes
    np.testing.assert_allclose(filled.metres, reference, rtol=1e-6)
    np.testing.assert_allclose(organized_points(scan), points64, atol=1e-5, equal_nan=True)
    ba_error = np.nanmax(
        np.abs(bearing_angle_image(scan) - textbook_bearing_angle(scan, rho_image))
    )
    ba3_error = max(
        np.nanmax(
            np.abs(
                bearing_angle_image(scan, d)
                - textbook_bearing_angle_3d(points64, origins, d.offset)
            )
        )
        for d in Direction
    )

    rows = []
    timings = {}

    def add(task, ours_name, ours, peer_name, peer, note=""):
        ours_ms, peer_ms = median_ms(ours, repeats), median_ms(peer, max(3, repeats // 5))
        timings[task] = ours_ms
        rows.append(
            f"| {task} | {ours_name} | {ours_ms:.2f} | {peer_name} | {peer_ms:.2f} | "
            f"{peer_ms / ours_ms:.1f}x | {note} |"
        )

    add(
        "Eq. (1) -> organized points",
        "`organized_points`",
        lambda: organized_points(scan),
        "numpy meshgrid, float64",
        lambda: textbook_points(scan),
        "same points (1e-5 m)",
    )
    add(
        "depth + hole filling",
        "`depth_image(fill=True)`",
        lambda: depth_image(scan),
        "numpy `nanmedian` over 5x5 windows, recursive",
        lambda: textbook_hole_filling(rho_image, valid_image),
        f"identical output, {filled.hole_fill_passes} passes",
    )
    add(
        "depth + hole filling",
        "`depth_image(fill=True)`",
        lambda: depth_image(scan),
        "`scipy.ndimage.median_filter` 5x5, one pass",
        lambda: ndimage.median_filter(rho_image, 5),
        "for scale only: peer takes holes as values",
    )
    add(
        "depth + hole filling",
        "`depth_image(fill=True)`",
        lambda: depth_image(scan),
        "`cv2.medianBlur` 5x5 float32, one pass",
        lambda: cv2.medianBlur(rho_image.astype(np.float32), 5),
        "for scale only: peer takes holes as values",
    )
    add(
        "BA, scan line (default)",
        "`bearing_angle_image`",
        lambda: bearing_angle_image(scan),
        "arccos law of cosines, float64",
        lambda: textbook_bearing_angle(scan, rho_image),
        f"max difference {ba_error:.1e} rad",
    )
    add(
        "BA, four directions",
        "`bearing_angle_image` x 4",
        lambda: [bearing_angle_image(scan, d) for d in Direction],
        "3-D arccos of normalised dot, float64, x 4",
        lambda: [textbook_bearing_angle_3d(points64, origins, d.offset) for d in Direction],
        f"max difference {ba3_error:.1e} rad",
    )
    add(
        "BA, one off-scan-line direction",
        "`bearing_angle_image(horizontal)`",
        lambda: bearing_angle_image(scan, Direction.horizontal),
        "3-D arccos of normalised dot, float64",
        lambda: textbook_bearing_angle_3d(points64, origins, Direction.horizontal.offset),
        "",
    )

    # Worst case the service accepts: the largest scan (SCANDET_MAX_SCAN_CELLS) with a
    # single valid return, so hole filling runs max(n) / 2 passes over the whole image.
    side = 2048
    lonely = np.zeros((side, side), bool)
    lonely[0, 0] = True
    worst_ms = median_ms(lambda: fill_holes(np.ones((side, side), np.float32), lonely), 1, 0)

    ba_ms, depth_ms = timings["BA, scan line (default)"], timings["depth + hole filling"]
    verdict = lambda ms, target: "met" if ms <= target else "MISSED"  # noqa: E731
    markdown = "\n".join(
        [
            "## Scan images (361 x 400 scan)",
            "",
            f"Machine: {machine()}. Median of {repeats} runs (peers: of {max(3, repeats // 5)}); "
            "`bench/bench_scan_images.py`. The scan is an analytic 8 x 6 x 3 m room with 1 cm "
            f"noise and {1 - scan.valid_fraction:.1%} missing returns in clusters.",
            "",
            "| task | scandet | ms | peer | ms | speed-up | check |",
            "|---|---|---|---|---|---|---|",
            *rows,
            "",
            f"Targets (issue 2): BA <= {TARGET_MS['ba']:.0f} ms: {ba_ms:.2f} ms, "
            f"{verdict(ba_ms, TARGET_MS['ba'])}; depth + hole filling <= "
            f"{TARGET_MS['depth']:.0f} ms: {depth_ms:.2f} ms, "
            f"{verdict(depth_ms, TARGET_MS['depth'])}. The paper reports "
            f"~{PAPER_MS['ba']:.0f} ms (BA) and ~{PAPER_MS['depth']:.0f} ms (depth) in C++ on a "
            "2-core 2.33 GHz CPU.",
            "",
            "`cv2.medianBlur` is the faster primitive for one plain 5x5 median over the whole "
            "image, but it takes holes as values and cannot skip them; a hole-aware filling "
            "built from numpy's `nanmedian` is the reference in the second row.",
            "",
            f"Worst case the service accepts: hole filling a {side} x {side} scan (the default "
            f"`SCANDET_MAX_SCAN_CELLS`) that has a single valid return takes "
            f"{worst_ms / 1000:.1f} s ({side // 2} passes; the cost is linear in the hole's "
            "area because passes after the first only look around the last frontier).",
        ]
    )
    return markdown, timings


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    markdown, timings = run(args.repeats)
    print(markdown)
    if not args.no_write:
        update_section("scan-images", markdown)
    met = timings["BA, scan line (default)"] <= TARGET_MS["ba"] and (
        timings["depth + hole filling"] <= TARGET_MS["depth"]
    )
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
