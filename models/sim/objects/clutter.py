"""Office clutter that shares the floor with the targets: cabinets, shelves, boxes, bins,
plants.

Front convention (world.py): drawer fronts, doors and open shelf faces are at +x; a
shelf's back panel and a cabinet's back stand against a wall at -x. Heights from the
floor, metres. Dimension ranges are typical catalogue values:

cabinet, filing
    0.38-0.50 wide x 0.60-0.72 deep, 2-4 drawers of 0.28-0.33 m over a 30-60 mm plinth
    (0.61-1.40 m high); painted steel.
cabinet, storage
    0.80-1.20 wide x 0.40-0.60 deep x 0.75-2.00 high; a row of two drawers 0.12-0.18 m
    high under the top, two doors below, 30-100 mm plinth.
shelf
    bookshelf 0.60-1.20 wide x 0.25-0.40 deep x 0.80-2.00 high, boards 16-25 mm, shelf
    pitch 0.28-0.40 m, back panel (70 %), books 15-60 mm thick, 0.15-0.32 m tall.
box
    a stack of 1-3 corrugated boxes up to 1.2 m high, the bottom one 0.25-0.70 x
    0.20-0.60 x 0.15-0.60 m, each next one 60-100 % of the one below and turned by up to
    +-0.3 rad, with packing tape on top.
bin
    open waste bin, 0.20-0.34 m across at the bottom, flaring by up to 25 %, 0.28-0.50 m
    high, 3-6 mm wall.
plant
    pot 0.18-0.40 m high, 0.16-0.32 m across at the bottom, flaring 10-35 %; foliage of
    4-8 ellipsoids to a total height of 0.50-1.80 m, on 1-3 stems when taller than 1 m.
"""

from __future__ import annotations

import numpy as np

from models.sim.materials import random_material
from models.sim.objects.primitives import (
    Mesh,
    assemble,
    box,
    cylinder_between,
    ellipsoid,
    lathe,
    pick_kind,
    rotate_about_z,
)
from models.sim.world import SimObject

CABINET_KINDS = ("filing", "storage")
SHELF_KINDS = ("shelf",)
BOX_KINDS = ("box",)
BIN_KINDS = ("bin",)
PLANT_KINDS = ("plant",)

#: Depths of a cabinet's front layers behind its +x face: handles end at the face,
#: fronts (18 mm) behind them, then the carcass.
_HANDLE_DEPTH_M, _FRONT_DEPTH_M = 0.022, 0.018
#: Highest stack of boxes make_box builds, metres.
_MAX_STACK_M = 1.2


