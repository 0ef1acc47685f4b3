"""RGB-D dataset samples: the ``fusion`` preset of paper 001's database (section 2.3).

53 objects of 7 classes, each shot from 6 view angles 60 deg apart, several frames per
angle while the robot drives back and forth 1-4 m in front of it, with a moving
robot's jitter (heading, pitch and roll wobble, lateral drift). One sample is one
(object, view) pair and holds all its frames, each written as DESIGN.md's RGB-D frame:

- ``NAME.color.png`` (8-bit RGB), ``NAME.depth.png`` (16-bit millimetres, 0 = invalid),
  ``NAME.intrinsics.json`` ``{fx, fy, cx, cy, width, height}``, ``NAME.pose.json``
  ``{height_m, pitch_deg, roll_deg}``;
- ``NAME.json``: LabelMe rectangle of the object's visible extent in the colour image,
  its class and ``view=K`` of 6;
- ``truth/NAME.npz``: per-pixel ``instance`` (int16, -1 = nothing), ``class`` (uint8
  index into ``FUSION_CLASS_NAMES``) and ``object`` (uint8 mask of the shot object);
  ``truth/NAME.json``: object id, class, kind, view, distance, the object's 3-D box in
  the camera frame, its visible fraction (its pixels over those it covers when shot
  alone) and truncation (share of its surface outside the image).

The paper's first experiment series uses "the 7 objects from the 3 classes cabinet,
chair and sofa": objects 0-6 here (``series1`` in the manifest).
"""

from __future__ import annotations

import io
import json

import cv2
import numpy as np

from models.scan.images import encode_png
from models.sim.ground_truth import class_image, instance_boxes, labelme_document, surface_points
from models.sim.laser_dataset import Sample, sample_rng
from models.sim.objects import make_object
from models.sim.raycast import RayCaster
from models.sim.rgbd import CameraConfig, CameraPose, camera_rays, simulate_rgbd
from models.sim.scenes import ROBOT_RADIUS_M, compose_room, place_if_free, rectangles_overlap
from models.sim.world import STRUCTURE_LABELS, TARGET_LABELS

#: The 53 objects: class -> count. Paper 001 names cabinet, chair and sofa among its 7
#: classes and shows a computer; the other classes are our choice of common objects.
FUSION_OBJECTS = {
    "chair": 12,
    "cabinet": 8,
    "sofa": 6,
    "monitor": 8,
    "desk": 7,
    "box": 6,
    "bin": 6,
}
#: Class image values: the database's classes, any other target seen in the room,
#: then clutter and structure.
FUSION_CLASS_NAMES = (
    "background",
    *sorted(set(FUSION_OBJECTS) | set(TARGET_LABELS)),
    "clutter",
    "structure",
)
#: Points sampled per part to estimate truncation.
TRUNCATION_SAMPLES = 400
#: The first series' 7 objects of 3 classes, by class.
SERIES1 = {"chair": 3, "cabinet": 2, "sofa": 2}
N_FUSION_VIEWS = 6
#: Frames per view angle (the paper took 100; 4 keeps the preset near 1 GB).
DEFAULT_FRAMES_PER_VIEW = 4
#: Robot motion: distance range, camera height and tilt, jitter (1 sigma).
DISTANCE_M = (1.0, 4.0)
#: Clear floor in front of the object the robot needs, metres from its centre.
MIN_FREE_M = 2.0
CAMERA_HEIGHT_M = (0.55, 0.75)  # a Kinect on a Pioneer's top plate
CAMERA_PITCH_DEG = (-18.0, -8.0)
HEADING_JITTER_DEG, PITCH_JITTER_DEG, ROLL_JITTER_DEG, DRIFT_M = 3.0, 1.5, 1.0, 0.08


def fusion_catalogue() -> list[tuple[str, int]]:
    """(class, index within class) of the 53 objects, series-1 objects first."""
    first = [(label, i) for label, n in SERIES1.items() for i in range(n)]
    rest = [
        (label, i) for label, n in FUSION_OBJECTS.items() for i in range(SERIES1.get(label, 0), n)
    ]
    return first + rest


def _object(seed: int, object_id: int):
    """The object ``object_id`` of the database: the same mesh in every one of its shots."""
    label, _ = fusion_catalogue()[object_id]
    return make_object(label, sample_rng(seed, object_id, stream=2))


