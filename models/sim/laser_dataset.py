"""Laser dataset samples: one simulated scan with its LabelMe annotation and full truth.

A sample is a room, a robot pose in it, the scan the rotating laser takes there, and:

- ``NAME.npz``: the scan (DESIGN.md's contract);
- ``NAME.json``: LabelMe 5 rectangles on the BA image (visible extent, class,
  ``view=K`` of ``N_VIEWS``) for every target object with at least
  ``MIN_VISIBLE_PIXELS`` pixels; with ``difficult`` (a fraction, default none), those
  less visible or more truncated than it allows are flagged ``difficult``
  (:func:`is_difficult`);
- ``truth/NAME.json``: per target, its box, view, 3-D oriented box in the sensor frame,
  visible fraction and truncation, and the sensor pose;
- ``truth/NAME.npz``: per-pixel ``instance`` (int16, -1 = nothing) and ``class``
  (uint8 index into ``CLASS_NAMES``, 0 = background) images in image layout.

The truth lives in its own folder so that the dataset folder itself holds exactly the
scan + LabelMe pairs of DESIGN.md's dataset contract.

Samples are pure functions of (preset, seed, index), so they can be generated in any
order on any number of processes and still give the same bytes.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass

import numpy as np

from models.scan.formats.npz import scan_to_npz_bytes
from models.sim.ground_truth import (
    class_image,
    instance_boxes,
    labelme_document,
    surface_points,
    view_index,
)
from models.sim.laser import LaserConfig, LaserPose, laser_rays, simulate_laser
from models.sim.raycast import RayCaster
from models.sim.scenes import (
    SENSOR_HEIGHT_M,
    NoFreeFloorError,
    compose_room,
    free_floor_point,
)
from models.sim.world import TARGET_LABELS, Scene

#: Views over 360 deg in the labels; coarser view sets are merged from these.
N_VIEWS = 12
#: Targets with fewer visible pixels are not annotated (the paper ignores < 10 x 10).
MIN_VISIBLE_PIXELS = 30
#: Class image values: 0 background, then the targets, then everything else as clutter.
CLASS_NAMES = ("background", *TARGET_LABELS, "clutter", "structure")
#: Points sampled on an object's surface to estimate its truncation.
TRUNCATION_SAMPLES = 400


@dataclass(frozen=True)
class Sample:
    """One generated sample: its files (relative name -> bytes), its annotated objects
    per class, and per image (scan or frame) name what the splits need to know
    (``labels`` present, and for RGB-D frames ``view`` and ``frame``)."""

    name: str
    files: dict[str, bytes]
    counts: dict[str, int]
    images: dict[str, dict]


def sample_rng(seed: int, index: int, stream: int = 0) -> np.random.Generator:
    """The generator of sample ``index``: independent of every other sample's."""
    return np.random.default_rng(np.random.SeedSequence([seed, stream, index]))


def _truncation(scene: Scene, instance: int, pose: LaserPose, scan, rng) -> float:
    """Fraction of the object's surface outside the scan's angular field of view
    (sampled points; the beams' azimuths are phi - epsilon, the optical-centre offset
    c is neglected)."""
    local = pose.to_sensor(surface_points(scene.objects[instance], TRUNCATION_SAMPLES, rng))
    rho = np.linalg.norm(local, axis=1)
    point_theta = np.arcsin(np.clip(local[:, 2] / rho, -1, 1))
    point_phi = np.arctan2(local[:, 0], local[:, 1])
    inside = (
        (point_theta >= scan.theta.min())
        & (point_theta <= scan.theta.max())
        & (point_phi >= scan.phi.min() - scan.epsilon)
        & (point_phi <= scan.phi.max() - scan.epsilon)
    )
    return float(1.0 - inside.mean())


def _box_in_sensor_frame(box: dict, pose: LaserPose) -> dict:
    """A world oriented box in the sensor frame; yaw from sensor +x, counter-clockwise."""
    centre = pose.to_sensor(np.asarray(box["center"]))
    front = np.array([np.cos(box["yaw"]), np.sin(box["yaw"]), 0.0]) @ pose.rotation()
    yaw = np.arctan2(front[1], front[0])
    return {
        "center": centre.round(4).tolist(),
        "extent": np.round(box["extent"], 4).tolist(),
        "yaw": round(float(yaw), 5),
    }


def is_difficult(visible_fraction: float, truncation: float, seen: float | None) -> bool:
    """Whether an object is flagged ``difficult`` when at least ``seen`` of it must be
    in view: less than ``seen`` of it visible (occlusion), or more than ``1 - seen`` of
    its surface outside the field of view. Never without ``seen`` (or with 0)."""
    if seen is None:
        return False
    return visible_fraction < seen or truncation > 1 - seen


def check_difficult(seen: float | None) -> None:
    """Refuse a ``difficult`` fraction outside [0, 1]."""
    if seen is not None and not 0 <= seen <= 1:
        raise ValueError(f"the share of an object that must be seen is in [0, 1], got {seen}")


