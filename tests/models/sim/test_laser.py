"""The rotating-laser simulator against closed-form geometry and its own noise model."""

import numpy as np
import open3d as o3d
import pytest

from models.scan.bearing_angle import bearing_angle_image
from models.scan.geometry import polar_to_cartesian
from models.sim.laser import LaserConfig, LaserPose, laser_rays, simulate_laser
from models.sim.raycast import RayCaster
from models.sim.world import Material, Part, Scene, SimObject

WHITE = Material("white", 0.9, (0.8, 0.8, 0.8))
GREY = Material("grey", 0.5, (0.5, 0.5, 0.5))
BLACK = Material("black", 0.02, (0.02, 0.02, 0.02))
SEED = 20261215

# A narrow fan keeps the tests fast; angles in degrees.
FAN = dict(theta_min_deg=-40, theta_max_deg=40, phi_min_deg=-40, phi_max_deg=40)


def slab(length, width, height, x, y, z=0.0, yaw=0.0, material=GREY, label="box"):
    """A box of (length along its x, width along y, height) with its footprint centred at
    (x, y) and its bottom at z, turned by yaw."""
    mesh = o3d.geometry.TriangleMesh.create_box(length, width, height)
    mesh.translate((-length / 2, -width / 2, 0.0))
    return SimObject(label, "slab", [Part(mesh, material)], (length, width, height), (x, y, z), yaw)


def wall_ahead(position, heading, distance, material=WHITE):
    """A 40 m x 20 m wall whose near face is ``distance`` ahead of ``position`` along
    ``heading``, perpendicular to it."""
    forward = np.array([np.cos(heading), np.sin(heading)])
    centre = np.asarray(position[:2]) + (distance + 0.05) * forward
    return slab(
        0.1, 40.0, 20.0, *centre, z=position[2] - 10.0, yaw=heading, material=material, label="wall"
    )


def box_before_wall():
    """Sensor at the origin 1 m up looking along +x: a wall 4 m ahead, a 0.6 m box 2 m
    ahead standing on the floor."""
    pose = LaserPose((0.0, 0.0, 1.0), heading=0.0)
    objects = [
        wall_ahead(pose.position, pose.heading, 4.0),
        slab(0.6, 0.6, 1.2, 2.3, 0.013, 0.4, material=GREY),
        slab(10, 10, 0.1, 2.0, 0.0, -0.1, material=GREY, label="floor"),
    ]
    return Scene(objects, (-5, -5, 5, 5), 3.0), pose


def eq1_wall_ranges(config, distance):
    """rho solving y(rho) = distance in Eq. (1): rho cos t cos(p - e) + c cos p = D."""
    theta, phi, eps = config.theta_rad, config.phi_rad, config.epsilon_rad
    return (distance - config.c_m * np.cos(phi)[:, None]) / (
        np.cos(theta)[None, :] * np.cos(phi - eps)[:, None]
    )


def sensor_rotation(heading, pitch, roll):
    """The pose convention written out independently: sensor +y along the heading,
    +x to its right, z up; then pitch about x and roll about y."""
    right = [np.sin(heading), -np.cos(heading), 0.0]
    forward = [np.cos(heading), np.sin(heading), 0.0]
    level = np.column_stack([right, forward, [0.0, 0.0, 1.0]])
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    about_x = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    about_y = np.array([[cr, 0, sr], [0, 1, 0], [-sr, 0, cr]])
    return level @ about_x @ about_y