def _free_distance(scene, instance: int, ignore: set[int], bearing: float) -> float:
    """How far the robot can back away from the object along ``bearing`` (radians)
    before it would leave the room or touch something, metres from the object's centre.

    The robot's corridor is ``2 ROBOT_RADIUS_M`` wide; the shot object and ``ignore``
    (its desk) do not block it.
    """
    obj = scene.objects[instance]
    direction = np.array([np.cos(bearing), np.sin(bearing)])
    side = np.array([-direction[1], direction[0]]) * ROBOT_RADIUS_M
    start = np.asarray(obj.position[:2]) + direction * (0.5 * np.hypot(*obj.extent[:2]))
    x0, y0, x1, y1 = scene.bounds
    limit = DISTANCE_M[1]
    for step in np.arange(0.1, DISTANCE_M[1] + 1e-9, 0.1):
        centre = np.asarray(obj.position[:2]) + direction * step
        corridor = np.array([start + side, start - side, centre - side, centre + side])
        inside = (
            corridor[:, 0].min() > x0
            and corridor[:, 0].max() < x1
            and corridor[:, 1].min() > y0
            and corridor[:, 1].max() < y1
        )
        blocked = any(
            rectangles_overlap(corridor, other.footprint())
            for index, other in enumerate(scene.objects)
            if index != instance
            and index not in ignore
            and other.label not in STRUCTURE_LABELS
            and other.position[2] == 0
        )
        if not inside or blocked:
            limit = step - 0.1
            break
    return limit


def _stage(seed: int, object_id: int, view: int, rng: np.random.Generator):
    """A room with the object standing free in it (on a desk for a monitor) and at
    least ``MIN_FREE_M`` of clear floor in front of it at view ``view``; returns the
    scene, the object's instance id and that free distance."""
    for _ in range(200):
        scene = compose_room(rng)
        x0, y0, x1, y1 = scene.bounds
        obj = _object(seed, object_id)
        centre = (rng.uniform(0.6 * x0, 0.6 * x1), rng.uniform(0.6 * y0, 0.6 * y1))
        yaw = rng.uniform(-np.pi, np.pi)
        ignore = set()
        if obj.label == "monitor":  # computers stand on desks
            support = make_object("desk", rng)
            support.position, support.yaw = (*centre, 0.0), yaw
            if not place_if_free(scene, support, rng):
                continue
            ignore.add(len(scene.objects) - 1)
            obj.position, obj.yaw = (*centre, support.extent[2]), yaw
            scene.objects.append(obj)
        else:
            obj.position, obj.yaw = (*centre, 0.0), yaw
            if not place_if_free(scene, obj, rng):
                continue
        instance = len(scene.objects) - 1
        free = _free_distance(scene, instance, ignore, _bearing(obj, view))
        if free >= max(MIN_FREE_M, _near_distance(obj) + 0.5):
            return scene, instance, free
    raise RuntimeError(f"no room gave object {object_id} clear floor at view {view}")


def _bearing(obj, view: int) -> float:
    """Direction from the object to the camera at view ``view``: the object's front
    turned ``view`` x 60 deg away from facing the camera."""
    return obj.yaw - np.deg2rad(view * 360 / N_FUSION_VIEWS)


def _near_distance(obj) -> float:
    """The closest the camera comes, metres from the object's centre."""
    return max(DISTANCE_M[0], 0.5 * np.hypot(*obj.extent[:2]) + 0.4)


def _frame_pose(obj, view: int, frame: int, frames: int, far: float, rng) -> CameraPose:
    """Frame ``frame`` of the drive towards and away from the object at view ``view``,
    between its near distance and ``far`` metres (from the object's centre)."""
    # Back and forth over the distance range once per view.
    travel = 0.5 - 0.5 * np.cos(2 * np.pi * (frame + 0.5) / max(frames, 1))
    near = _near_distance(obj)
    distance = near + travel * max(0.0, far - near)
    bearing = _bearing(obj, view)
    drift = rng.normal(0, DRIFT_M)
    x = obj.position[0] + distance * np.cos(bearing) - drift * np.sin(bearing)
    y = obj.position[1] + distance * np.sin(bearing) + drift * np.cos(bearing)
    heading = np.arctan2(obj.position[1] - y, obj.position[0] - x)
    height = rng.uniform(*CAMERA_HEIGHT_M)
    # Tilt down towards the object's middle, then the robot's wobble.
    aim = np.arctan2(obj.position[2] + obj.extent[2] / 2 - height, distance)
    pitch = np.clip(aim, *np.deg2rad(CAMERA_PITCH_DEG)) + rng.normal(
        0, np.deg2rad(PITCH_JITTER_DEG)
    )
    return CameraPose(
        position=(float(x), float(y), float(height)),
        yaw=float(heading + rng.normal(0, np.deg2rad(HEADING_JITTER_DEG))),
        pitch=float(pitch),
        roll=float(rng.normal(0, np.deg2rad(ROLL_JITTER_DEG))),
    )