def annotate_capture(
    scene: Scene, capture, name: str, rng, difficult: float | None = None
) -> Sample:
    """Turn a laser capture of ``scene`` into the sample's files; ``difficult``: see
    :func:`is_difficult`."""
    check_difficult(difficult)
    scan, pose = capture.scan, capture.pose
    instance_image = scan.to_image(capture.instance).astype(np.int16)
    labels = scene.instance_labels()
    targets = [i for i, label in enumerate(labels) if label in TARGET_LABELS]
    pixel_counts = np.bincount(instance_image[instance_image >= 0].ravel(), minlength=len(labels))
    boxes = instance_boxes(instance_image, targets)
    origins, directions = laser_rays(pose, capture.config)
    shapes, truth, counts = [], [], {label: 0 for label in TARGET_LABELS}
    for instance, box in boxes.items():
        visible = int(pixel_counts[instance])
        if visible < MIN_VISIBLE_PIXELS:
            continue
        obj = scene.objects[instance]
        alone = int(RayCaster(scene, only={instance}).cast(origins, directions).hit.sum())
        view = view_index(obj.yaw, obj.position[:2], pose.position[:2], N_VIEWS)
        visible_fraction = round(visible / max(alone, visible), 4)
        truncation = round(_truncation(scene, instance, pose, scan, rng), 4)
        shape = {"label": obj.label, "box": box, "view": view}
        if is_difficult(visible_fraction, truncation, difficult):
            shape["difficult"] = True
        shapes.append(shape)
        counts[obj.label] += 1
        truth.append(
            {
                "instance": instance,
                "label": obj.label,
                "kind": obj.kind,
                "box": box,
                "view": view,
                "n_views": N_VIEWS,
                "pixels": visible,
                "visible_fraction": visible_fraction,
                "truncation": truncation,
                "box3d_sensor": _box_in_sensor_frame(obj.oriented_box(), pose),
            }
        )
    classes = class_image(instance_image, labels, CLASS_NAMES)
    height, width = scan.image_shape
    masks = io.BytesIO()
    np.savez_compressed(masks, instance=instance_image, **{"class": classes})
    document = labelme_document(shapes, height, width, f"{name}.npz")
    truth_document = {
        "objects": truth,
        "class_names": list(CLASS_NAMES),
        "sensor": {
            "position": np.round(pose.position, 4).tolist(),
            "heading": round(float(pose.heading), 5),
        },
        "room": {
            "kind": scene.kind,
            "bounds": np.round(scene.bounds, 4).tolist(),
            "height": round(scene.height, 4),
        },
    }
    files = {
        f"{name}.npz": scan_to_npz_bytes(scan),
        f"{name}.json": json.dumps(document, indent=1).encode(),
        f"truth/{name}.json": json.dumps(truth_document, indent=1).encode(),
        f"truth/{name}.npz": masks.getvalue(),
    }
    labels = sorted(label for label, n in counts.items() if n)
    return Sample(name, files, counts, {name: {"labels": labels}})


def random_pose(scene: Scene, rng: np.random.Generator, look_at=None) -> LaserPose:
    """A robot pose on free floor at a random sensor height, heading towards ``look_at``
    (x, y) with 25 deg of jitter, or anywhere when None."""
    position = free_floor_point(scene, rng)
    if look_at is None:
        heading = rng.uniform(-np.pi, np.pi)
    else:
        dx, dy = np.asarray(look_at[:2]) - position
        heading = np.arctan2(dy, dx) + rng.normal(0, np.deg2rad(25))
    height = rng.uniform(*SENSOR_HEIGHT_M)
    return LaserPose(
        position=(float(position[0]), float(position[1]), float(height)), heading=float(heading)
    )


def furnished_room_and_pose(
    rng: np.random.Generator, look_at_target: bool = False, tries: int = 20
) -> tuple[Scene, LaserPose]:
    """A furnished room with a free spot for the robot, and the robot's pose there
    (looking roughly towards one of the room's targets when ``look_at_target``).

    A room crowded so that no spot is free is drawn again.
    """
    for _ in range(tries):
        scene = compose_room(rng)
        targets = [obj for obj in scene.objects if obj.label in TARGET_LABELS]
        look_at = None
        if look_at_target and targets:
            look_at = targets[rng.integers(len(targets))].position
        try:
            return scene, random_pose(scene, rng, look_at)
        except NoFreeFloorError:
            continue
    raise RuntimeError(f"no room with free floor for the robot in {tries} tries")


def dut3d_sample(
    seed: int, index: int, config: LaserConfig | None = None, difficult: float | None = None
) -> Sample:
    """One scan of the ``dut3d`` preset: a random furnished room, the robot looking
    roughly towards one of its targets (as a robot exploring a room does); ``difficult``:
    see :func:`is_difficult`."""
    rng = sample_rng(seed, index)
    scene, pose = furnished_room_and_pose(rng, look_at_target=True)
    capture = simulate_laser(scene, pose, config or LaserConfig(), rng)
    return annotate_capture(scene, capture, f"scan{index:04d}", rng, difficult)