def make_cabinet(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A filing or storage cabinet; ``attributes``: width, depth, height (m), n_drawers,
    n_doors."""
    kind = pick_kind(rng, CABINET_KINDS, kind)
    if kind == "filing":
        width, depth = rng.uniform(0.38, 0.50), rng.uniform(0.60, 0.72)
        n_drawers = int(rng.integers(2, 5))
        plinth = rng.uniform(0.03, 0.06)
        height = plinth + n_drawers * rng.uniform(0.28, 0.33) + 0.02
        family = "paint" if rng.random() < 0.5 else "paint_colored"
    else:
        width, depth, height = (
            rng.uniform(0.80, 1.20),
            rng.uniform(0.40, 0.60),
            rng.uniform(0.75, 2.00),
        )
        n_drawers = 2
        plinth = rng.uniform(0.03, 0.10)
        family = ("laminate", "wood", "paint")[int(rng.integers(3))]
    carcass_material = random_material(rng, family)
    front_material = carcass_material if rng.random() < 0.6 else random_material(rng, family)
    handle_material = random_material(rng, "metal" if rng.random() < 0.7 else "plastic_dark")
    x_face = depth / 2
    x_front = x_face - _HANDLE_DEPTH_M
    x_carcass = x_front - _FRONT_DEPTH_M
    y1, top = width / 2, height - 0.02
    carcass = box((-depth / 2, -y1, 0.0), (x_carcass, y1, height))
    gap = 0.003
    fronts, handles = [], []

    def front(y0, y1_, z0, z1):
        fronts.append(box((x_carcass, y0 + gap, z0 + gap), (x_front, y1_ - gap, z1 - gap)))

    def handle(y_centre, z_centre, along_y, length):
        half = np.array([length / 2, 0.006]) if along_y else np.array([0.006, length / 2])
        handles.append(
            box(
                (x_front, y_centre - half[0], z_centre - half[1]),
                (x_face, y_centre + half[0], z_centre + half[1]),
            )
        )

    n_doors = 0
    if kind == "filing":
        bounds = np.linspace(plinth, top, n_drawers + 1)
        pull = min(rng.uniform(0.12, 0.20), width - 0.1)
        for z0, z1 in zip(bounds[:-1], bounds[1:], strict=True):
            front(-y1, y1, z0, z1)
            handle(0.0, z1 - 0.05, True, pull)
    else:
        drawer_bottom = top - rng.uniform(0.12, 0.18)
        pull = rng.uniform(0.10, 0.16)
        for y0, y1_ in ((-y1, 0.0), (0.0, y1)):
            front(y0, y1_, drawer_bottom, top)
            handle((y0 + y1_) / 2, (drawer_bottom + top) / 2, True, pull)
        n_doors = 2
        bar = min(rng.uniform(0.10, 0.30), 0.5 * (drawer_bottom - plinth))
        bar_z = min(drawer_bottom - 0.08 - bar / 2, rng.uniform(0.9, 1.1))
        bar_z = max(bar_z, plinth + bar / 2 + 0.05)
        for y0, y1_, y_bar in ((-y1, 0.0, -0.05), (0.0, y1, 0.05)):
            front(y0, y1_, plinth, drawer_bottom)
            handle(y_bar, bar_z, False, bar)
    parts = [(carcass, carcass_material), (fronts, front_material), (handles, handle_material)]
    return assemble(
        "cabinet",
        kind,
        parts,
        {
            "width": width,
            "depth": depth,
            "height": height,
            "n_drawers": n_drawers,
            "n_doors": n_doors,
        },
    )


def make_shelf(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A bookshelf with random books; ``attributes``: width, depth, height (m), n_shelves
    (compartments), n_books, has_back."""
    kind = pick_kind(rng, SHELF_KINDS, kind)
    width, depth, height = (
        rng.uniform(0.60, 1.20),
        rng.uniform(0.25, 0.40),
        rng.uniform(0.80, 2.00),
    )
    board = rng.uniform(0.016, 0.025)
    plinth = rng.uniform(0.0, 0.08)
    has_back = bool(rng.random() < 0.7)
    back = rng.uniform(0.004, 0.008) if has_back else 0.0
    n_compartments = max(2, round((height - plinth - board) / rng.uniform(0.28, 0.40)))
    wood = random_material(rng, "wood" if rng.random() < 0.5 else "laminate")
    covers = [random_material(rng, "paper") for _ in range(int(rng.integers(3, 7)))]
    x0, x1, y1 = -depth / 2, depth / 2, width / 2
    inner = y1 - board
    frame = [box((x0, -y1, 0.0), (x1, -inner, height)), box((x0, inner, 0.0), (x1, y1, height))]
    board_bottoms = np.linspace(plinth, height - board, n_compartments + 1)
    frame += [box((x0 + back, -inner, z), (x1, inner, z + board)) for z in board_bottoms]
    if plinth > 0:
        frame.append(box((x1 - 0.03, -inner, 0.0), (x1 - 0.01, inner, plinth)))
    if has_back:
        frame.append(box((x0, -inner, plinth), (x0 + back, inner, height - board)))
    books: list[list[Mesh]] = [[] for _ in covers]
    for z_floor, z_ceiling in zip(board_bottoms[:-1] + board, board_bottoms[1:], strict=True):
        clear = z_ceiling - z_floor
        fill = rng.uniform(0.0, 0.95)
        y = -inner + rng.uniform(0.0, 0.05)
        while y < -inner + fill * 2 * inner:
            if rng.random() < 0.1:
                y += rng.uniform(0.03, 0.15)  # a gap between groups of books
                continue
            thickness = rng.uniform(0.015, 0.06)
            if y + thickness > inner:
                break
            tall = rng.uniform(0.15, min(0.32, clear - 0.01))
            deep = rng.uniform(0.12, min(0.25, depth - back - 0.02))
            front = x1 - rng.uniform(0.005, min(0.04, depth - back - deep - 0.005))
            books[int(rng.integers(len(covers)))].append(
                box((front - deep, y, z_floor), (front, y + thickness, z_floor + tall))
            )
            y += thickness + rng.uniform(0.0, 0.003)
    parts = [(frame, wood)] + [
        (meshes, cover) for meshes, cover in zip(books, covers, strict=True) if meshes
    ]
    return assemble(
        "shelf",
        kind,
        parts,
        {
            "width": width,
            "depth": depth,
            "height": height,
            "n_shelves": n_compartments,
            "n_books": sum(len(meshes) for meshes in books),
            "has_back": has_back,
        },
    )


def make_box(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A stack of 1-3 cardboard boxes (at most 1.2 m high); ``attributes``: n_boxes."""
    kind = pick_kind(rng, BOX_KINDS, kind)
    n_wanted = 1 + int(rng.random() < 0.35) + int(rng.random() < 0.15)
    cardboard = random_material(rng, "cardboard")
    tape = random_material(rng, "plastic_light" if rng.random() < 0.5 else "cardboard")
    size = np.array([rng.uniform(0.25, 0.70), rng.uniform(0.20, 0.60), rng.uniform(0.15, 0.60)])
    centre, z, yaw = np.zeros(2), 0.0, 0.0
    boxes, tapes = [], []
    for index in range(n_wanted):
        if index:
            below = size
            size = below * rng.uniform(0.6, 1.0, size=3)
            if z + size[2] > _MAX_STACK_M:
                break
            centre = centre + (below[:2] - size[:2]) / 2 * rng.uniform(-1.0, 1.0, size=2)
            yaw = yaw + rng.uniform(-0.3, 0.3)
        lo = np.array([*(centre - size[:2] / 2), z])
        hi = np.array([*(centre + size[:2] / 2), z + size[2]])
        pivot = (*centre, 0.0)
        boxes.append(rotate_about_z(box(lo, hi), yaw, pivot))
        strip = box(
            (lo[0], centre[1] - 0.024, hi[2] - 0.0005), (hi[0], centre[1] + 0.024, hi[2] + 0.001)
        )
        tapes.append(rotate_about_z(strip, yaw, pivot))
        z += size[2]
    return assemble("box", kind, [(boxes, cardboard), (tapes, tape)], {"n_boxes": len(boxes)})


def make_bin(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """An open cylindrical waste bin; ``attributes``: radius (top), height (m)."""
    kind = pick_kind(rng, BIN_KINDS, kind)
    bottom = rng.uniform(0.10, 0.17)
    top = bottom * rng.uniform(1.0, 1.25)
    height = rng.uniform(0.28, 0.50)
    wall = rng.uniform(0.003, 0.006)
    material = random_material(
        rng, ("plastic_dark", "plastic_light", "metal", "paint_colored")[int(rng.integers(4))]
    )
    shell = lathe(
        [
            (0.0, 0.0),
            (bottom, 0.0),
            (top, height),
            (top - wall, height),
            (bottom - wall, 0.01),
            (0.0, 0.01),
        ],
        resolution=20,
    )
    return assemble("bin", kind, [(shell, material)], {"radius": top, "height": height})


def make_plant(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A potted plant; ``attributes``: height (m), pot_height (m), n_stems (0 for a bush)."""
    kind = pick_kind(rng, PLANT_KINDS, kind)
    pot_height = rng.uniform(0.18, 0.40)
    pot_bottom = rng.uniform(0.08, 0.16)
    pot_top = pot_bottom * rng.uniform(1.10, 1.35)
    # Foliage needs at least 0.25 m above the pot's rim.
    height = max(rng.uniform(0.50, 1.80), pot_height + 0.3)
    n_stems = int(rng.integers(1, 4)) if height > 1.0 and rng.random() < 0.7 else 0
    pot_material = random_material(rng, "ceramic" if rng.random() < 0.6 else "plastic_dark")
    leaves = random_material(rng, "foliage")
    wall = 0.01
    pot = lathe(
        [
            (0.0, 0.0),
            (pot_bottom, 0.0),
            (pot_top, pot_height),
            (pot_top - wall, pot_height),
            (pot_bottom - wall, 0.02),
            (0.0, 0.02),
        ]
    )
    soil_z = pot_height - rng.uniform(0.02, 0.05)
    soil_radius = pot_bottom + (pot_top - pot_bottom) * soil_z / pot_height - wall - 0.002
    soil = cylinder_between((0, 0, soil_z - 0.02), (0, 0, soil_z), soil_radius, resolution=16)

    crown = rng.uniform(0.15, 0.35)
    crown_base = pot_height + 0.05 if n_stems == 0 else rng.uniform(0.45, 0.7) * height
    blobs, stems = [], []
    for index in range(int(rng.integers(4, 9))):
        radii = rng.uniform(0.08, 0.22) * rng.uniform(0.8, 1.2, size=3)
        radii[2] = min(radii[2], (height - crown_base) / 2)
        if index == 0:  # the top blob sets the plant's height
            centre = (0.0, 0.0, height - radii[2])
        else:
            offset = crown * 0.6 * rng.uniform(-1.0, 1.0, size=2)
            room = max(0.0, height - crown_base - 2 * radii[2])  # >= 0 despite rounding
            centre = (*offset, crown_base + radii[2] + room * rng.random())
        blobs.append(ellipsoid(centre, radii, resolution=6))
    for _ in range(n_stems):
        tip = (*(0.3 * crown * rng.uniform(-1.0, 1.0, size=2)), crown_base + 0.1)
        base = (*(0.3 * soil_radius * rng.uniform(-1.0, 1.0, size=2)), soil_z - 0.01)
        stems.append(cylinder_between(base, tip, rng.uniform(0.01, 0.02), resolution=8))
    parts = [(pot, pot_material), (soil, random_material(rng, "soil")), (blobs, leaves)]
    if stems:
        parts.append((stems, random_material(rng, "wood")))
    return assemble(
        "plant",
        kind,
        parts,
        {
            "height": height,
            "pot_height": pot_height,
            "n_stems": n_stems,
        },
    )
