"""The height gate: a scan's floor, box edge heights, per-class spreads, which peaks it
keeps, and the detector that carries it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from models.detection.artifact import ArtifactError, read_artifact, write_artifact
from models.detection.cropped import cropped_tests, evaluate_cropped
from models.detection.detector import Detector
from models.detection.height_gate import (
    Floor,
    box_edge_heights,
    fit_height_gates,
    gate,
    scan_floor,
)
from models.detection.hough import LevelCandidates
from models.detection.training import fit_detector, ideal_boxes, load_dataset
from models.scan.formats.threedtk import read_threedtk
from models.scan.geometry import organized_points
from models.scan.polar import PolarScan
from models.scan.resample import PixelTransform
from models.sim.presets import generate

SENSOR_HEIGHT_M = 0.8
WALL_M = 4.0


def room_scan() -> PolarScan:
    """A level scan of an empty room: floor 0.8 m below the sensor, a wall 4 m away
    in every direction (beams in -40..+30 deg, 1 deg apart; 90 platform angles)."""
    theta = np.deg2rad(np.arange(-40.0, 30.5, 1.0))
    phi = np.deg2rad(np.arange(0.0, 90.0, 1.0))
    # A beam going down meets the floor at rho = h / -sin(theta) if that is before the wall.
    to_wall = WALL_M / np.cos(theta)
    with np.errstate(divide="ignore"):
        to_floor = np.where(theta < 0, SENSOR_HEIGHT_M / -np.sin(theta), np.inf)
    rho = np.minimum(to_wall, to_floor)
    return PolarScan(np.tile(rho, (len(phi), 1)).astype(np.float32), theta, phi, c=0.0)


def test_floor_of_a_room_scan_is_its_closed_form():
    scan = room_scan()
    floor = scan_floor(scan)
    # RANSAC's inliers include the wall's lowest 3 cm: a few mm of bias.
    assert floor.offset == pytest.approx(SENSOR_HEIGHT_M, abs=5e-3)
    np.testing.assert_allclose(floor.normal, [0, 0, 1], atol=3e-3)
    # Every return's height is the z of its point (Eq. 1) over the floor: 0 on the
    # floor, 4 m tan(theta) + 0.8 on the wall.
    points = organized_points(scan, dtype=np.float64)
    rows, cols = np.indices(points.shape[:2])
    heights = floor.heights(rows, cols, scan.to_image(scan.range))
    np.testing.assert_allclose(heights, points[..., 2] + SENSOR_HEIGHT_M, atol=0.01)
    theta = scan.image_theta[:, None] * np.ones(points.shape[:2])
    on_wall = np.tan(theta) * WALL_M > -SENSOR_HEIGHT_M
    np.testing.assert_allclose(heights[~on_wall], 0.0, atol=0.01)
    np.testing.assert_allclose(
        heights[on_wall], WALL_M * np.tan(theta[on_wall]) + SENSOR_HEIGHT_M, atol=0.01
    )


def tilted_floor_scan(normal, c: float, epsilon: float) -> PolarScan:
    """A scan of a floor with upward unit ``normal`` (scanner frame) 0.8 m below the
    sensor, 6 m returns where beams miss it."""
    theta = np.deg2rad(np.arange(-60.0, 10.5, 0.5))
    phi = np.deg2rad(np.arange(-60.0, 60.0, 1.0))
    # Eq. (1): p = rho u + c w; the floor is normal @ p + h = 0.
    cos_t = np.cos(theta)[None, :]
    u = np.stack(
        [
            cos_t * np.sin(phi - epsilon)[:, None],
            cos_t * np.cos(phi - epsilon)[:, None],
            np.broadcast_to(np.sin(theta)[None, :], (len(phi), len(theta))),
        ],
        axis=-1,
    )
    w = np.stack([np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=-1)[:, None, :]
    down = u @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        to_floor = -(SENSOR_HEIGHT_M + c * (w @ normal)) / down
    rho = np.where((down < -0.05) & (to_floor > 0), to_floor, 6.0)
    return PolarScan(np.minimum(rho, 6.0).astype(np.float32), theta, phi, c=c, epsilon=epsilon)


@pytest.mark.parametrize(("c", "epsilon"), [(0.0, 0.0), (0.12, np.deg2rad(4.0))])
def test_a_tilted_floor_is_a_plane(c, epsilon):
    """A scanner pitched by 3 degrees, with and without an optical-centre offset: heights
    along every beam come out of its floor plane, where a level floor would be off by
    21 cm at 4 m."""
    tilt = np.deg2rad(3.0)
    normal = np.array([0.0, np.sin(tilt), np.cos(tilt)])
    scan = tilted_floor_scan(normal, c, epsilon)
    floor = scan_floor(scan)
    np.testing.assert_allclose(floor.normal, normal, atol=1e-3)
    assert floor.offset == pytest.approx(SENSOR_HEIGHT_M, abs=5e-3)
    points = organized_points(scan, dtype=np.float64)
    rows, cols = np.indices(points.shape[:2])
    heights = floor.heights(rows, cols, scan.to_image(scan.range))
    np.testing.assert_allclose(heights, points @ normal + SENSOR_HEIGHT_M, atol=0.01)


def test_the_mirrored_floor_is_the_floor_of_the_mirrored_scan():
    """A scanner rolled by 4 and pitched by 2 degrees, with both offsets: the floor fitted
    to the mirror-image scan (``PolarScan.mirrored``) is ``Floor.mirrored`` of the scan's:
    the normal's x negated, the same heights along the mirrored beams."""
    roll, pitch = np.deg2rad(4.0), np.deg2rad(2.0)
    normal = np.array([np.sin(roll), np.sin(pitch), 1.0])
    scan = tilted_floor_scan(normal / np.linalg.norm(normal), 0.12, np.deg2rad(4.0))
    floor, of_mirror = scan_floor(scan).mirrored(), scan_floor(scan.mirrored())
    np.testing.assert_allclose(floor.normal, of_mirror.normal, atol=1e-3)
    assert floor.normal[0] < -0.05 and floor.offset == pytest.approx(of_mirror.offset, abs=2e-3)
    mirror = scan.mirrored()
    rows, cols = np.indices(mirror.image_shape)
    ranges = mirror.to_image(mirror.range)
    np.testing.assert_allclose(
        floor.heights(rows, cols, ranges), of_mirror.heights(rows, cols, ranges), atol=5e-3
    )


