"""``realism``: the simulator against the real captures of ../shared/data/real.

Laser: the three 3DTK scans (a pitching SICK LMS 2xx) against simulated scans of the
same scanner: the simulated platform rolled by -90 deg turns its rotation axis
horizontal, which is exactly the 3DTK geometry in the frame the 3DTK reader uses (x
up, y forward, z left; docs/FORMATS.md), on the 3DTK grid (360 beams of 0.5 deg, 226
pitch steps of 0.517 deg from -48.7 deg), with a 32 m range limit and 1 mm resolution
(the 3DTK coordinates are not on a 1 cm grid), in furnished simulated rooms.
Compared: RMS residual of planar patches against range, BA histograms (along the scan
line) on floors and walls, the fraction of beams without a return. RGB-D: the Kinect
frames (TUM and the Open3D PrimeSense pair) against simulated frames, the planar-patch
depth noise against depth, with the k z^2 model the simulator implements.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import cv2
import numpy as np

from models.scan.formats import read_scan
from models.scan.geometry import organized_points
from models.scan.images import render_scan_images
from models.sim.laser import LaserConfig, simulate_laser
from models.sim.laser_dataset import furnished_room_and_pose, sample_rng
from models.sim.realism import (
    binned_median,
    floor_and_wall_masks,
    histogram,
    planar_patch_noise,
)
from models.sim.rgbd import CameraConfig, CameraPose, back_project, simulate_rgbd

REAL_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"
RANGE_BINS_M = np.array([0.5, 1, 2, 4, 8, 16])
DEPTH_BINS_M = np.array([0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0])
BA_BINS = np.linspace(0, np.pi, 37)
#: The real Kinect frames: file names, depth scale (units per metre), intrinsics.
KINECT_FRAMES = (
    ("open3d_testdata/RGBD/other_formats/TUM_depth.png", 5000.0),
    ("open3d_testdata/RGBD/depth/00000.png", 1000.0),
    ("open3d_testdata/RGBD/depth/00004.png", 1000.0),
)
KINECT_INTRINSICS = {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5}


def laser_statistics(scans, up_axes) -> dict:
    """Noise-vs-range medians, floor/wall BA histograms (along the scan line) and
    invalid fraction of scans (each a PolarScan with the up direction of its sensor
    frame)."""
    ranges, rms, floor_ba, wall_ba, invalid = [], [], [], [], []
    for scan, up in zip(scans, up_axes, strict=True):
        points = organized_points(scan).astype(np.float64)
        patch_range, patch_rms = planar_patch_noise(points)
        ranges.append(patch_range)
        rms.append(patch_rms)
        floor, wall = floor_and_wall_masks(points, up)
        ba = render_scan_images(scan, fill=False).bearing_angle
        floor_ba.append(ba[floor])
        wall_ba.append(ba[wall])
        invalid.append(1 - scan.valid_fraction)
    ranges, rms = np.concatenate(ranges), np.concatenate(rms)
    return {
        "noise_vs_range_m": binned_median(ranges, rms, RANGE_BINS_M).tolist(),
        "floor_ba_hist": histogram(np.concatenate(floor_ba), BA_BINS).tolist(),
        "wall_ba_hist": histogram(np.concatenate(wall_ba), BA_BINS).tolist(),
        "invalid_fraction": float(np.mean(invalid)),
        "patches": int(ranges.size),
    }


def depth_statistics(frames) -> dict:
    """Planar-patch depth noise against depth for (depth_m, intrinsics) frames."""
    depths, rms, invalid = [], [], []
    for depth_m, intrinsics in frames:
        points = back_project(depth_m, intrinsics)
        patch_range, patch_rms = planar_patch_noise(points, window=9, stride=6)
        depths.append(patch_range)
        rms.append(patch_rms)
        invalid.append(float((depth_m <= 0).mean()))
    depths, rms = np.concatenate(depths), np.concatenate(rms)
    return {
        "noise_vs_depth_m": binned_median(depths, rms, DEPTH_BINS_M).tolist(),
        "invalid_fraction": float(np.mean(invalid)),
        "patches": int(depths.size),
    }


#: The 3DTK scanner (see the module docstring) as a LaserConfig.
THREEDTK_LIKE = LaserConfig(
    theta_min_deg=-90.0,
    theta_max_deg=89.5,
    theta_step_deg=0.5,
    phi_min_deg=-48.7,
    phi_max_deg=67.6,
    phi_step_deg=0.517,
    c_m=0.0,
    epsilon_deg=0.0,
    max_range_m=32.0,
)


def simulated_laser_scans(count: int, seed: int = 0):
    """Scans of the 3DTK-like pitching scanner in furnished simulated rooms."""
    scans = []
    for index in range(count):
        rng = sample_rng(seed, index, stream=7)
        scene, level = furnished_room_and_pose(rng)
        pose = dataclasses.replace(level, roll=-np.pi / 2)
        scans.append(simulate_laser(scene, pose, THREEDTK_LIKE, rng).scan)
    return scans


def simulated_depth_frames(count: int, seed: int = 0):
    """(depth_m, intrinsics) of simulated Kinect frames from robot poses in furnished
    rooms, the camera 0.55-0.75 m high and tilted 8-18 deg down like paper 001's."""
    config = CameraConfig()
    frames = []
    for index in range(count):
        rng = sample_rng(seed, index, stream=8)
        scene, pose = furnished_room_and_pose(rng, look_at_target=True)
        camera = CameraPose(
            position=(pose.position[0], pose.position[1], rng.uniform(0.55, 0.75)),
            yaw=pose.heading,
            pitch=-np.deg2rad(rng.uniform(8, 18)),
        )
        capture = simulate_rgbd(scene, camera, config, rng)
        frames.append((capture.depth_m.astype(np.float64), capture.intrinsics))
    return frames


