"""Building fixtures that stand in rooms: door leaves and radiators.

Front convention (world.py): +x faces the room; a wall-mounted radiator's back (-x)
goes against the wall. Heights from the floor, metres. Dimension ranges are typical
catalogue values:

door
    a leaf 0.80-0.90 wide x 2.00-2.10 high x 35-45 mm thick, flush or with 2-6 raised
    panels (4 mm) on both faces; lever handles 0.95-1.05 m up, 60-80 mm from the lock
    edge, standing out 55-65 mm from each face.
radiator, on_legs
    a column radiator 0.06-0.22 deep x 0.30-0.90 high, 0.40-1.60 long (along y) rounded
    down to whole sections at a 45-60 mm pitch (at least 0.34), on two feet raising it
    80-150 mm.
radiator, wall_mounted
    a steel panel radiator 0.40-2.00 long x 0.30-0.90 high with 1-3 ribbed panels
    (vertical ribs at a 25-35 mm pitch) and convector fins, 0.10-0.20 m above the floor;
    its two pipes run down into the floor, which is what it stands on in its own frame.
"""

from __future__ import annotations

import numpy as np

from models.sim.materials import random_material
from models.sim.objects.primitives import assemble, bar_between, box, cylinder_between, pick_kind
from models.sim.world import SimObject

DOOR_KINDS = ("door",)
RADIATOR_KINDS = ("on_legs", "wall_mounted")