def test_the_floor_is_the_largest_surface_below_not_the_nearest():
    """A robot beside a long desk (sensor 1.2 m up, desk top 0.45 m below it within
    1.6 m over half the azimuth): the desk top has more returns than the floor, but less
    area."""
    theta = np.deg2rad(np.arange(-80.0, 30.1, 0.5))
    phi = np.deg2rad(np.arange(0.0, 360.0, 1.0))
    t, p = np.meshgrid(theta, phi)
    with np.errstate(divide="ignore", invalid="ignore"):
        to_floor = np.where(t < 0, 1.2 / -np.sin(t), np.inf)
        to_desk = np.where(t < 0, 0.45 / -np.sin(t), np.inf)
    on_desk = (np.degrees(p) < 180) & (to_desk * np.cos(t) < 1.6)
    rho = np.minimum(np.where(on_desk, to_desk, to_floor), 4.0 / np.cos(t))
    scan = PolarScan(rho.astype(np.float32), theta, phi, c=0.0, epsilon=0.0)
    assert np.sum(on_desk & (to_desk < 4.0 / np.cos(t))) > np.sum(~on_desk & (t < -0.3))
    assert scan_floor(scan).offset == pytest.approx(1.2, abs=0.01)


def test_a_scan_without_returns_below_the_sensor_has_no_floor():
    theta = np.deg2rad(np.arange(5.0, 30.0, 1.0))
    scan = PolarScan(np.full((10, len(theta)), 3.0, np.float32), theta, np.arange(10) * 0.01)
    assert scan_floor(scan) is None


def level_floor(elevations_deg, n_cols: int, sensor_height: float = 1.0) -> Floor:
    """The floor of a level scan with c = 0: height = rho sin(theta) + sensor height."""
    sin = np.sin(np.deg2rad(np.asarray(elevations_deg, dtype=np.float64)))
    per_metre = np.repeat(sin[:, None], n_cols, axis=1)
    return Floor(per_metre, np.full(n_cols, sensor_height), np.array([0, 0, 1.0]), sensor_height)


def test_box_edges_are_measured_at_the_box_range():
    floor = level_floor([10.0, 0.0, -10.0, -20.0], 6)
    depth = np.full((4, 6), 2.0, dtype=np.float32)
    depth[:, 3:] = np.nan
    boxes = [[0, 0, 3, 4], [0, 1.5, 2, 2.5], [0, 1, 2, 3], [-2, -3, 2, 9], [3, 0, 6, 4]]
    heights = box_edge_heights(boxes, depth, floor)
    sin = np.sin(np.deg2rad([10.0, 0.0, -10.0, -20.0]))
    # Box 0: rows 0..3 at 2 m; box 1: rows 1..2 (its edges inside rows 1 and 2); box 2:
    # rows 1..2 too (y1 = 3 is the edge after row 2); box 3 is clipped to rows 0..3.
    np.testing.assert_allclose(heights[0], [2 * sin[3] + 1, 2 * sin[0] + 1])
    np.testing.assert_allclose(heights[1], [2 * sin[2] + 1, 2 * sin[1] + 1])
    np.testing.assert_allclose(heights[2], [2 * sin[2] + 1, 2 * sin[1] + 1])
    np.testing.assert_allclose(heights[3], [2 * sin[3] + 1, 2 * sin[0] + 1])
    assert np.isnan(heights[4]).all()  # no range inside it