def real_kinect_frames(real: Path):
    frames = []
    for name, scale in KINECT_FRAMES:
        raw = cv2.imread(str(real / name), cv2.IMREAD_UNCHANGED)
        if raw is not None:
            frames.append((raw.astype(np.float64) / scale, KINECT_INTRINSICS))
    return frames


def _plot(report: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 4 if "rgbd" in report else 3, figsize=(16, 3.6))
    centres = 0.5 * (RANGE_BINS_M[1:] + RANGE_BINS_M[:-1])
    for key, style in (("real", "o-"), ("sim", "s--")):
        laser = report["laser"][key]
        axes[0].plot(centres, np.array(laser["noise_vs_range_m"]) * 1000, style, label=key)
        ba_centres = np.rad2deg(0.5 * (BA_BINS[1:] + BA_BINS[:-1]))
        axes[1].plot(ba_centres, laser["floor_ba_hist"], style, label=key)
        axes[2].plot(ba_centres, laser["wall_ba_hist"], style, label=key)
    axes[0].set(
        xscale="log", xlabel="range (m)", ylabel="planar RMS (mm)", title="laser noise on planes"
    )
    axes[1].set(xlabel="BA (deg)", ylabel="fraction", title="BA on floors")
    axes[2].set(xlabel="BA (deg)", title="BA on walls")
    if "rgbd" in report:
        depth_centres = 0.5 * (DEPTH_BINS_M[1:] + DEPTH_BINS_M[:-1])
        for key, style in (("real", "o-"), ("sim", "s--")):
            rgbd = report["rgbd"].get(key)
            if rgbd:
                axes[3].plot(
                    depth_centres, np.array(rgbd["noise_vs_depth_m"]) * 1000, style, label=key
                )
        axes[3].plot(
            depth_centres,
            np.array(report["rgbd"]["model_sigma_m"]) * 1000,
            "k:",
            label="k z^2 (configured)",
        )
        axes[3].set(xlabel="depth (m)", ylabel="planar RMS (mm)", title="Kinect noise on planes")
    for axis in axes:
        axis.legend()
        axis.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def markdown_tables(report: dict) -> str:
    """The report as the Markdown tables of docs/SIMULATOR.md."""

    def mm(values) -> list[str]:
        return [
            "-" if value is None or not np.isfinite(value) else f"{value * 1000:.1f}"
            for value in values
        ]

    def ba_moments(histogram_values) -> str:
        weights = np.asarray(histogram_values)
        centres = np.rad2deg(0.5 * (BA_BINS[1:] + BA_BINS[:-1]))
        mean = float((weights * centres).sum())
        spread = float(np.sqrt((weights * (centres - mean) ** 2).sum()))
        return f"{mean:.0f} +- {spread:.0f}"

    laser, rgbd = report["laser"], report["rgbd"]
    ranges = [f"{a:g}-{b:g} m" for a, b in zip(RANGE_BINS_M[:-1], RANGE_BINS_M[1:], strict=True)]
    depths = [f"{a:g}-{b:g} m" for a, b in zip(DEPTH_BINS_M[:-1], DEPTH_BINS_M[1:], strict=True)]
    lines = [
        "| laser | " + " | ".join(ranges) + " | invalid | floor BA (deg) | wall BA (deg) |",
        "|---|" + "---|" * (len(ranges) + 3),
    ]
    for key in ("real", "sim"):
        side = laser[key]
        lines.append(
            f"| {key}: planar RMS (mm) | "
            + " | ".join(mm(side["noise_vs_range_m"]))
            + f" | {side['invalid_fraction']:.1%} | {ba_moments(side['floor_ba_hist'])} | "
            f"{ba_moments(side['wall_ba_hist'])} |"
        )
    lines += [
        "",
        "| Kinect | " + " | ".join(depths) + " | invalid |",
        "|---|" + "---|" * (len(depths) + 1),
    ]
    for key in ("real", "sim"):
        side = rgbd.get(key)
        if side:
            lines.append(
                f"| {key}: planar RMS (mm) | "
                + " | ".join(mm(side["noise_vs_depth_m"]))
                + f" | {side['invalid_fraction']:.1%} |"
            )
    lines.append("| configured k z^2 (mm) | " + " | ".join(mm(rgbd["model_sigma_m"])) + " | |")
    return "\n".join(lines)