def test_default_config_is_the_lms200_on_its_platform():
    config = LaserConfig()
    assert config.shape == (361, 361)
    np.testing.assert_allclose(np.rad2deg(config.theta_rad[[0, -1]]), [-90, 90])
    np.testing.assert_allclose(np.rad2deg(np.diff(config.phi_rad)), 0.5)
    assert (config.c_m, config.epsilon_deg, config.max_range_m) == (0.010, 4.0, 8.0)
    cm = LaserConfig.cm_mode()
    assert (cm.max_range_m, cm.range_resolution_m) == (80.0, 0.010)


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_noiseless_wall_ranges_follow_eq1_closed_form(heading):
    config = LaserConfig.noiseless(**FAN)
    pose = LaserPose((1.0, -2.0, 1.2), heading)
    scene = Scene([wall_ahead(pose.position, heading, 3.0)], (-9, -9, 9, 9), 20.0)
    capture = simulate_laser(scene, pose, config, SEED)
    expected = eq1_wall_ranges(config, 3.0)
    assert capture.scan.valid.all()
    np.testing.assert_allclose(capture.scan.range, expected, rtol=2e-6, atol=2e-6)
    np.testing.assert_array_equal(capture.true_range, capture.scan.range)
    assert (capture.instance == 0).all() and not capture.mixed.any()


def test_noiseless_wall_bearing_angle_is_right_angle_plus_theta():
    config = LaserConfig.noiseless(c_m=0.0, epsilon_deg=0.0, **FAN)
    pose = LaserPose((0.5, 0.5, 1.0), 0.4)
    scene = Scene([wall_ahead(pose.position, pose.heading, 3.0)], (-9, -9, 9, 9), 20.0)
    scan = simulate_laser(scene, pose, config, SEED).scan
    ba = bearing_angle_image(scan)
    expected = np.broadcast_to((np.pi / 2 + scan.image_theta)[1:, None], ba[1:].shape)
    # Ray casting in float32 leaves ~1e-6 m on the ranges: ~2e-4 rad at 0.5 deg spacing.
    np.testing.assert_allclose(ba[1:], expected, atol=5e-4)


def test_eq1_round_trip_equals_raycast_hits_in_sensor_frame():
    """polar_to_cartesian of the simulated ranges gives the ray-cast hit points,
    brought into the sensor frame with the pose convention written out above."""
    scene, _ = box_before_wall()
    pose = LaserPose((0.2, -0.3, 0.9), heading=0.25, pitch=0.03, roll=-0.02)
    config = LaserConfig.noiseless(**FAN)
    capture = simulate_laser(scene, pose, config, SEED)

    theta, phi, eps, c = config.theta_rad, config.phi_rad, config.epsilon_rad, config.c_m
    origin = c * np.stack([np.sin(phi), np.cos(phi), 0 * phi], 1)[:, None, :]
    direction = np.stack(
        np.broadcast_arrays(
            np.cos(theta)[None, :] * np.sin(phi - eps)[:, None],
            np.cos(theta)[None, :] * np.cos(phi - eps)[:, None],
            np.sin(theta)[None, :],
        ),
        axis=-1,
    )
    rotation = sensor_rotation(pose.heading, pose.pitch, pose.roll)
    np.testing.assert_allclose(pose.rotation(), rotation, atol=1e-12)
    world_origin = np.broadcast_to(origin, direction.shape) @ rotation.T + pose.position
    world_direction = direction @ rotation.T
    hits = RayCaster(scene).cast(world_origin.reshape(-1, 3), world_direction.reshape(-1, 3))
    hit_world = hits.points(world_origin.reshape(-1, 3), world_direction.reshape(-1, 3))
    hit_sensor = ((hit_world - pose.position) @ rotation).reshape(direction.shape)

    scan = capture.scan
    assert scan.valid.mean() > 0.5
    points = polar_to_cartesian(scan.range, scan.theta, scan.phi, scan.c, scan.epsilon, np.float64)
    valid = scan.valid
    np.testing.assert_allclose(points[valid], hit_sensor[valid], atol=2e-5)
    in_range = hits.hit & (hits.distance <= config.max_range_m)
    np.testing.assert_array_equal(valid, in_range.reshape(valid.shape))
    hit_world = hit_world.reshape(points.shape)
    np.testing.assert_allclose(capture.points_world()[valid], hit_world[valid], atol=2e-5)