def test_gates_pool_the_views_of_a_class():
    heights = np.array([[0.0, 0.8], [0.1, 1.0], [0.7, 1.2], [np.nan, np.nan], [0.05, 0.9]])
    labels = np.array([1, 2, 3, 3, 1])
    label_classes = np.array([1, 1, 2, 3])  # class 1 has two views; class 3 is unmeasured
    gates = fit_height_gates(heights, labels, label_classes)
    assert gates.shape == (4, 4)
    mine = heights[[0, 1, 4]]
    expected = np.quantile(mine, (0.02, 0.98), axis=0)
    for k in (0, 1):
        np.testing.assert_allclose(gates[k], expected.T.ravel())
    np.testing.assert_allclose(gates[2], [0.7, 0.7, 1.2, 1.2])
    assert gates[3].tolist() == [-np.inf, np.inf, -np.inf, np.inf]


def test_gate_keeps_boxes_at_their_class_height():
    floor = level_floor(np.linspace(20, -40, 61), 80)  # 1 deg per row
    depth = np.full((61, 80), 2.0, dtype=np.float32)
    depth[:, 60:] = np.nan
    gates = np.array([[-0.2, 0.2, 0.6, 1.0]])  # stands on the floor, 0.6-1.0 m high
    keep = gate(gates, depth, floor, margin=0.05)
    # Rows at 2 m: row r has elevation 20 - r deg; height 2 sin(.) + 1.
    boxes = np.array(
        [
            [0, 10, 10, 51],  # top row 10 (+10 deg, 1.35 m): too high
            [0, 20, 10, 51],  # top row 20 (0 deg, 1.0 m), bottom row 50 (-30 deg, 0.0 m)
            [0, 20, 10, 40],  # bottom row 39 (-19 deg, 0.35 m): floating
            [60, 0, 70, 5],  # no range: kept
        ],
        dtype=float,
    )
    n = len(boxes)
    candidates = LevelCandidates(
        1.0, np.zeros((n, 2), int), np.ones(n, int), np.zeros(n), boxes, depth
    )
    assert keep(candidates).tolist() == [False, True, False, True]


def test_ideal_boxes_are_the_detector_boxes_around_the_objects():
    box_sizes = np.array([[28.0, 40.0], [20.0, 56.0]])
    scales = (2.0, 1.0, 0.5)
    # Fit factors min(28 / h, 56 / w): 1.0 (level 1), 0.56 (level 0.5), 1.75 (level 2).
    boxes = np.array([[10.0, 20.0, 50.0, 48.0], [0.0, 0.0, 100.0, 40.0], [5.0, 5.0, 25.0, 21.0]])
    ideal = ideal_boxes(boxes, [1, 2, 1], box_sizes, scales)
    # Centre pixels (34, 30), (20, 50), (13, 15); sizes 28 x 40, 40 x 112, 14 x 20.
    expected = [
        [30.5 - 20, 34.5 - 14, 30.5 + 20, 34.5 + 14],
        [50.5 - 56, 20.5 - 20, 50.5 + 56, 20.5 + 20],
        [15.5 - 10, 13.5 - 7, 15.5 + 10, 13.5 + 7],
    ]
    np.testing.assert_allclose(ideal, expected)


@pytest.fixture(scope="module")
def gated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dut3d_height")
    generate("dut3d", folder, seed=3, n_scenes=24, workers=1)
    dataset = load_dataset(folder)
    detector = fit_detector(
        dataset[:-4],
        n_fragments=300,
        n_rounds=20,
        n_thresholds=32,
        search="best_first",
        n_negatives=10,
        rng=0,
        use_height=True,
    )
    return folder, detector, dataset[-4:]


def test_simulated_floors_are_the_sensor_heights(gated):
    folder, _, test = gated
    for item in test:
        sensor = json.loads((folder / "truth" / f"{item.name}.json").read_text())["sensor"]
        assert item.floor.offset == pytest.approx(sensor["position"][2], abs=0.02)
        assert item.floor.normal[2] > np.cos(np.deg2rad(1.0))  # the simulated laser is level


