"""Simulator speed: one laser scan, one RGB-D frame, the whole dut3d preset, next to
Open3D's bare ray casting of the same rays (the floor any ray-cast simulator stands on).

    .venv/bin/python bench/bench_simulator.py [--repeats 10] [--no-write] [--skip-preset]

Writes its table into docs/PERFORMANCE.md (section "simulator").
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import open3d as o3d

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, median_ms, update_section  # noqa: E402

from models.sim.laser import LaserConfig, laser_rays, simulate_laser  # noqa: E402
from models.sim.laser_dataset import furnished_room_and_pose, sample_rng  # noqa: E402
from models.sim.presets import generate  # noqa: E402
from models.sim.raycast import RayCaster  # noqa: E402
from models.sim.rgbd import CameraConfig, CameraPose, camera_rays, simulate_rgbd  # noqa: E402

TARGET_MS = {"laser": 50.0, "rgbd": 80.0, "preset_s": 180.0}


def run(repeats: int, with_preset: bool) -> tuple[str, dict]:
    rng = sample_rng(0, 0)
    scene, pose = furnished_room_and_pose(rng, look_at_target=True)
    caster = RayCaster(scene)
    config = LaserConfig()
    origins, directions = laser_rays(pose, config)
    laser_ms = median_ms(
        lambda: simulate_laser(scene, pose, config, np.random.default_rng(1), caster=caster),
        repeats,
    )
    bare = o3d.t.geometry.RaycastingScene()
    for obj in scene.objects:
        for mesh, _ in obj.world_meshes():
            bare.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    rays = o3d.core.Tensor(np.hstack([origins, directions]).astype(np.float32))
    bare_laser_ms = median_ms(lambda: bare.cast_rays(rays), repeats)

    camera = CameraConfig()
    x, y, height = pose.position
    camera_pose = CameraPose(position=(x, y, 1.0), yaw=pose.heading, pitch=np.deg2rad(-10))
    rgbd_ms = median_ms(
        lambda: simulate_rgbd(scene, camera_pose, camera, np.random.default_rng(2), caster=caster),
        repeats,
    )
    cam_origins, cam_directions = camera_rays(camera_pose, camera)
    cam_rays = o3d.core.Tensor(np.hstack([cam_origins, cam_directions]).astype(np.float32))
    bare_rgbd_ms = median_ms(lambda: bare.cast_rays(cam_rays), repeats)

    timings = {"laser": laser_ms, "rgbd": rgbd_ms}
    rows = [
        f"| one laser scan, {config.shape[0]} x {config.shape[1]} | {laser_ms:.1f} | "
        f"{bare_laser_ms:.1f} | {laser_ms / bare_laser_ms:.1f}x |",
        f"| one RGB-D frame, {camera.width} x {camera.height} | {rgbd_ms:.1f} | "
        f"{bare_rgbd_ms:.1f} | {rgbd_ms / bare_rgbd_ms:.1f}x |",
    ]
    preset_line = "The whole `dut3d` preset was not timed in this run (`--skip-preset`)."
    if with_preset:
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            manifest = generate("dut3d", Path(folder), seed=0, workers=2)
            timings["preset_s"] = time.perf_counter() - start
        preset_line = (
            f"The whole `dut3d` preset ({manifest['samples']} scans, "
            f"{sum(manifest['objects_per_class'].values())} annotated objects, two worker "
            f"processes) took {timings['preset_s']:.0f} s "
            f"(target <= {TARGET_MS['preset_s']:.0f} s)."
        )
    markdown = "\n".join(
        [
            "## Simulator",
            "",
            f"Machine: {machine()}, Open3D {o3d.__version__}. Median of {repeats} runs; "
            "`bench/bench_simulator.py`. A furnished room of "
            f"{len(scene.objects)} objects (structure included). The peer column is "
            "Open3D's `RaycastingScene.cast_rays` alone on the same rays: what is left of "
            "the simulator's time is the sensor model (sub-rays at depth edges, noise, "
            "dropouts, intensity; for the camera, shading, texture, disparity).",
            "",
            "| task | scandet ms | bare ray casting ms | overhead |",
            "|---|---|---|---|",
            *rows,
            "",
            f"Targets (issue 3): laser <= {TARGET_MS['laser']:.0f} ms: {laser_ms:.1f} ms; "
            f"RGB-D <= {TARGET_MS['rgbd']:.0f} ms: {rgbd_ms:.1f} ms. {preset_line}",
        ]
    )
    return markdown, timings


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--skip-preset", action="store_true")
    args = parser.parse_args()
    markdown, timings = run(args.repeats, not args.skip_preset)
    print(markdown)
    if not args.no_write:
        update_section("simulator", markdown)
    return 0 if all(timings[k] <= TARGET_MS[k] for k in timings) else 1


if __name__ == "__main__":
    sys.exit(main())
