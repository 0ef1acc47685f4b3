"""Desks.

Front convention (world.py): the user sits at +x, so the knee space opens to +x and a
modesty panel, when there is one, closes the back (-x). Heights from the floor, metres.
Dimension ranges are typical office-desk catalogue values (EN 527-1 gives 0.72-0.76 m
for fixed-height desk tops):

four_legged
    top height 0.72-0.76, 1.00-1.80 wide (along y) x 0.60-0.90 deep (along x), top
    18-40 mm thick; legs 40-60 mm, square or round, inset 0-50 mm; optional apron rails
    50-80 mm high (50 %) and modesty panel at the back (50 %) from 0.20-0.35 m up.
pedestal
    as above but 1.20-1.80 wide (>= 1.50 with two pedestals); drawer pedestals
    0.38-0.45 wide with 2-4 drawer fronts and handles on one side (+y or -y, a full-depth
    panel leg on the other) or both; always a modesty panel at the back.
"""

from __future__ import annotations

import numpy as np

from models.sim.materials import random_material
from models.sim.objects.primitives import Mesh, assemble, box, cylinder_between, pick_kind
from models.sim.world import SimObject

DESK_KINDS = ("four_legged", "pedestal")

_TOP_FAMILIES = ("laminate", "wood", "laminate", "paint")


