"""Rooms that follow the rules real rooms follow, and robot poses inside them.

An office has desks against its walls with monitors on them and chairs pushed partly
under them; a household room has sofas along its walls; both get cabinets, shelves and
radiators against walls and boxes, bins, plants, people and free-standing chairs in
between. Nothing interpenetrates: footprints are oriented rectangles kept apart by a
margin (separating-axis test); a chair pushed under a desk and the monitors on a desk
are checked part by part instead (each part's box in 3-D), so the seat may go under
the top but not into a pedestal, and two monitors stay apart. The walls, floor,
ceiling, windows and pillars are scene objects too (labels in ``STRUCTURE_LABELS``), so
every ray has something to hit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from models.sim.materials import random_material
from models.sim.objects import make_object
from models.sim.world import Material, Part, Scene, SimObject

#: Interior dimensions, metres: (min, max) of the longer side, the shorter, the height.
ROOM_SIZES = {
    "office": ((4.5, 9.0), (3.5, 6.5), (2.6, 3.2)),
    "household": ((4.0, 7.5), (3.2, 5.5), (2.4, 2.9)),
}
WALL_THICKNESS_M = 0.12
#: Free space kept between footprints, metres.
CLEARANCE_M = 0.05
#: Robot sensor heights (issue 3: a mobile robot's, 0.4-1.2 m).
SENSOR_HEIGHT_M = (0.4, 1.2)
#: Free space around the robot, metres (its own footprint).
ROBOT_RADIUS_M = 0.35


def _box_mesh(extent, centre) -> o3d.geometry.TriangleMesh:
    mesh = o3d.geometry.TriangleMesh.create_box(*extent)
    mesh.translate(np.asarray(centre, float) - np.asarray(extent, float) / 2)
    mesh.compute_triangle_normals()
    return mesh


def _structure(label: str, extent, centre, material: Material) -> SimObject:
    """A structural box placed directly in world coordinates (object frame = world)."""
    return SimObject(label, label, [Part(_box_mesh(extent, centre), material)], tuple(extent))


class NoFreeFloorError(ValueError):
    """The room is too crowded to hold the robot anywhere."""


def part_boxes(obj: SimObject) -> list[tuple[np.ndarray, float, float]]:
    """Every connected piece of a placed object (a leg, the top, a pedestal: a part
    may hold several pieces of one material) as (footprint (4, 2) world metres,
    z_min, z_max): the piece's axis-aligned box in the object frame, turned and moved
    with the object."""
    c, s = np.cos(obj.yaw), np.sin(obj.yaw)
    turn = np.array([[c, s], [-s, c]])
    boxes = []
    for part in obj.parts:
        clusters, _, _ = part.mesh.cluster_connected_triangles()
        clusters = np.asarray(clusters)
        vertices, triangles = np.asarray(part.mesh.vertices), np.asarray(part.mesh.triangles)
        for cluster in np.unique(clusters):
            piece = vertices[np.unique(triangles[clusters == cluster])]
            (x0, y0, z0), (x1, y1, z1) = piece.min(axis=0), piece.max(axis=0)
            corners = np.array([[x1, y1], [x0, y1], [x0, y0], [x1, y0]]) @ turn
            boxes.append((corners + obj.position[:2], z0 + obj.position[2], z1 + obj.position[2]))
    return boxes


def parts_collide(first: SimObject, second: SimObject, margin: float = 0.0) -> bool:
    """Do any two parts' boxes of the objects overlap in 3-D (footprints and heights)?

    Finer than footprints: a chair's seat may sit under a desk top (its heights are
    below the top's), but not inside the desk's pedestal or legs.
    """
    for print_a, low_a, high_a in part_boxes(first):
        for print_b, low_b, high_b in part_boxes(second):
            if low_a < high_b and low_b < high_a and rectangles_overlap(print_a, print_b, margin):
                return True
    return False


def rectangles_overlap(a: np.ndarray, b: np.ndarray, margin: float = 0.0) -> bool:
    """Do two convex quadrilaterals (4, 2) overlap once grown by ``margin`` (metres)?

    Separating-axis test on the edge normals of both rectangles.
    """
    for polygon in (a, b):
        edges = np.roll(polygon, -1, axis=0) - polygon
        for normal in np.stack([-edges[:, 1], edges[:, 0]], axis=1):
            length = np.linalg.norm(normal)
            if length == 0:
                continue  # a repeated corner has no edge
            normal = normal / length
            pa, pb = a @ normal, b @ normal
            if pa.max() + margin <= pb.min() or pb.max() + margin <= pa.min():
                return False
    return True


@dataclass
class _Layout:
    """Placement state of one room: its free floor and the footprints taken so far."""

    scene: Scene
    rng: np.random.Generator
    taken: list[tuple[int, np.ndarray]]

    @property
    def bounds(self):
        return self.scene.bounds

    def inside(self, obj: SimObject) -> bool:
        """Is the object's footprint within the room's free floor?"""
        footprint = obj.footprint()
        x0, y0, x1, y1 = self.bounds
        return bool(
            footprint[:, 0].min() >= x0
            and footprint[:, 0].max() <= x1
            and footprint[:, 1].min() >= y0
            and footprint[:, 1].max() <= y1
        )

    def fits(self, obj: SimObject, ignore: set[int] = frozenset()) -> bool:
        footprint = obj.footprint()
        if not self.inside(obj):
            return False
        return not any(
            rectangles_overlap(footprint, other, CLEARANCE_M)
            for index, other in self.taken
            if index not in ignore
        )

    def add(self, obj: SimObject, blocks_floor: bool = True) -> int:
        self.scene.objects.append(obj)
        index = len(self.scene.objects) - 1
        if blocks_floor:
            self.taken.append((index, obj.footprint()))
        return index

    def against_wall(self, obj: SimObject, tries: int = 40) -> int | None:
        """Place ``obj`` with its back (-x side) to a random wall, facing the room."""
        x0, y0, x1, y1 = self.bounds
        depth, width = obj.extent[0], obj.extent[1]
        along = {0: x1 - x0, 1: x1 - x0, 2: y1 - y0, 3: y1 - y0}
        walls = [wall for wall, length in along.items() if length > width + 2 * CLEARANCE_M]
        if not walls:
            return None
        for _ in range(tries):
            wall = walls[self.rng.integers(len(walls))]
            gap = self.rng.uniform(0.0, 0.04)
            offset = depth / 2 + gap
            if wall == 0:  # wall at y = y0, facing +y
                position = (self.rng.uniform(x0 + width / 2, x1 - width / 2), y0 + offset)
                yaw = np.pi / 2
            elif wall == 1:  # y = y1, facing -y
                position = (self.rng.uniform(x0 + width / 2, x1 - width / 2), y1 - offset)
                yaw = -np.pi / 2
            elif wall == 2:  # x = x0, facing +x
                position = (x0 + offset, self.rng.uniform(y0 + width / 2, y1 - width / 2))
                yaw = 0.0
            else:  # x = x1, facing -x
                position = (x1 - offset, self.rng.uniform(y0 + width / 2, y1 - width / 2))
                yaw = np.pi
            obj.position = (float(position[0]), float(position[1]), obj.position[2])
            obj.yaw = float(yaw + self.rng.normal(0, 0.02))
            if self.fits(obj):
                return self.add(obj)
        return None

    def free_standing(
        self, obj: SimObject, tries: int = 40, yaw: float | None = None
    ) -> int | None:
        """Place ``obj`` anywhere free, at ``yaw`` (radians; random when None)."""
        x0, y0, x1, y1 = self.bounds
        radius = 0.5 * np.hypot(obj.extent[0], obj.extent[1])
        if x1 - x0 < 2 * radius or y1 - y0 < 2 * radius:
            return None
        for _ in range(tries):
            obj.position = (
                float(self.rng.uniform(x0 + radius, x1 - radius)),
                float(self.rng.uniform(y0 + radius, y1 - radius)),
                obj.position[2],
            )
            obj.yaw = float(self.rng.uniform(-np.pi, np.pi) if yaw is None else yaw)
            if self.fits(obj):
                return self.add(obj)
        return None


def empty_room(rng: np.random.Generator, kind: str) -> Scene:
    """Walls, floor, ceiling and windows of a random ``kind`` room, no furniture."""
    (long_lo, long_hi), (short_lo, short_hi), (h_lo, h_hi) = ROOM_SIZES[kind]
    length, width = rng.uniform(long_lo, long_hi), rng.uniform(short_lo, short_hi)
    if rng.random() < 0.5:
        length, width = width, length
    height = rng.uniform(h_lo, h_hi)
    x0, y0, x1, y1 = -length / 2, -width / 2, length / 2, width / 2
    scene = Scene(objects=[], bounds=(x0, y0, x1, y1), height=height, kind=kind)
    t = WALL_THICKNESS_M
    floor = random_material(rng, "laminate" if rng.random() < 0.5 else "fabric")
    paint = random_material(rng, "paint")
    scene.objects += [
        _structure("floor", (length + 2 * t, width + 2 * t, t), (0, 0, -t / 2), floor),
        _structure("ceiling", (length + 2 * t, width + 2 * t, t), (0, 0, height + t / 2), paint),
        _structure("wall", (length + 2 * t, t, height), (0, y0 - t / 2, height / 2), paint),
        _structure("wall", (length + 2 * t, t, height), (0, y1 + t / 2, height / 2), paint),
        _structure("wall", (t, width, height), (x0 - t / 2, 0, height / 2), paint),
        _structure("wall", (t, width, height), (x1 + t / 2, 0, height / 2), paint),
    ]
    # Windows: glass panes set into one or two walls, 0.9 m up to near the ceiling.
    glass = random_material(rng, "screen")
    for _ in range(rng.integers(0, 3)):
        pane_width = rng.uniform(0.8, 1.8)
        top = min(height - 0.2, 2.3)
        margin = pane_width / 2 + 0.2  # clear of the corners
        if rng.random() < 0.5:
            x = rng.uniform(x0 + margin, x1 - margin)
            y = y0 if rng.random() < 0.5 else y1
            # The pane's inner face 1 mm in front of the wall: flush, without z-fighting.
            y += -0.009 if y == y0 else 0.009
            extent, centre = (pane_width, 0.02, top - 0.9), (x, y, (top + 0.9) / 2)
        else:
            y = rng.uniform(y0 + margin, y1 - margin)
            x = x0 if rng.random() < 0.5 else x1
            x += -0.009 if x == x0 else 0.009
            extent, centre = (0.02, pane_width, top - 0.9), (x, y, (top + 0.9) / 2)
        scene.objects.append(_structure("window", extent, centre, glass))
    return scene


def _add_pillars(layout: _Layout, rng: np.random.Generator) -> None:
    x0, y0, x1, y1 = layout.bounds
    if (x1 - x0) * (y1 - y0) < 30 or rng.random() < 0.5:
        return
    side = rng.uniform(0.3, 0.5)
    material = random_material(rng, "paint")
    for _ in range(rng.integers(1, 3)):
        pillar = SimObject(
            "pillar",
            "pillar",
            [
                Part(
                    _box_mesh((side, side, layout.scene.height), (0, 0, layout.scene.height / 2)),
                    material,
                )
            ],
            (side, side, layout.scene.height),
        )
        layout.free_standing(pillar, yaw=0.0)  # square to the walls


def _desk_with_chair_and_monitor(layout: _Layout, rng: np.random.Generator) -> None:
    desk = make_object("desk", rng)
    desk_index = layout.against_wall(desk)
    if desk_index is None:
        return
    desk_height = desk.extent[2]
    monitors: list[SimObject] = []
    for _ in range(rng.choice([1, 1, 1, 2])):
        monitor = make_object("monitor", rng)
        if monitor.extent[1] > desk.extent[1] * 0.9:
            continue
        # On the back half of the top, facing the user at the desk's front (+x).
        along = rng.uniform(-0.3, 0.3) * (desk.extent[1] - monitor.extent[1])
        back = -desk.extent[0] / 2 + monitor.extent[0] / 2 + rng.uniform(0.03, 0.15)
        c, s = np.cos(desk.yaw), np.sin(desk.yaw)
        x = desk.position[0] + c * back - s * along
        y = desk.position[1] + s * back + c * along
        monitor.position = (float(x), float(y), float(desk_height))
        monitor.yaw = float(desk.yaw + rng.normal(0, 0.15))
        # On the top, inside the room, clear of the other monitor.
        if layout.inside(monitor) and not any(
            rectangles_overlap(monitor.footprint(), other.footprint(), CLEARANCE_M)
            for other in monitors
        ):
            monitors.append(monitor)
            layout.add(monitor, blocks_floor=False)
    if rng.random() < 0.85:
        chair = make_object("chair", rng, kind=rng.choice(["swivel", "swivel", "four_legged"]))
        # Pushed partly under the desk: seat front 0.05-0.35 m under the desk's front edge.
        under = rng.uniform(0.05, 0.35)
        forward = desk.extent[0] / 2 + chair.extent[0] / 2 - under
        c, s = np.cos(desk.yaw), np.sin(desk.yaw)
        lateral = rng.normal(0, 0.1)
        chair.position = (
            float(desk.position[0] + c * forward - s * lateral),
            float(desk.position[1] + s * forward + c * lateral),
            0.0,
        )
        chair.yaw = float(desk.yaw + np.pi + rng.normal(0, 0.35))  # facing the desk
        # Under the top but clear of the desk's legs, pedestals and panel, part by part.
        if layout.fits(chair, ignore={desk_index}) and not parts_collide(chair, desk):
            layout.add(chair)


def compose_room(rng: np.random.Generator, kind: str | None = None) -> Scene:
    """A furnished room. ``kind``: "office" or "household" (random when None)."""
    kind = kind or ("office" if rng.random() < 0.6 else "household")
    scene = empty_room(rng, kind)
    layout = _Layout(scene, rng, [])
    _add_pillars(layout, rng)
    if kind == "office":
        for _ in range(rng.integers(1, 5)):
            _desk_with_chair_and_monitor(layout, rng)
        if rng.random() < 0.3:
            layout.against_wall(make_object("sofa", rng))
    else:
        for _ in range(rng.integers(1, 3)):
            layout.against_wall(make_object("sofa", rng))
        if rng.random() < 0.5:
            _desk_with_chair_and_monitor(layout, rng)
        for _ in range(rng.integers(0, 3)):
            layout.free_standing(make_object("chair", rng, kind="armchair"))
    for _ in range(rng.integers(0, 3)):
        layout.free_standing(make_object("chair", rng))
    for label in ("cabinet", "shelf", "radiator", "door"):
        for _ in range(rng.integers(0, 3)):
            layout.against_wall(make_object(label, rng))
    for label in ("box", "bin", "plant", "person"):
        for _ in range(rng.integers(0, 3)):
            layout.free_standing(make_object(label, rng))
    return scene


_FLOOR_FREE_LABELS = ("floor", "ceiling", "wall", "window")


def _floor_footprints(scene: Scene) -> list[tuple[int, np.ndarray]]:
    """Footprints of everything standing on the floor (not lifted, not structure)."""
    return [
        (index, obj.footprint())
        for index, obj in enumerate(scene.objects)
        if obj.label not in _FLOOR_FREE_LABELS and obj.position[2] == 0
    ]


def place_if_free(scene: Scene, obj: SimObject, rng: np.random.Generator) -> bool:
    """Add ``obj`` at its set position and yaw if it fits the room without touching
    anything; returns whether it was added."""
    layout = _Layout(scene, rng, _floor_footprints(scene))
    if not layout.fits(obj):
        return False
    layout.add(obj)
    return True


def free_floor_point(scene: Scene, rng: np.random.Generator, tries: int = 200) -> np.ndarray:
    """A random (x, y) on the floor with ``ROBOT_RADIUS_M`` clear of every footprint."""
    x0, y0, x1, y1 = scene.bounds
    footprints = [footprint for _, footprint in _floor_footprints(scene)]
    for _ in range(tries):
        point = np.array(
            [
                rng.uniform(x0 + ROBOT_RADIUS_M, x1 - ROBOT_RADIUS_M),
                rng.uniform(y0 + ROBOT_RADIUS_M, y1 - ROBOT_RADIUS_M),
            ]
        )
        square = point + ROBOT_RADIUS_M * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
        if not any(rectangles_overlap(square, footprint) for footprint in footprints):
            return point
    raise NoFreeFloorError("the room has no free floor for the robot")