def test_training_records_where_each_class_stands(gated):
    _, detector, _ = gated
    gates = dict(zip(detector.classes, detector.height_gates, strict=True))
    assert detector.training["use_height"] is True
    # Chairs, desks and sofas reach down to the floor; monitors stand on desks.
    for name in ("chair", "desk", "sofa"):
        assert gates[name][0] < 0.15, (name, gates[name])
    assert gates["monitor"][0] > 0.5 and gates["monitor"][3] > gates["desk"][3]


def test_detect_applies_the_gate_it_was_given(gated):
    """Wiring: with the floor, what detect returns lies within the stored gates, and
    fewer boxes come out than without it."""
    _, detector, test = gated
    for item in test:
        ungated = detector.detect(item.image, item.depth, threshold=-5.0)
        found = detector.detect(item.image, item.depth, item.floor, threshold=-5.0)
        assert 0 < len(found) < len(ungated)
        boxes = np.array([d.box for d in found])
        heights = box_edge_heights(boxes, item.depth, item.floor)
        bounds = detector.height_gates[[d.label - 1 for d in found]]
        margin = 0.1 + 1e-9
        ok = (heights >= bounds[:, [0, 2]] - margin) & (heights <= bounds[:, [1, 3]] + margin)
        assert (ok.all(axis=1) | ~np.isfinite(heights).all(axis=1)).all()


def test_gated_detector_round_trips_as_format_4(gated, tmp_path):
    _, detector, test = gated
    digest = detector.save(tmp_path / "m.npz")
    meta = json.loads((tmp_path / "m.json").read_text())
    assert meta["format_version"] == 4
    loaded = Detector.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(loaded.height_gates, detector.height_gates)
    assert loaded.save(tmp_path / "again.npz") == digest
    item = test[0]
    assert [d.score for d in loaded.detect(item.image, item.depth, item.floor)] == [
        d.score for d in detector.detect(item.image, item.depth, item.floor)
    ]


@pytest.mark.parametrize(
    "bad",
    [
        np.full((4, 4), np.nan),
        np.zeros((4, 3)),
        np.array([[0.5, 0.1, 0.0, 1.0]] * 4),  # low above high: would drop everything
        np.zeros((4, 4), dtype=complex),
        np.array([["a"] * 4] * 4),
    ],
)
def test_crafted_height_gates_do_not_load(gated, tmp_path, bad):
    _, detector, _ = gated
    detector.save(tmp_path / "m.npz")
    arrays, metadata = read_artifact(tmp_path / "m.npz")
    write_artifact(tmp_path / "bad.npz", {**arrays, "height_gates": bad}, metadata, version=4)
    with pytest.raises(ArtifactError, match="height_gates"):
        Detector.load(tmp_path / "bad.npz")


@pytest.mark.parametrize("version", [2, 3])
def test_gates_in_an_older_version_do_not_load(gated, tmp_path, version):
    """A reader of versions 2-3 would ignore the gates, so a file carrying them as such
    is refused; and a version-4 file without them as well."""
    _, detector, _ = gated
    detector.save(tmp_path / "m.npz")
    arrays, metadata = read_artifact(tmp_path / "m.npz")
    write_artifact(tmp_path / "old.npz", arrays, metadata, version=version)
    with pytest.raises(ArtifactError, match="format version .* but members of version 4"):
        Detector.load(tmp_path / "old.npz")
    del arrays["height_gates"]
    write_artifact(tmp_path / "bare.npz", arrays, metadata, version=4)
    with pytest.raises(ArtifactError, match="format version 4 but members of version 2"):
        Detector.load(tmp_path / "bare.npz")
    # Version 3 without calibration: what a few early files were; they read as version 2.
    write_artifact(tmp_path / "early.npz", arrays, metadata, version=3)
    assert Detector.load(tmp_path / "early.npz").height_gates is None


def test_floor_must_match_the_image(gated):
    _, detector, test = gated
    item = test[0]
    floor = item.floor
    small = Floor(floor.per_metre[:-1], floor.at_zero, floor.normal, floor.offset)
    with pytest.raises(ValueError, match="floor"):
        detector.detect(item.image, item.depth, small)