def _truncation(points_world: np.ndarray, pose: CameraPose, config: CameraConfig) -> float:
    """Share of surface points that project outside the image (or behind the camera)."""
    camera = pose.to_camera(points_world)
    k = config.intrinsics
    with np.errstate(divide="ignore", invalid="ignore"):
        u = k["fx"] * camera[:, 0] / camera[:, 2] + k["cx"]
        v = k["fy"] * camera[:, 1] / camera[:, 2] + k["cy"]
    inside = (camera[:, 2] > 0) & (u >= 0) & (u < k["width"]) & (v >= 0) & (v < k["height"])
    return float(1.0 - inside.mean())


def fusion_sample(seed: int, index: int, frames_per_view: int = DEFAULT_FRAMES_PER_VIEW) -> Sample:
    """Sample ``index`` = object ``index // 6`` seen at view ``index % 6``."""
    object_id, view = divmod(index, N_FUSION_VIEWS)
    if object_id >= len(fusion_catalogue()):
        raise ValueError(f"the fusion database has {len(fusion_catalogue())} objects")
    rng = sample_rng(seed, index, stream=3)
    scene, instance, far = _stage(seed, object_id, view, rng)
    obj = scene.objects[instance]
    caster = RayCaster(scene)
    alone = RayCaster(scene, only={instance})
    labels = scene.instance_labels()
    surface = surface_points(obj, TRUNCATION_SAMPLES, rng)
    config = CameraConfig()
    files, images = {}, {}
    for frame in range(frames_per_view):
        pose = _frame_pose(obj, view, frame, frames_per_view, far, rng)
        capture = simulate_rgbd(scene, pose, config, rng, caster=caster)
        name = f"obj{object_id:02d}_{obj.label}_v{view}_f{frame:03d}"
        boxes = instance_boxes(capture.instance, [instance])
        shapes = []
        if instance in boxes:
            shapes.append({"label": obj.label, "box": boxes[instance], "view": view})
        height, width = capture.depth_m.shape
        instance_image = capture.instance.astype(np.int16)
        masks = io.BytesIO()
        object_mask = instance_image == instance
        np.savez_compressed(
            masks,
            instance=instance_image,
            object=object_mask.astype(np.uint8),
            **{"class": class_image(instance_image, labels, FUSION_CLASS_NAMES)},
        )
        box = obj.oriented_box()
        centre = pose.to_camera(np.array(box["center"]))
        front = pose.to_camera(np.array(box["center"]) + [np.cos(obj.yaw), np.sin(obj.yaw), 0])
        pixels = int(object_mask.sum())
        unoccluded = int(alone.cast(*camera_rays(pose, config)).hit.sum())
        truth = {
            "object_id": object_id,
            "label": obj.label,
            "kind": obj.kind,
            "view": view,
            "n_views": N_FUSION_VIEWS,
            "frame": frame,
            "series1": object_id < sum(SERIES1.values()),
            "distance_m": round(float(np.linalg.norm(centre)), 4),
            "box3d_camera": {
                "center": centre.round(4).tolist(),
                "extent": np.round(obj.extent, 4).tolist(),
                # The object's front (+x) in the camera frame, a unit vector.
                "front": np.round(front - centre, 5).tolist(),
            },
            "pixels": pixels,
            "visible_fraction": round(pixels / max(unoccluded, pixels, 1), 4),
            "truncation": round(_truncation(surface, pose, config), 4),
        }
        files.update(
            {
                f"{name}.color.png": encode_png(cv2.cvtColor(capture.color, cv2.COLOR_RGB2BGR)),
                f"{name}.depth.png": encode_png(capture.depth_mm()),
                f"{name}.intrinsics.json": json.dumps(capture.intrinsics).encode(),
                f"{name}.pose.json": json.dumps(pose.pose_json()).encode(),
                f"{name}.json": json.dumps(
                    labelme_document(shapes, height, width, f"{name}.color.png"), indent=1
                ).encode(),
                f"truth/{name}.npz": masks.getvalue(),
                f"truth/{name}.json": json.dumps(truth, indent=1).encode(),
            }
        )
        images[name] = {
            "labels": [obj.label] if shapes else [],
            "view": view,
            "frame": frame,
            "object_id": object_id,
        }
    shown = sum(1 for info in images.values() if info["labels"])  # frames with a LabelMe box
    return Sample(f"obj{object_id:02d}_v{view}", files, {obj.label: shown}, images)


def fusion_splits(images: dict[str, dict]) -> dict[str, list[str]]:
    """Paper 001's protocols. Recognition: views 0 and 60 deg, half the frames (even
    frames) for training and half for testing. Generalisation: views 0 and 60 deg for
    training, 120 and 300 deg (views 2 and 5) for testing."""
    recognition = [n for n, i in images.items() if i["view"] in (0, 1)]
    return {
        "train": sorted(n for n in recognition if images[n]["frame"] % 2 == 0),
        "test": sorted(n for n in recognition if images[n]["frame"] % 2 == 1),
        "generalization_train": sorted(recognition),
        "generalization_test": sorted(n for n, i in images.items() if i["view"] in (2, 5)),
    }
