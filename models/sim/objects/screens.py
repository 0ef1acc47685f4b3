"""Computer monitors.

Front convention (world.py): the screen faces +x. A monitor stands on its own base
at z = 0 in its own frame; scenes put it on a desk by setting ``position`` z to the
top height. Sizes are nominal diagonals, as sold; dimension ranges are typical of
monitor data sheets:

flat
    19-32 in 16:9 (60 %), 19-30 in 16:10 (25 %) or 19-21 in 4:3 (15 %); bezel 6-25 mm
    (the bottom one up to 20 mm wider); panel 12-25 mm thick with a 20-50 mm rear
    housing; panel bottom 40-150 mm above the base; tilted back 0-8 deg; neck on a
    rectangular plate 0.18-0.28 x 0.14-0.22 m or a disc 0.18-0.26 m across.
crt
    15-19 in 4:3; casing 0.35-0.45 m deep with a 50-90 mm front bezel box and a tube
    housing tapering to 50-70 % of the front width and 55-80 % of its height; side
    bezel 25-45 mm, top 25-40 mm, bottom 40-70 mm; on a 20-50 mm tilt-swivel plinth.
"""

from __future__ import annotations

import numpy as np

from models.sim.materials import random_material
from models.sim.objects.primitives import (
    assemble,
    box,
    cylinder_between,
    hexahedron,
    pick_kind,
    tilt_back,
)
from models.sim.world import SimObject

MONITOR_KINDS = ("flat", "crt")

_INCH_M = 0.0254
#: (name, width / height, diagonal range in inches, cumulative probability).
_FLAT_ASPECTS = (
    ("16:9", 16 / 9, (19.0, 32.0), 0.60),
    ("16:10", 16 / 10, (19.0, 30.0), 0.85),
    ("4:3", 4 / 3, (19.0, 21.0), 1.00),
)