def make_door(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A door leaf standing on the floor; ``attributes``: width, height, thickness (m),
    n_panels (0 for a flush door), lock_side ("+y" or "-y")."""
    kind = pick_kind(rng, DOOR_KINDS, kind)
    width, height, thickness = (
        rng.uniform(0.80, 0.90),
        rng.uniform(2.00, 2.10),
        rng.uniform(0.035, 0.045),
    )
    flush = bool(rng.random() < 0.5)
    columns, rows = (0, 0) if flush else (int(rng.integers(1, 3)), int(rng.integers(2, 4)))
    lock_sign = 1.0 if rng.random() < 0.5 else -1.0
    handle_z = rng.uniform(0.95, 1.05)
    handle_y = lock_sign * (width / 2 - rng.uniform(0.06, 0.08))
    reach = rng.uniform(0.055, 0.065)
    lever = rng.uniform(0.12, 0.14)
    leaf_material = random_material(rng, ("paint", "wood", "laminate")[int(rng.integers(3))])
    handle_material = random_material(rng, "metal")
    half = thickness / 2
    leaf = box((-half, -width / 2, 0.0), (half, width / 2, height))
    panels = []
    if not flush:
        margin, mullion = rng.uniform(0.10, 0.14), rng.uniform(0.08, 0.12)
        ys = np.linspace(-width / 2 + margin, width / 2 - margin + mullion, columns + 1)
        zs = np.linspace(margin + 0.1, height - margin + mullion, rows + 1)
        for y0, y1 in zip(ys[:-1], ys[1:] - mullion, strict=True):
            for z0, z1 in zip(zs[:-1], zs[1:] - mullion, strict=True):
                for x in (half, -half - 0.004):
                    panels.append(box((x, y0, z0), (x + 0.004, y1, z1)))
    hardware = []
    for sign in (1.0, -1.0):
        face = sign * half
        hardware.append(
            cylinder_between(
                (face, handle_y, handle_z), (face + sign * 0.01, handle_y, handle_z), 0.025
            )
        )
        tip = face + sign * reach
        hardware.append(bar_between((face, handle_y, handle_z), (tip, handle_y, handle_z), 0.018))
        hardware.append(
            bar_between(
                (tip, handle_y + lock_sign * 0.009, handle_z),
                (tip, handle_y - lock_sign * lever, handle_z),
                0.018,
            )
        )
    parts = [(leaf, leaf_material), (hardware, handle_material)]
    if panels:
        parts.append((panels, leaf_material))
    return assemble(
        "door",
        kind,
        parts,
        {
            "width": width,
            "height": height,
            "thickness": thickness,
            "n_panels": columns * rows,
            "lock_side": "+y" if lock_sign > 0 else "-y",
        },
    )


def make_radiator(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A radiator; ``attributes``: length (along y), depth, height (of the heating body),
    clearance (its bottom above the floor), m; wall_mounted."""
    kind = pick_kind(rng, RADIATOR_KINDS, kind)
    material = random_material(rng, "paint")
    if kind == "on_legs":
        length, depth, height = (
            rng.uniform(0.40, 1.60),
            rng.uniform(0.06, 0.22),
            rng.uniform(0.30, 0.90),
        )
        clearance = rng.uniform(0.08, 0.15)
        pitch = rng.uniform(0.045, 0.06)
        n_sections = max(4, int(length / pitch))
        length = n_sections * pitch
        gap = rng.uniform(0.008, 0.012)
        y_starts = -length / 2 + pitch * np.arange(n_sections)
        body = [
            box(
                (-depth / 2, y + gap / 2, clearance),
                (depth / 2, y + pitch - gap / 2, clearance + height),
            )
            for y in y_starts
        ]
        header = rng.uniform(0.015, 0.02)
        for z in (clearance + 0.03, clearance + height - 0.03):
            body.append(cylinder_between((0.0, -length / 2, z), (0.0, length / 2, z), header))
        foot_y = length / 2 - 1.5 * pitch
        body += [
            box(
                (-depth / 2 - 0.02, y - 0.015, 0.0), (depth / 2 + 0.02, y + 0.015, clearance + 0.01)
            )
            for y in (-foot_y, foot_y)
        ]
        parts = [(body, material)]
    else:
        length, height = rng.uniform(0.40, 2.00), rng.uniform(0.30, 0.90)
        clearance = rng.uniform(0.10, 0.20)
        n_panels = int(rng.integers(1, 4))
        panel, fins = rng.uniform(0.012, 0.018), rng.uniform(0.025, 0.035)
        depth = n_panels * (panel + fins)
        top = clearance + height
        y1 = length / 2
        body = []
        for index in range(n_panels):
            front = depth / 2 - index * (panel + fins)
            body.append(box((front - panel, -y1, clearance), (front, y1, top)))
            # Convector fins behind each panel, set in from its edges.
            body.append(
                box(
                    (front - panel - fins, -y1 + 0.01, clearance + 0.02),
                    (front - panel, y1 - 0.01, top - 0.02),
                )
            )
        pitch = rng.uniform(0.025, 0.035)
        n_ribs = int((length - 0.04) / pitch)
        for y in -y1 + 0.02 + pitch * (np.arange(n_ribs) + 0.5):
            body.append(
                box(
                    (depth / 2, y - 0.005, clearance + 0.01),
                    (depth / 2 + 0.003, y + 0.005, top - 0.01),
                )
            )
        pipe = rng.uniform(0.0075, 0.011)
        pipe_y = y1 - rng.uniform(0.03, 0.06)
        pipe_x = -depth / 2 + 2 * pipe + 0.002  # keeps the valve body (2 x pipe) off the wall
        pipes = [
            cylinder_between((pipe_x, y, 0.0), (pipe_x, y, clearance + 0.03), pipe, resolution=10)
            for y in (-pipe_y, pipe_y)
        ]
        pipes.append(
            cylinder_between(
                (pipe_x, pipe_y, clearance - 0.06),
                (pipe_x, pipe_y, clearance - 0.01),
                2 * pipe,
                resolution=10,
            )
        )
        parts = [(body, material), (pipes, random_material(rng, "metal"))]
    return assemble(
        "radiator",
        kind,
        parts,
        {
            "length": length,
            "depth": depth,
            "height": height,
            "clearance": clearance,
            "wall_mounted": kind == "wall_mounted",
        },
    )
