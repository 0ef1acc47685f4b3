"""The Kinect simulator: pose convention, the disparity noise model, invalid pixels,
texture for SIFT, ground truth, and agreement with the laser in 3-D."""

import cv2
import numpy as np
import open3d as o3d
import pytest
from scipy.spatial import cKDTree

from models.sim import textures
from models.sim.laser import LaserConfig, LaserPose, simulate_laser
from models.sim.raycast import RayCaster
from models.sim.rgbd import (
    CameraConfig,
    CameraPose,
    camera_rays,
    depth_to_millimetres,
    simulate_rgbd,
)
from models.sim.world import Material, Part, Scene, SimObject

WHITE = Material("white", 0.9, (0.8, 0.8, 0.8))
GREY = Material("grey", 0.5, (0.5, 0.5, 0.5), "grain", 0.05)
BLACK = Material("black", 0.02, (0.03, 0.03, 0.03))
WOOD = Material("wood", 0.4, (0.45, 0.28, 0.14), "wood", 0.04)
SEED = 20261215


def slab(length, width, height, x, y, z=0.0, yaw=0.0, material=GREY, label="box"):
    """A box of (length along its x, width along y, height) with its footprint centred at
    (x, y) and its bottom at z, turned by yaw."""
    mesh = o3d.geometry.TriangleMesh.create_box(length, width, height)
    mesh.translate((-length / 2, -width / 2, 0.0))
    return SimObject(label, "slab", [Part(mesh, material)], (length, width, height), (x, y, z), yaw)


def wall_scene(distance, material=WHITE, yaw=0.0):
    """A 20 m x 10 m wall ``distance`` ahead of a camera at (0, 0, 1) looking along +x,
    turned by ``yaw`` about its centre on the optical axis."""
    wall = slab(
        0.1, 20.0, 10.0, distance + 0.05, 0.0, -4.0, yaw=yaw, material=material, label="wall"
    )
    if yaw:  # keep the face through the optical axis at ``distance``
        wall.position = (distance + 0.05 * np.cos(yaw), 0.05 * np.sin(yaw), -4.0)
    return Scene([wall], (-10, -10, 10, 10), 10.0), CameraPose((0.0, 0.0, 1.0), yaw=0.0)


def box_before_wall():
    """A 0.5 m box 1.5 m ahead of the camera (in the middle of the image), a wall at 3 m,
    the floor; camera 1 m up looking along +x."""
    objects = [
        slab(0.1, 20.0, 10.0, 3.05, 0.0, -4.0, material=GREY, label="wall"),
        slab(0.5, 0.5, 0.6, 1.75, 0.0, 0.7, material=WOOD),
        slab(10.0, 20.0, 0.1, 1.0, 0.0, -0.1, material=GREY, label="floor"),
    ]
    return Scene(objects, (-5, -10, 3, 10), 3.0), CameraPose((0.0, 0.0, 1.0), yaw=0.0)


def test_pose_convention():
    pose = CameraPose((1.0, 2.0, 1.1), yaw=np.pi / 2)
    rotation = pose.rotation()
    np.testing.assert_allclose(rotation[:, 2], [0, 1, 0], atol=1e-12)  # forward = yaw
    np.testing.assert_allclose(rotation[:, 0], [1, 0, 0], atol=1e-12)  # right of it
    np.testing.assert_allclose(rotation[:, 1], [0, 0, -1], atol=1e-12)  # image down
    up = CameraPose((0, 0, 1), yaw=0.0, pitch=0.2).rotation()[:, 2]
    assert up[2] == pytest.approx(np.sin(0.2))
    rolled = CameraPose((0, 0, 1), yaw=0.0, roll=0.1).rotation()[:, 0]
    assert rolled[2] == pytest.approx(-np.sin(0.1))  # right side down
    points = np.random.default_rng(SEED).normal(size=(5, 3))
    tilted = CameraPose((0.3, -0.2, 0.9), 0.4, -0.3, 0.05)
    np.testing.assert_allclose(tilted.to_camera(tilted.to_world(points)), points, atol=1e-12)
    assert tilted.pose_json() == pytest.approx(
        {"height_m": 0.9, "pitch_deg": np.rad2deg(-0.3), "roll_deg": np.rad2deg(0.05)}
    )


def test_camera_rays_are_the_pinhole_of_the_pose():
    config = CameraConfig()
    pose = CameraPose((0.5, -1.0, 1.2), yaw=0.3, pitch=-0.1, roll=0.02)
    origins, directions = camera_rays(pose, config)
    assert origins.shape == directions.shape == (config.height * config.width, 3)
    np.testing.assert_allclose(origins, np.broadcast_to(pose.position, origins.shape))
    np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0, atol=1e-6)
    # Through pixel (row, column) = (10, 600): back-projected and turned by the pose.
    local = np.array([(600 - config.cx) / config.fx, (10 - config.cy) / config.fy, 1.0])
    expected = pose.rotation() @ (local / np.linalg.norm(local))
    np.testing.assert_allclose(directions[10 * config.width + 600], expected, atol=1e-6)