def make_monitor(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A monitor of ``kind`` (one of :data:`MONITOR_KINDS`, drawn uniformly when None).

    ``attributes``: diagonal_in (inches), aspect ("16:9", ...), screen_width,
    screen_height, screen_center_height (of the screen face above the base, m),
    tilt_rad.
    """
    kind = pick_kind(rng, MONITOR_KINDS, kind)
    return _flat_monitor(rng) if kind == "flat" else _crt_monitor(rng)


def _screen_size(diagonal_in: float, aspect: float) -> tuple[float, float]:
    """Width and height (m) of a screen with ``diagonal_in`` inches and ``aspect`` w/h."""
    width = diagonal_in * _INCH_M * aspect / np.hypot(aspect, 1.0)
    return width, width / aspect


def _flat_monitor(rng: np.random.Generator) -> SimObject:
    draw = rng.random()
    name, aspect, diagonals, _ = next(a for a in _FLAT_ASPECTS if draw < a[3])
    diagonal = rng.uniform(*diagonals)
    screen_width, screen_height = _screen_size(diagonal, aspect)
    bezel = rng.uniform(0.006, 0.025)
    bottom_bezel = bezel + rng.uniform(0.0, 0.02)
    slab = rng.uniform(0.012, 0.025)
    housing_depth = rng.uniform(0.02, 0.05)
    housing_share = rng.uniform(0.6, 0.9, size=2)
    elevation = rng.uniform(0.04, 0.15)
    tilt = rng.uniform(0.0, np.deg2rad(8.0))
    neck_width, neck_depth = rng.uniform(0.04, 0.08), rng.uniform(0.02, 0.04)
    base_x = rng.uniform(0.0, 0.04)
    disc_base = bool(rng.random() < 0.3)
    base_thickness = rng.uniform(0.012, 0.02)
    housing_material = random_material(
        rng,
        ("plastic_dark", "plastic_dark", "plastic_dark", "plastic_light", "metal")[
            int(rng.integers(5))
        ],
    )
    base_material = housing_material if rng.random() < 0.7 else random_material(rng, "metal")
    screen_material = random_material(rng, "screen")

    panel_width = screen_width + 2 * bezel
    panel_bottom = base_thickness + elevation
    panel_top = panel_bottom + bottom_bezel + screen_height + bezel
    screen_bottom = panel_bottom + bottom_bezel
    centre_z = screen_bottom + screen_height / 2
    housing_back = neck_depth / 2 - 0.005
    front = housing_back + housing_depth + slab
    panel = box((front - slab, -panel_width / 2, panel_bottom), (front, panel_width / 2, panel_top))
    screen = box(
        (front - 0.002, -screen_width / 2, screen_bottom),
        (front + 0.001, screen_width / 2, screen_bottom + screen_height),
    )
    housing_half = housing_share * [panel_width / 2, (panel_top - panel_bottom) / 2]
    housing = box(
        (housing_back, -housing_half[0], centre_z - housing_half[1]),
        (front - slab, housing_half[0], centre_z + housing_half[1]),
    )
    pivot_x = housing_back + housing_depth / 2
    tilt_back([panel, screen, housing], tilt, (pivot_x, 0.0, centre_z))
    neck = box(
        (-neck_depth / 2, -neck_width / 2, base_thickness / 2),
        (neck_depth / 2, neck_width / 2, centre_z),
    )
    if disc_base:
        base = cylinder_between(
            (base_x, 0.0, 0.0),
            (base_x, 0.0, base_thickness),
            rng.uniform(0.09, 0.13),
            resolution=24,
        )
    else:
        base_depth, base_width = rng.uniform(0.14, 0.22), rng.uniform(0.18, 0.28)
        base = box(
            (base_x - base_depth / 2, -base_width / 2, 0.0),
            (base_x + base_depth / 2, base_width / 2, base_thickness),
        )
    parts = [
        ([panel, housing, neck], housing_material),
        (base, base_material),
        (screen, screen_material),
    ]
    return assemble(
        "monitor",
        "flat",
        parts,
        {
            "diagonal_in": diagonal,
            "aspect": name,
            "screen_width": screen_width,
            "screen_height": screen_height,
            "tilt_rad": tilt,
            # The tilt turns the screen about a pivot behind it, lifting its centre slightly.
            "screen_center_height": centre_z + (front - pivot_x) * np.sin(tilt),
        },
    )


def _crt_monitor(rng: np.random.Generator) -> SimObject:
    diagonal = rng.uniform(15.0, 19.0)
    screen_width, screen_height = _screen_size(diagonal, 4 / 3)
    side, top, bottom = (
        rng.uniform(0.025, 0.045),
        rng.uniform(0.025, 0.04),
        rng.uniform(0.04, 0.07),
    )
    front_depth = rng.uniform(0.05, 0.09)
    depth = rng.uniform(0.35, 0.45)
    back_share = rng.uniform(0.5, 0.7), rng.uniform(0.55, 0.8)
    back_rise = rng.uniform(-0.02, 0.03)
    plinth_height = rng.uniform(0.02, 0.05)
    plinth_size = rng.uniform(0.22, 0.30, size=2)
    plinth_setback = rng.uniform(0.02, 0.08)  # of the plinth's front edge behind the bezel
    casing_material = random_material(
        rng, "plastic_light" if rng.random() < 0.7 else "plastic_dark"
    )
    screen_material = random_material(rng, "screen")

    front_width, front_height = screen_width + 2 * side, screen_height + top + bottom
    front = depth / 2
    casing_bottom = plinth_height
    front_centre = casing_bottom + front_height / 2
    bezel = box(
        (front - front_depth, -front_width / 2, casing_bottom),
        (front, front_width / 2, casing_bottom + front_height),
    )
    # The tube housing: a frustum from just inside the bezel box to the back face.
    corners = np.empty((2, 2, 2, 3))
    faces = (
        (
            front - depth,
            back_share[0] * front_width,
            back_share[1] * front_height,
            front_centre + back_rise,
        ),
        (front - front_depth + 0.001, 0.97 * front_width, 0.97 * front_height, front_centre),
    )
    for i, (x, width, height, centre) in enumerate(faces):
        for j in range(2):
            for k in range(2):
                corners[i, j, k] = (x, (j - 0.5) * width, centre + (k - 0.5) * height)
    housing = hexahedron(corners)
    screen_bottom = casing_bottom + bottom
    screen = box(
        (front - 0.002, -screen_width / 2, screen_bottom),
        (front + 0.004, screen_width / 2, screen_bottom + screen_height),
    )
    plinth_x = front - plinth_setback - plinth_size[0] / 2
    plinth = box(
        (plinth_x - plinth_size[0] / 2, -plinth_size[1] / 2, 0.0),
        (plinth_x + plinth_size[0] / 2, plinth_size[1] / 2, plinth_height),
    )
    parts = [([bezel, housing, plinth], casing_material), (screen, screen_material)]
    return assemble(
        "monitor",
        "crt",
        parts,
        {
            "diagonal_in": diagonal,
            "aspect": "4:3",
            "screen_width": screen_width,
            "screen_height": screen_height,
            "tilt_rad": 0.0,
            "screen_center_height": screen_bottom + screen_height / 2,
        },
    )