@pytest.mark.realdata
def test_real_scans_floor_agrees_with_open3d_plane(real_data):
    """On the real pitching-SICK scans the floor height equals Open3D's RANSAC plane
    through the returns below the sensor, to 3 cm."""
    import open3d as o3d

    paths = sorted((real_data / "3dtk").glob("scan*.3d"))
    assert paths
    for path in paths:
        scan = read_threedtk(path)
        floor = scan_floor(scan)
        points = organized_points(scan, dtype=np.float64).reshape(-1, 3)
        points = points[np.isfinite(points).all(axis=1) & (points[:, 2] < 0)]
        o3d.utility.random.seed(0)
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        (a, b, c, d), inliers_o3d = cloud.segment_plane(0.03, 3, 500)
        assert abs(c) > 0.99  # the dominant plane below the sensor is level
        # Open3D's floor inliers lie on ours: within 3 cm for 95 % of them.
        inliers = points[inliers_o3d]
        heights = inliers @ floor.normal + floor.offset
        assert np.quantile(np.abs(heights), 0.95) < 0.03


def test_a_crop_is_gated_where_it_lies_in_the_scan(gated):
    """Hand-worked: a range gate of 0.2-0.3 / m on a pyramid of step 1.19 (so it accepts
    0.183-0.327 / m); the scan is 2 m away in its left 100 columns, 8 m beyond. A crop
    from column 90 scaled by 0.8 across and 0.3 down: its scale is sqrt(0.8 * 0.3) =
    0.49. Its box at crop columns 0-4 lies at scan columns 90-95, 2 m away: 0.245 / m,
    kept (scale 0.8 alone would give 0.4, scale 0.3 alone 0.15: both refused). Its box
    at 20-28 lies at 115-125, 8 m away: 0.061 / m. Read as scan pixels at scale 1 both
    boxes would lie 2 m away: 0.5 / m."""
    _, detector, _ = gated
    n_labels = len(detector.label_classes)
    ranged = Detector(
        **{
            **vars(detector),
            "scales": (1.0, 1 / 1.19),
            "label_levels": np.ones((n_labels, 2), dtype=bool),
            "range_gates": np.tile([0.2, 0.3], (n_labels, 1)),
            "height_gates": None,
            "calibration": None,
        }
    )
    depth = np.full((100, 200), 8.0, dtype=np.float32)
    depth[:, :100] = 2.0
    crop = PixelTransform(origin_x=90.0, origin_y=0.0, scale_x=0.8, scale_y=0.3)
    candidates = LevelCandidates(
        scale=1.0,
        peaks=np.array([[15, 2], [15, 24]]),
        labels=np.array([1, 1]),
        scores=np.array([1.0, 1.0]),
        boxes=np.array([[0.0, 10.0, 4.0, 20.0], [20.0, 10.0, 28.0, 20.0]]),
        level=np.zeros((30, 40), dtype=np.float32),
    )
    assert ranged.keep(depth, None, crop)(candidates).tolist() == [True, False]
    assert ranged.keep(depth)(candidates).tolist() == [False, False]


def test_gated_crops_are_the_crops_with_the_gates_the_detector_has(gated):
    """With both gates skipped the gated crops are the paper's crops, report for report;
    each gate removes peaks, and the height gate uses the scan's floor."""
    _, detector, test = gated
    plain = evaluate_cropped(detector, test)
    none = evaluate_cropped(detector.without_gates(["range", "height"]), test, gated=True)
    assert none["classes"] == plain["classes"]
    range_only = evaluate_cropped(detector.without_gates(["height"]), test, gated=True)
    both = evaluate_cropped(detector, test, gated=True)
    counts = [r["detections_per_crop"] for r in (plain, range_only, both)]
    assert counts[0] > counts[1] > counts[2] > 0
    assert both["protocol"]["name"] == "cropped_gated" and plain["protocol"]["name"] == "cropped"


def test_a_crop_needs_the_whole_scans_depth(gated):
    _, detector, test = gated
    item = test[0]
    crop = next(iter(cropped_tests([item], detector.classes, rng=0)))
    options = {"scales": (1.0,), "reclassify": False}
    with pytest.raises(ValueError, match=r"depth must be \(rows, columns\)"):
        detector.detect(crop.image, item.depth[..., None], to_image=crop.transform, **options)
    # The crop's own shape is not the scan's: the crop maps outside it.
    far = PixelTransform(origin_x=200.0, origin_y=200.0, scale_x=0.5, scale_y=0.5)
    with pytest.raises(ValueError, match="outside the depth"):
        detector.detect(crop.image, item.depth[:128, :128], to_image=far, **options)
    with pytest.raises(ValueError, match="floor .* and scan .* differ in shape"):
        small = Floor(item.floor.per_metre[:-1], item.floor.at_zero, np.zeros(3), 0.0)
        detector.detect(crop.image, item.depth, small, to_image=crop.transform, **options)