def test_noiseless_wall_depth_is_exact():
    scene, pose = wall_scene(2.0)
    capture = simulate_rgbd(scene, pose, CameraConfig.noiseless(), SEED)
    assert capture.color.shape == (480, 640, 3) and capture.color.dtype == np.uint8
    assert capture.depth_m.shape == (480, 640) and capture.depth_m.dtype == np.float32
    assert capture.intrinsics == {
        "fx": 525.0,
        "fy": 525.0,
        "cx": 319.5,
        "cy": 239.5,
        "width": 640,
        "height": 480,
    }
    assert (capture.instance == 0).all()
    np.testing.assert_allclose(capture.depth_m, 2.0, atol=2e-5)
    np.testing.assert_array_equal(capture.depth_m, capture.true_depth)


def test_depth_outside_the_operating_range_is_invalid():
    for distance in (0.4, 5.0):
        scene, pose = wall_scene(distance)
        capture = simulate_rgbd(scene, pose, CameraConfig(), SEED)
        assert (capture.true_depth > 0).all()
        assert (capture.depth_m == 0).all()


@pytest.mark.parametrize("distance", [1.0, 3.0])
def test_depth_noise_is_k_z_squared_on_the_disparity_ladder(distance):
    """A wall turned by 50 deg spreads the true disparities over many quantisation steps,
    so noise and quantisation together must give sigma = k z^2."""
    config = CameraConfig()
    scene, pose = wall_scene(distance, yaw=np.deg2rad(50))
    capture = simulate_rgbd(scene, pose, config, SEED)
    true, depth = capture.true_depth, capture.depth_m
    near = (np.abs(true - distance) < 0.05 * distance) & (depth > 0)
    assert near.sum() > 5000
    normalised = (depth[near] - true[near]) / true[near] ** 2
    k = config.depth_noise_k_per_m
    assert abs(normalised.std() - k) < 0.25 * k
    assert abs(np.median(normalised)) < 0.25 * k
    # Depths are b f / (n / 8) for whole n.
    steps = config.baseline_m * config.fx / depth[depth > 0] / config.disparity_step_px
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-3)


