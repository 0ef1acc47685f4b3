"""The simulated world's data model: materials, parts, objects, scenes.

Frames and units: the world frame is right-handed with z up and the floor at z = 0,
metres. An object's own frame has its origin at the centre of its footprint on the
floor, +x pointing to its front (the side a person faces when using it: a chair's
seat, a monitor's screen, a sofa's cushions, a desk's knee space), +z up. ``yaw`` is
the rotation of that frame about world z, radians, counter-clockwise seen from above.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d

#: Labels the detectors learn (paper 000).
TARGET_LABELS = ("chair", "monitor", "desk", "sofa")
#: Clutter that makes scenes realistic; never a detection target.
DISTRACTOR_LABELS = (
    "cabinet",
    "shelf",
    "box",
    "bin",
    "plant",
    "door",
    "radiator",
    "person",
)
#: Room structure: not objects, but hit by every ray.
STRUCTURE_LABELS = ("wall", "floor", "ceiling", "pillar", "window")


@dataclass(frozen=True)
class Material:
    """How a surface answers the two sensors.

    ``reflectance``: near-infrared albedo in [0, 1] (the laser's 905 nm and the
    Kinect's 830 nm see about the same), which scales the laser's return intensity and
    decides dropouts on dark surfaces. ``color``: linear RGB albedo in [0, 1].
    ``texture``: the colour pattern the RGB-D camera renders ("plain", "wood",
    "fabric", "grain", "checker", "screen"); ``texture_scale_m`` its period in metres.
    ``specular``: in [0, 1]; glossy or glassy surfaces return less to a Kinect and
    more often drop out.
    """

    name: str
    reflectance: float
    color: tuple[float, float, float]
    texture: str = "plain"
    texture_scale_m: float = 0.05
    specular: float = 0.0


@dataclass
class Part:
    """One rigid piece of an object with one material; ``mesh`` is in the object frame."""

    mesh: o3d.geometry.TriangleMesh
    material: Material


@dataclass
class SimObject:
    """A placed object.

    ``label``: one of TARGET_LABELS, DISTRACTOR_LABELS or STRUCTURE_LABELS.
    ``kind``: the generator's variant ("swivel", "crt", "pedestal", ...).
    ``parts``: meshes in the object frame. ``position``: (x, y) of the object frame's
    origin in the world, metres, plus ``z`` (0 on the floor, the desk top height for a
    monitor). ``yaw``: radians. ``extent``: (length along x, width along y, height)
    of the object's axis-aligned box in its own frame, metres.
    """

    label: str
    kind: str
    parts: list[Part]
    extent: tuple[float, float, float]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    attributes: dict = field(default_factory=dict)

    def transform(self) -> np.ndarray:
        """4x4 object-to-world transform."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        matrix = np.eye(4)
        matrix[:2, :2] = [[c, -s], [s, c]]
        matrix[:3, 3] = self.position
        return matrix

    def world_meshes(self) -> list[tuple[o3d.geometry.TriangleMesh, Material]]:
        """Each part's mesh moved into the world frame, with its material."""
        matrix = self.transform()
        moved = []
        for part in self.parts:
            mesh = o3d.geometry.TriangleMesh(part.mesh)
            mesh.transform(matrix)
            moved.append((mesh, part.material))
        return moved

    def footprint(self) -> np.ndarray:
        """Corners of the object's box on the floor, world frame, shape (4, 2)."""
        length, width, _ = self.extent
        corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [length / 2, width / 2]
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return corners @ np.array([[c, s], [-s, c]]) + np.asarray(self.position[:2])

    def oriented_box(self) -> dict:
        """The object's 3-D box in the world frame: centre (m), extent (m), yaw (rad)."""
        length, width, height = self.extent
        centre = self.transform() @ np.array([0.0, 0.0, height / 2, 1.0])
        return {
            "center": centre[:3].tolist(),
            "extent": [length, width, height],
            "yaw": float(self.yaw),
        }


@dataclass
class Scene:
    """A room with its structure and objects.

    ``objects``: everything a ray can hit, structure included; an object's index in this
    list is its instance id in the ground truth. ``bounds``: (x_min, y_min, x_max,
    y_max) of the free floor, metres. ``height``: floor to ceiling, metres.
    """

    objects: list[SimObject]
    bounds: tuple[float, float, float, float]
    height: float
    kind: str = "office"

    def instance_labels(self) -> list[str]:
        return [obj.label for obj in self.objects]