def make_desk(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A desk of ``kind`` (one of :data:`DESK_KINDS`, drawn uniformly when None).

    ``attributes``: top_height, width (along y), depth (along x), top_thickness (m),
    has_modesty_panel, pedestals (list of "+y" / "-y" sides, empty for four_legged).
    """
    kind = pick_kind(rng, DESK_KINDS, kind)
    height = rng.uniform(0.72, 0.76)
    depth = rng.uniform(0.60, 0.90)
    top_thickness = rng.uniform(0.018, 0.040)
    if kind == "four_legged":
        width = rng.uniform(1.00, 1.80)
    else:
        sides = (["+y"], ["-y"], ["+y", "-y"])[int(rng.integers(3))]
        width = rng.uniform(1.50 if len(sides) == 2 else 1.20, 1.80)
    top_material = random_material(rng, _TOP_FAMILIES[int(rng.integers(len(_TOP_FAMILIES)))])
    under = height - top_thickness  # underside of the top
    x0, x1, y1 = -depth / 2, depth / 2, width / 2
    top = box((x0, -y1, under), (x1, y1, height))
    panel_thickness = rng.uniform(0.016, 0.025)
    attributes = {
        "top_height": height,
        "width": width,
        "depth": depth,
        "top_thickness": top_thickness,
    }

    if kind == "four_legged":
        frame_material = random_material(rng, "metal" if rng.random() < 0.5 else "wood")
        leg = rng.uniform(0.04, 0.06)
        inset = rng.uniform(0.0, 0.05)
        round_legs = bool(rng.random() < 0.4)
        xl, yl = x1 - inset - leg / 2, y1 - inset - leg / 2
        frame: list[Mesh] = []
        for x in (-xl, xl):
            for y in (-yl, yl):
                if round_legs:
                    frame.append(cylinder_between((x, y, 0.0), (x, y, under), leg / 2))
                else:
                    frame.append(
                        box((x - leg / 2, y - leg / 2, 0.0), (x + leg / 2, y + leg / 2, under))
                    )
        if rng.random() < 0.5:
            apron = rng.uniform(0.05, 0.08)
            rail = 0.02
            z0 = under - apron
            frame += [
                box((-xl - rail / 2, -yl, z0), (-xl + rail / 2, yl, under)),
                box((xl - rail / 2, -yl, z0), (xl + rail / 2, yl, under)),
                box((-xl, -yl - rail / 2, z0), (xl, -yl + rail / 2, under)),
                box((-xl, yl - rail / 2, z0), (xl, yl + rail / 2, under)),
            ]
        has_panel = bool(rng.random() < 0.5)
        parts = [(top, top_material), (frame, frame_material)]
        if has_panel:
            panel_bottom = rng.uniform(0.20, 0.35)
            panel_x = -xl + leg / 2
            panel = box((panel_x, -yl, panel_bottom), (panel_x + panel_thickness, yl, under))
            parts.append((panel, top_material))
        attributes.update(has_modesty_panel=has_panel, pedestals=[])
        return assemble("desk", kind, parts, attributes)

    carcass_material = top_material if rng.random() < 0.6 else random_material(rng, "laminate")
    front_material = (
        carcass_material
        if rng.random() < 0.5
        else random_material(rng, ("laminate", "paint", "wood")[int(rng.integers(3))])
    )
    handle_material = random_material(rng, "metal" if rng.random() < 0.6 else "plastic_dark")
    pedestal_width = rng.uniform(0.38, 0.45)
    setback = rng.uniform(0.05, 0.08)  # the pedestal's front face behind the top's edge
    front_x = x1 - setback
    carcass, fronts, handles = [], [], []
    inner_edges = []
    for side in ("+y", "-y"):
        sign = 1.0 if side == "+y" else -1.0
        outer = sign * (y1 - 0.01)
        if side in sides:
            inner = outer - sign * pedestal_width
            carcass.append(
                box((x0 + 0.01, min(outer, inner), 0.0), (front_x, max(outer, inner), under))
            )
            fronts_, handles_ = _drawer_fronts(
                rng, front_x, min(outer, inner), max(outer, inner), under
            )
            fronts += fronts_
            handles += handles_
        else:
            inner = outer - sign * panel_thickness
            carcass.append(
                box((x0 + 0.02, min(outer, inner), 0.0), (x1 - 0.02, max(outer, inner), under))
            )
        inner_edges.append(inner)
    panel_bottom = rng.uniform(0.20, 0.35)
    panel = box(
        (x0 + 0.02, inner_edges[1], panel_bottom),
        (x0 + 0.02 + panel_thickness, inner_edges[0], under),
    )
    parts = [
        (top, top_material),
        ([*carcass, panel], carcass_material),
        (fronts, front_material),
        (handles, handle_material),
    ]
    attributes.update(has_modesty_panel=True, pedestals=list(sides))
    return assemble("desk", kind, parts, attributes)


def _drawer_fronts(
    rng: np.random.Generator, front_x: float, y0: float, y1: float, top: float
) -> tuple[list[Mesh], list[Mesh]]:
    """Drawer fronts (18 mm proud of a pedestal's face at ``front_x``) and their handles
    for a pedestal spanning ``y0``-``y1`` from a 40-80 mm plinth up to ``top``, m."""
    plinth = rng.uniform(0.04, 0.08)
    n_drawers = int(rng.integers(2, 5))
    gap = 0.003
    # A deeper file drawer at the bottom when there are few drawers, equal ones otherwise.
    shares = np.ones(n_drawers)
    if n_drawers <= 3:
        shares[0] = rng.uniform(1.5, 2.0)
    bounds = plinth + np.concatenate([[0.0], np.cumsum(shares)]) / shares.sum() * (top - plinth)
    handle_width = min(rng.uniform(0.10, 0.16), y1 - y0 - 0.06)
    handle_drop = rng.uniform(0.03, 0.05)
    y_mid = (y0 + y1) / 2
    fronts, handles = [], []
    for z0, z1 in zip(bounds[:-1], bounds[1:], strict=True):
        fronts.append(box((front_x, y0 + gap, z0 + gap), (front_x + 0.018, y1 - gap, z1 - gap)))
        z = z1 - handle_drop
        handles.append(
            box(
                (front_x + 0.018, y_mid - handle_width / 2, z - 0.006),
                (front_x + 0.04, y_mid + handle_width / 2, z + 0.006),
            )
        )
    return fronts, handles