def test_laser_rays_are_the_capture_geometry():
    scene, pose = box_before_wall()
    config = LaserConfig.noiseless(**FAN)
    capture = simulate_laser(scene, pose, config, SEED)
    origins, directions = laser_rays(pose, config)
    hits = RayCaster(scene).cast(origins, directions)
    np.testing.assert_array_equal(hits.instance.reshape(config.shape), capture.instance)


def flat_wall_capture(material, distance, config, seed=SEED):
    pose = LaserPose((0.0, 0.0, 1.0), heading=0.3)
    scene = Scene([wall_ahead(pose.position, pose.heading, distance, material)], (-9, -9, 9, 9), 20)
    return simulate_laser(scene, pose, config, seed)


def test_range_noise_matches_the_configured_sigma():
    narrow = dict(
        theta_min_deg=-15,
        theta_max_deg=15,
        phi_min_deg=-15,
        phi_max_deg=15,
        theta_step_deg=0.25,
        phi_step_deg=0.25,
    )
    config = LaserConfig(**narrow)
    capture = flat_wall_capture(WHITE, 3.0, config)
    valid = capture.scan.valid
    assert valid.mean() > 0.99
    error = (capture.scan.range - capture.true_range)[valid].astype(np.float64)
    # The wall is the plane y = 3 in the sensor frame: cos(incidence) = cos t cos(p - e).
    cos_i = np.cos(config.theta_rad)[None, :] * np.cos(config.phi_rad - config.epsilon_rad)[:, None]
    sigma = config.range_sigma(capture.true_range, WHITE.reflectance * cos_i)[valid]
    expected = np.sqrt(np.mean(sigma**2) + config.range_resolution_m**2 / 12)
    assert abs(error.std() - expected) < 0.2 * expected
    assert abs(error.mean()) <= config.systematic_error_m + 4 * expected / np.sqrt(error.size)


@pytest.mark.parametrize("config", [LaserConfig(**FAN), LaserConfig.cm_mode(**FAN)])
def test_ranges_are_multiples_of_the_resolution(config):
    capture = flat_wall_capture(GREY, 2.5, config)
    steps = capture.scan.range[capture.scan.valid] / config.range_resolution_m
    np.testing.assert_allclose(steps, np.round(steps), atol=2e-3)
    assert np.unique(np.round(steps)).size > 50  # the noise spreads over many steps


def test_black_surfaces_drop_out_more_than_white_ones():
    config = LaserConfig(**FAN)
    dropout = {}
    for material in (WHITE, BLACK):
        capture = flat_wall_capture(material, 4.0, config)
        assert (capture.true_range > 0).all()
        dropout[material.name] = 1.0 - capture.scan.valid_fraction
    assert dropout["white"] < 0.01
    assert dropout["black"] > dropout["white"] + 0.2


def test_reflectance_is_quantised_and_follows_the_material():
    config = LaserConfig(**FAN)
    white, black = (flat_wall_capture(m, 3.0, config).scan for m in (WHITE, BLACK))
    for scan in (white, black):
        values = scan.reflectance[scan.valid]
        np.testing.assert_array_equal(values, np.round(values))
        assert values.min() >= 0 and values.max() <= config.intensity_levels - 1
        assert (scan.reflectance[~scan.valid] == 0).all()
    assert np.median(white.reflectance[white.valid]) > 3 * np.median(black.reflectance[black.valid])