def run(out_dir: Path, reduced: bool = False, real: Path = REAL_DATA) -> dict:
    """Compute both sides, write ``realism.json``, ``realism.md`` (tables) and
    ``realism.png`` into ``out_dir``."""
    if not real.is_dir():
        raise FileNotFoundError(f"the real captures are not at {real}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    real_scans = [read_scan(real / "3dtk" / f"scan00{k}.3d") for k in range(3)]
    sim_scans = simulated_laser_scans(4 if reduced else 16)
    report = {
        "laser": {
            # 3DTK's frame after reading: x up (see docs/FORMATS.md); simulation: z up.
            "real": laser_statistics(real_scans, [(1, 0, 0)] * len(real_scans)),
            "sim": laser_statistics(sim_scans, [(1, 0, 0)] * len(sim_scans)),
        },
        "range_bins_m": RANGE_BINS_M.tolist(),
        "depth_bins_m": DEPTH_BINS_M.tolist(),
    }
    kinect = real_kinect_frames(real)
    report["rgbd"] = {
        "real": depth_statistics(kinect) if kinect else None,
        "sim": depth_statistics(simulated_depth_frames(3 if reduced else 12)),
        "model_sigma_m": CameraConfig()
        .depth_sigma_m(0.5 * (DEPTH_BINS_M[1:] + DEPTH_BINS_M[:-1]))
        .tolist(),
    }
    (out_dir / "realism.json").write_text(json.dumps(report, indent=1))
    (out_dir / "realism.md").write_text(markdown_tables(report) + "\n")
    _plot(report, out_dir / "realism.png")
    return report