def test_projector_shadow_invalidates_a_band_left_of_a_foreground_box():
    scene, pose = box_before_wall()
    config = CameraConfig.noiseless(projector_shadow=True)
    capture = simulate_rgbd(scene, pose, config, SEED)
    rows = np.flatnonzero((capture.instance == 1).any(axis=1))
    middle = rows[len(rows) // 2]
    columns = np.flatnonzero(capture.instance[middle] == 1)
    left, right = columns.min(), columns.max()
    # Shadow width = f b (1 / z_box - 1 / z_wall) = 525 * 0.075 * (1/1.5 - 1/3) = 13 px.
    band = capture.depth_m[rows[2:-2], left - 11 : left]
    assert (capture.true_depth[rows[2:-2], left - 11 : left] > 2.9).all()
    assert (band == 0).all()
    assert (capture.depth_m[rows[2:-2], left - 16 : left - 14] > 0).all()
    assert (capture.depth_m[rows[2:-2], right + 1 : right + 12] > 0).all()
    # With the default model the band is there too, beside the random edge holes.
    noisy = simulate_rgbd(scene, pose, CameraConfig(), SEED)
    assert (noisy.depth_m[rows[2:-2], left - 11 : left] == 0).mean() > 0.99


def test_dark_and_specular_surfaces_lose_more_pixels_than_white_ones():
    invalid = {}
    for material in (WHITE, BLACK, Material("chrome", 0.6, (0.6, 0.6, 0.6), specular=0.9)):
        scene, pose = wall_scene(3.0, material)
        capture = simulate_rgbd(scene, pose, CameraConfig(), SEED)
        invalid[material.name] = (capture.depth_m == 0).mean()
    assert invalid["white"] < 0.01
    assert invalid["black"] > 0.2 and invalid["chrome"] > 0.2


def test_textured_wall_gives_sift_keypoints():
    scene, pose = wall_scene(2.0, GREY)
    capture = simulate_rgbd(scene, pose, CameraConfig(), SEED)
    gray = cv2.cvtColor(capture.color, cv2.COLOR_RGB2GRAY)
    assert len(cv2.SIFT_create().detect(gray, None)) > 50
    assert gray.std() > 5


def test_every_texture_renders_and_unknown_ones_are_refused():
    flat, offsets = textures.texture_mipmaps()
    for index, name in enumerate(textures.TEXTURES):
        tile = flat[offsets[index, 0] : offsets[index, 0] + textures.TILE_TEXELS**2]
        assert 0.6 < tile.mean() < 1.2 and tile.std() > 0.02, name
        scene, pose = wall_scene(1.5, Material(name, 0.5, (0.5, 0.5, 0.5), name, 0.05))
        capture = simulate_rgbd(scene, pose, CameraConfig.noiseless(), SEED)
        assert capture.color.std() > 1, name
    with pytest.raises(ValueError, match="velvet"):
        textures.texture_index("velvet")


def test_colour_follows_the_material():
    scene, pose = wall_scene(2.0, Material("red", 0.5, (0.6, 0.05, 0.05)))
    color = simulate_rgbd(scene, pose, CameraConfig(), SEED).color.reshape(-1, 3).mean(axis=0)
    assert color[0] > 2 * color[1] and color[0] > 2 * color[2]


def test_misregistration_and_motion_blur():
    scene, pose = box_before_wall()
    config = CameraConfig.noiseless()
    still = simulate_rgbd(scene, pose, config, SEED).color.astype(int)
    shifted = simulate_rgbd(scene, pose, config.replace(misregistration_px=(4.0, 0.0)), SEED)
    np.testing.assert_array_equal(shifted.color[:, 4:], still[:, :-4])
    blurred = simulate_rgbd(scene, pose, config.replace(motion_blur_px=9.0), SEED).color
    sharpness = [
        cv2.Laplacian(cv2.cvtColor(np.uint8(c), cv2.COLOR_RGB2GRAY), cv2.CV_64F).var()
        for c in (still, blurred)
    ]
    assert sharpness[1] < 0.5 * sharpness[0]


def test_instance_image_is_the_noise_free_first_hit(inside_box):
    scene, pose = box_before_wall()
    capture = simulate_rgbd(scene, pose, CameraConfig(), SEED)
    world = capture.points_world(capture.true_depth)
    inside = inside_box(world, scene.objects[1])
    assert inside.sum() > 1000
    np.testing.assert_array_equal(capture.instance == 1, inside)
    assert capture.instance.dtype == np.int32 and capture.true_depth.dtype == np.float32


def test_same_seed_gives_the_same_bytes():
    scene, pose = box_before_wall()
    caster = RayCaster(scene)
    one, two = (simulate_rgbd(scene, pose, CameraConfig(), 3, caster) for _ in range(2))
    for name in ("color", "depth_m", "instance", "true_depth"):
        assert getattr(one, name).tobytes() == getattr(two, name).tobytes()
    other = simulate_rgbd(scene, pose, CameraConfig(), 4, caster)
    assert other.depth_m.tobytes() != one.depth_m.tobytes()
    assert other.color.tobytes() != one.color.tobytes()


def test_depth_png_millimetres():
    depth = np.array([[0.0, 1.2344, 4.5], [np.nan, -1.0, 70.0]], np.float32)
    np.testing.assert_array_equal(
        depth_to_millimetres(depth), np.array([[0, 1234, 4500], [0, 0, 65535]], np.uint16)
    )
    scene, pose = wall_scene(2.0)
    millimetres = simulate_rgbd(scene, pose, CameraConfig(), SEED).depth_mm()
    assert millimetres.dtype == np.uint16 and abs(np.median(millimetres) - 2000) <= 10


def test_laser_and_camera_agree_in_3d():
    """Both sensors in the same scene from nearby poses: every laser return the camera
    also sees lies within the sensors' noise of the camera's cloud."""
    scene, camera_pose = box_before_wall()
    caster = RayCaster(scene)
    laser_pose = LaserPose((-0.1, 0.1, 0.9), heading=0.0)
    laser = simulate_laser(scene, laser_pose, LaserConfig(), SEED, caster)
    camera = simulate_rgbd(scene, camera_pose, CameraConfig(), SEED, caster)

    laser_points = laser.points_world()[laser.scan.valid]
    camera_points = camera.points_world()[camera.depth_m > 0]
    # Laser returns inside the camera's view and depth range.
    local = camera_pose.to_camera(laser_points)
    k = camera.intrinsics
    with np.errstate(divide="ignore", invalid="ignore"):
        u = k["fx"] * local[:, 0] / local[:, 2] + k["cx"]
        v = k["fy"] * local[:, 1] / local[:, 2] + k["cy"]
    seen = (local[:, 2] > 0.6) & (local[:, 2] < 4.4)
    seen &= (u > 5) & (u < k["width"] - 5) & (v > 5) & (v < k["height"] - 5)
    assert seen.sum() > 2000
    distance, _ = cKDTree(camera_points).query(laser_points[seen])
    assert np.median(distance) < 0.02
    assert np.mean(distance < 0.05) > 0.95