def test_nothing_returns_beyond_the_maximum_range():
    pose = LaserPose((0.0, 0.0, 1.0), heading=0.0)
    near = slab(0.5, 1.0, 1.0, 2.0, 0.0, 0.5, material=GREY)
    scene = Scene([near, wall_ahead(pose.position, 0.0, 9.0)], (-20, -20, 20, 20), 20.0)
    mm_mode = simulate_laser(scene, pose, LaserConfig(**FAN), SEED)
    far = mm_mode.true_range > 8.0
    assert far.mean() > 0.5
    assert (mm_mode.scan.range[far] == 0).all()
    assert mm_mode.scan.range.max() <= 8.0
    assert mm_mode.scan.valid[mm_mode.instance == 0].mean() > 0.95
    cm_mode = simulate_laser(scene, pose, LaserConfig.cm_mode(**FAN), SEED)
    assert cm_mode.scan.valid[far].mean() > 0.95


def test_mixed_pixels_fall_between_the_surfaces_of_a_depth_edge():
    scene, pose = box_before_wall()
    config = LaserConfig(mixed_probability=1.0, edge_dropout_probability=0.0, **FAN)
    capture = simulate_laser(scene, pose, config, SEED)
    mixed = capture.mixed
    assert 10 < mixed.sum() < 0.05 * mixed.size
    # Mixed returns sit on the box's silhouette, are attributed to the nearer surface
    # and mostly lie in the gap between the box (2 m) and the wall (4 m) behind it.
    assert set(np.unique(capture.instance[mixed])) <= {1, 2}
    box_rows = (capture.instance == 1).any(axis=1)
    assert box_rows[mixed.any(axis=1)].all()
    ranges = capture.scan.range[mixed & capture.scan.valid & (capture.instance == 1)]
    horizontal = ranges * np.cos(np.deg2rad(20))
    assert np.mean((ranges > 2.1) & (horizontal < 4.0)) > 0.5


def test_noiseless_config_switches_every_random_effect_off():
    scene, pose = box_before_wall()
    config = LaserConfig.noiseless(**FAN)
    first = simulate_laser(scene, pose, config, 1)
    second = simulate_laser(scene, pose, config, 2)
    np.testing.assert_array_equal(first.scan.range, second.scan.range)
    np.testing.assert_array_equal(first.scan.reflectance, second.scan.reflectance)
    valid = first.scan.valid
    np.testing.assert_array_equal(first.scan.range[valid], first.true_range[valid])


def test_same_seed_gives_the_same_bytes():
    scene, pose = box_before_wall()
    caster = RayCaster(scene)
    config = LaserConfig(**FAN)
    one, two = (simulate_laser(scene, pose, config, 7, caster) for _ in range(2))
    for name in ("range", "reflectance"):
        assert getattr(one.scan, name).tobytes() == getattr(two.scan, name).tobytes()
    for name in ("instance", "true_range", "mixed"):
        assert getattr(one, name).tobytes() == getattr(two, name).tobytes()
    other = simulate_laser(scene, pose, config, 8, caster)
    assert other.scan.range.tobytes() != one.scan.range.tobytes()


def test_instance_image_is_where_the_noise_free_ranges_hit_the_box(inside_box):
    scene, pose = box_before_wall()
    capture = simulate_laser(scene, pose, LaserConfig.noiseless(**FAN), SEED)
    scan = capture.scan
    local = polar_to_cartesian(
        capture.true_range, scan.theta, scan.phi, scan.c, scan.epsilon, np.float64
    )
    world = pose.to_world(local)
    inside = inside_box(world, scene.objects[1])
    assert inside.sum() > 100
    np.testing.assert_array_equal(capture.instance == 1, inside)
    assert capture.instance.dtype == np.int32 and capture.true_range.dtype == np.float32


def test_full_scan_of_a_room_keeps_the_contract():
    scene, pose = box_before_wall()
    capture = simulate_laser(scene, pose, LaserConfig(), SEED)
    scan = capture.scan
    assert scan.range.shape == (361, 361) and scan.range.dtype == np.float32
    assert scan.image_shape == (361, 361)
    assert (scan.range[~scan.valid] == 0).all()
    assert capture.instance.shape == capture.true_range.shape == (361, 361)
    assert np.isclose(scan.epsilon, np.deg2rad(4.0)) and scan.c == 0.010
