"""Chairs and sofas.

Front convention (world.py): the backrest is at -x and the seat opens to +x. Heights
are measured from the floor, metres. Dimension ranges are typical catalogue values,
in line with office and contract furniture guidance (EN 1335-1 / ANSI-BIFMA for work
chairs, EN 12520 / Neufert's *Architects' Data* for domestic seating):

four_legged chair
    seat height (top) 0.43-0.48, seat 0.40-0.48 wide x 0.40-0.47 deep, backrest top
    0.80-0.95 reclined 0-10 deg; panel, horizontal-slat or spindle back over a lower rail
    0.03-0.08 above the seat; legs 25-45 mm, square or round, optional side stretchers.
swivel chair
    seat height 0.42-0.55 (the gas lift's range), seat 0.42-0.50 wide x 0.42-0.50 deep,
    cushion 0.06-0.10, backrest top 0.90-1.20 reclined 0-12 deg and 0.40-0.50 wide,
    five-star base 0.60-0.70 across on 50-60 mm casters, armrests (60 %) 0.18-0.26 above
    the seat.
armchair
    0.70-0.95 wide x 0.70-0.90 deep x 0.75-1.00 high, seat height 0.38-0.45, arms
    0.10-0.20 wide and 0.55-0.68 high, feet 0.04-0.14 high (70 %) or a plinth.
sofa
    two_seat 1.40-1.70 wide, three_seat 1.90-2.30 wide; 0.80-0.95 deep, back 0.75-0.90
    high, seat height 0.40-0.45, seat depth 0.50-0.60; arms (80 %) 0.10-0.25 wide,
    0.55-0.68 high; one seat cushion and one back cushion per seat.
"""

from __future__ import annotations

import numpy as np

from models.sim.materials import random_material
from models.sim.objects.primitives import (
    Mesh,
    assemble,
    bar_between,
    box,
    centred_box,
    cylinder_between,
    pick_kind,
    rotate_about_z,
    set_on_floor,
    tilt_back,
)
from models.sim.world import Material, SimObject

CHAIR_KINDS = ("four_legged", "swivel", "armchair")
SOFA_KINDS = ("two_seat", "three_seat")

_UPHOLSTERY = ("fabric", "fabric_dark", "leather")


def make_chair(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A chair of ``kind`` (one of :data:`CHAIR_KINDS`, drawn uniformly when None).

    ``attributes``: seat_height, seat_width, seat_depth, back_height (m), has_arms,
    recline_rad, plus per kind: back_style (four_legged), base_diameter (swivel).
    """
    kind = pick_kind(rng, CHAIR_KINDS, kind)
    if kind == "four_legged":
        return _four_legged_chair(rng)
    if kind == "swivel":
        return _swivel_chair(rng)
    return _armchair(rng)


def make_sofa(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A sofa of ``kind`` (one of :data:`SOFA_KINDS`, drawn uniformly when None).

    ``attributes``: n_seats, width, depth, back_height, seat_height, seat_depth,
    has_arms, arm_height (0 without arms), m.
    """
    kind = pick_kind(rng, SOFA_KINDS, kind)
    n_seats = 2 if kind == "two_seat" else 3
    width = rng.uniform(1.40, 1.70) if n_seats == 2 else rng.uniform(1.90, 2.30)
    depth = rng.uniform(0.80, 0.95)
    height = rng.uniform(0.75, 0.90)
    has_arms = bool(rng.random() < 0.8)
    arm_width = rng.uniform(0.10, 0.25) if has_arms else 0.0
    parts, attributes = _upholstered(
        rng,
        width=width,
        depth=depth,
        height=height,
        seat_height=rng.uniform(0.40, 0.45),
        seat_depth=rng.uniform(0.50, 0.60),
        n_seats=n_seats,
        arm_width=arm_width,
        back_cushions=True,
    )
    return assemble("sofa", kind, parts, {"n_seats": n_seats, **attributes})


def _four_legged_chair(rng: np.random.Generator) -> SimObject:
    seat_height = rng.uniform(0.43, 0.48)
    seat_width = rng.uniform(0.40, 0.48)
    seat_depth = rng.uniform(0.40, 0.47)
    seat_thickness = rng.uniform(0.02, 0.05)
    back_top = rng.uniform(0.80, 0.95)
    leg = rng.uniform(0.025, 0.045)
    round_legs = bool(rng.random() < 0.4)
    recline = rng.uniform(0.0, np.deg2rad(10.0))
    back_style = ("panel", "slats", "spindles")[int(rng.integers(3))]
    frame = random_material(rng, "wood" if rng.random() < 0.6 else "metal")
    if rng.random() < 0.5:
        seat_material = frame
    else:
        seat_material = random_material(
            rng,
            ("fabric", "fabric_dark", "plastic_dark", "plastic_light", "leather")[
                int(rng.integers(5))
            ],
        )
    back_material = seat_material if back_style == "panel" else frame

    def member(start, end, size):
        if round_legs:
            return cylinder_between(start, end, size / 2, resolution=10)
        return bar_between(start, end, size)

    seat_bottom = seat_height - seat_thickness
    x_front, x_rear = seat_depth / 2 - leg / 2 - 0.01, -seat_depth / 2 + leg / 2 + 0.01
    y_leg = seat_width / 2 - leg / 2 - 0.01
    frame_meshes = []
    for y in (-y_leg, y_leg):
        frame_meshes.append(member((x_front, y, 0.0), (x_front, y, seat_bottom), leg))
        frame_meshes.append(member((x_rear, y, 0.0), (x_rear, y, seat_bottom), leg))
    if rng.random() < 0.5:
        stretcher_z = rng.uniform(0.12, 0.22)
        for y in (-y_leg, y_leg):
            frame_meshes.append(
                member((x_rear, y, stretcher_z), (x_front, y, stretcher_z), 0.6 * leg)
            )

    # The back is built upright on the rear legs, then reclined about the seat's rear edge.
    post_length = (back_top - seat_bottom) / np.cos(recline)
    post_top = seat_bottom + post_length
    posts = [member((x_rear, y, seat_bottom), (x_rear, y, post_top), leg) for y in (-y_leg, y_leg)]
    slat_depth = rng.uniform(0.015, 0.025)
    rail_low = seat_height + rng.uniform(0.03, 0.08)
    rail_high = seat_height + rng.uniform(0.12, 0.16)
    top = post_top - rng.uniform(0.0, 0.03)
    back_meshes: list[Mesh] = []

    def slat(z0, z1, y0=-y_leg, y1=y_leg, depth=slat_depth):
        return box((x_rear - depth / 2, y0, z0), (x_rear + depth / 2, y1, z1))

    if back_style == "panel":
        back_meshes.append(slat(rail_low, top, depth=max(slat_depth, 0.03)))
    elif back_style == "slats":
        n_upper = int(rng.integers(1, 4))
        height = (top - rail_high) * rng.uniform(0.35, 0.6) / n_upper
        back_meshes.append(slat(rail_low, rail_high))
        for z_top in np.linspace(top, rail_high + height + 0.03, n_upper):
            back_meshes.append(slat(z_top - height, z_top))
    else:
        top_rail = rng.uniform(0.05, 0.10)
        back_meshes += [slat(rail_low, rail_high), slat(top - top_rail, top)]
        n_spindles = int(rng.integers(3, 8))
        spindle = rng.uniform(0.015, 0.025)
        for y in np.linspace(-y_leg, y_leg, n_spindles + 2)[1:-1]:
            back_meshes.append(
                box(
                    (x_rear - spindle / 2, y - spindle / 2, rail_high),
                    (x_rear + spindle / 2, y + spindle / 2, top - top_rail),
                )
            )
    tilt_back(posts + back_meshes, recline, (x_rear, 0.0, seat_bottom))
    seat = box(
        (-seat_depth / 2, -seat_width / 2, seat_bottom),
        (seat_depth / 2, seat_width / 2, seat_height),
    )
    parts = [(frame_meshes + posts, frame), (seat, seat_material), (back_meshes, back_material)]
    return _finish_chair(
        "four_legged",
        parts,
        {
            "seat_height": seat_height,
            "seat_width": seat_width,
            "seat_depth": seat_depth,
            "has_arms": False,
            "recline_rad": recline,
            "back_style": back_style,
        },
    )


def _swivel_chair(rng: np.random.Generator) -> SimObject:
    seat_height = rng.uniform(0.42, 0.55)
    seat_width = rng.uniform(0.42, 0.50)
    seat_depth = rng.uniform(0.42, 0.50)
    cushion = rng.uniform(0.06, 0.10)
    back_top = rng.uniform(max(0.90, seat_height + 0.40), 1.20)
    back_width = rng.uniform(0.40, min(0.50, seat_width))
    back_thickness = rng.uniform(0.05, 0.09)
    back_gap = rng.uniform(0.03, 0.07)
    recline = rng.uniform(0.0, np.deg2rad(12.0))
    base_radius = rng.uniform(0.25, 0.29)  # hub to caster stem; the casters add 5-6 cm
    caster_radius = rng.uniform(0.025, 0.03)
    caster_width = rng.uniform(0.018, 0.025)
    spoke_width, spoke_height = rng.uniform(0.035, 0.05), rng.uniform(0.025, 0.04)
    column_radius = rng.uniform(0.022, 0.03)
    seat_x = rng.uniform(0.0, 0.04)  # the seat sits a little ahead of the column
    has_arms = bool(rng.random() < 0.6)
    phase = rng.uniform(0.0, 2 * np.pi / 5)
    base_material = random_material(rng, "plastic_dark" if rng.random() < 0.7 else "metal")
    dark = random_material(rng, "plastic_dark")
    upholstery = random_material(rng, ("fabric", "fabric_dark", "leather")[int(rng.integers(3))])
    back_material = upholstery if rng.random() < 0.6 else random_material(rng, "fabric_dark")

    spoke_bottom = 2 * caster_radius + rng.uniform(0.01, 0.015)
    spoke_top = spoke_bottom + spoke_height
    base_meshes, caster_meshes = [], []
    for k in range(5):
        angle = phase + 2 * np.pi * k / 5
        spoke = centred_box(
            ((base_radius + 0.02) / 2, 0.0, (spoke_bottom + spoke_top) / 2),
            (base_radius + 0.02, spoke_width, spoke_height),
        )
        base_meshes.append(rotate_about_z(spoke, angle))
        end = base_radius * np.array([np.cos(angle), np.sin(angle)])
        caster_meshes.append(
            cylinder_between((*end, caster_radius), (*end, spoke_bottom), 0.008, resolution=8)
        )
        rolling = rng.uniform(0.0, 2 * np.pi)
        centre = end + 0.02 * np.array([np.cos(rolling), np.sin(rolling)])
        axle = caster_width / 2 * np.array([-np.sin(rolling), np.cos(rolling), 0.0])
        wheel_centre = np.array([*centre, caster_radius])
        wheel = cylinder_between(wheel_centre - axle, wheel_centre + axle, caster_radius)
        set_on_floor([wheel])
        caster_meshes.append(wheel)
    hub_top = spoke_top + 0.02
    base_meshes.append(cylinder_between((0, 0, spoke_bottom - 0.005), (0, 0, hub_top), 0.045))
    mechanism_top = seat_height - cushion
    mechanism_bottom = mechanism_top - rng.uniform(0.04, 0.06)
    column = cylinder_between((0, 0, hub_top), (0, 0, mechanism_bottom), column_radius)
    mechanism = centred_box(
        (seat_x, 0.0, (mechanism_top + mechanism_bottom) / 2),
        (rng.uniform(0.18, 0.24), rng.uniform(0.18, 0.24), mechanism_top - mechanism_bottom),
    )
    seat = box(
        (seat_x - seat_depth / 2, -seat_width / 2, mechanism_top),
        (seat_x + seat_depth / 2, seat_width / 2, seat_height),
    )

    back_front = seat_x - seat_depth / 2 + rng.uniform(0.0, 0.03)
    back_bottom = seat_height + back_gap
    back_length = (back_top - back_bottom) / np.cos(recline)
    back = box(
        (back_front - back_thickness, -back_width / 2, back_bottom),
        (back_front, back_width / 2, back_bottom + back_length),
    )
    spine_x = back_front - back_thickness - 0.012
    spine = box(
        (spine_x - 0.01, -0.03, mechanism_bottom), (spine_x + 0.01, 0.03, back_bottom + 0.15)
    )
    tilt_back([back, spine], recline, (back_front - back_thickness / 2, 0.0, seat_height))
    spine_arm = box((spine_x, -0.025, mechanism_bottom), (seat_x, 0.025, mechanism_bottom + 0.02))

    arm_meshes = []
    arm_height = seat_height + rng.uniform(0.18, 0.26) if has_arms else 0.0
    if has_arms:
        pad_length, pad_width = rng.uniform(0.22, 0.28), rng.uniform(0.06, 0.09)
        pad_x = seat_x - rng.uniform(0.0, 0.05)
        for side in (-1.0, 1.0):
            y = side * (seat_width / 2 + 0.025)
            arm_meshes.append(
                bar_between((seat_x, y, mechanism_bottom), (seat_x, y, arm_height - 0.02), 0.03)
            )
            arm_meshes.append(
                box(
                    (seat_x - 0.015, min(y, 0.5 * y), mechanism_bottom),
                    (seat_x + 0.015, max(y, 0.5 * y), mechanism_bottom + 0.02),
                )
            )
            arm_meshes.append(
                box(
                    (pad_x - pad_length / 2, y - pad_width / 2, arm_height - 0.025),
                    (pad_x + pad_length / 2, y + pad_width / 2, arm_height),
                )
            )
    parts = [
        (base_meshes, base_material),
        (caster_meshes, dark),
        ([column, mechanism, spine, spine_arm, *arm_meshes], dark),
        (seat, upholstery),
        (back, back_material),
    ]
    return _finish_chair(
        "swivel",
        parts,
        {
            "seat_height": seat_height,
            "seat_width": seat_width,
            "seat_depth": seat_depth,
            "has_arms": has_arms,
            "arm_height": arm_height,
            "recline_rad": recline,
            "base_diameter": 2 * (base_radius + 0.02 + caster_radius),
        },
    )


def _armchair(rng: np.random.Generator) -> SimObject:
    width = rng.uniform(0.70, 0.95)
    depth = rng.uniform(0.70, 0.90)
    seat_height = rng.uniform(0.38, 0.45)
    parts, attributes = _upholstered(
        rng,
        width=width,
        depth=depth,
        height=rng.uniform(0.75, 1.00),
        seat_height=seat_height,
        seat_depth=rng.uniform(0.45, 0.55),
        n_seats=1,
        arm_width=rng.uniform(0.10, min(0.20, (width - 0.48) / 2)),
        back_cushions=bool(rng.random() < 0.5),
    )
    return _finish_chair(
        "armchair",
        parts,
        {
            "seat_height": seat_height,
            "seat_width": width - 2 * attributes["arm_width"],
            "seat_depth": attributes["seat_depth"],
            "has_arms": True,
            "arm_height": attributes["arm_height"],
            "recline_rad": 0.0,
        },
    )


def _finish_chair(kind: str, parts, attributes: dict) -> SimObject:
    chair = assemble("chair", kind, parts, attributes)
    chair.attributes["back_height"] = chair.extent[2]  # the backrest is the highest part
    return chair


def _upholstered(
    rng: np.random.Generator,
    *,
    width: float,
    depth: float,
    height: float,
    seat_height: float,
    seat_depth: float,
    n_seats: int,
    arm_width: float,
    back_cushions: bool,
) -> tuple[list[tuple[list[Mesh], Material]], dict]:
    """Parts of an upholstered seat (armchair or sofa): base, back, arms (when
    ``arm_width`` > 0), ``n_seats`` seat cushions and optional back cushions, on feet or
    a plinth. ``seat_depth`` is clipped so that the back keeps >= 0.18 m."""
    has_feet = bool(rng.random() < 0.7)
    foot_height = rng.uniform(0.04, 0.14) if has_feet else 0.0
    seat_cushion = rng.uniform(0.10, 0.18)
    seat_depth = min(seat_depth, depth - 0.20)
    rest = depth - seat_depth
    back_cushion = rng.uniform(0.10, min(0.18, rest - 0.08)) if back_cushions else 0.0
    back_frame = rest - back_cushion
    arm_height = min(rng.uniform(0.55, 0.68), height - 0.05) if arm_width > 0 else 0.0
    cushion_gap = rng.uniform(0.004, 0.01)
    back_cushion_top = height - rng.uniform(0.0, 0.08)
    body = random_material(rng, _UPHOLSTERY[int(rng.integers(len(_UPHOLSTERY)))])
    cushions = body if rng.random() < 0.7 else random_material(rng, body.name)

    x0, x1, y1 = -depth / 2, depth / 2, width / 2
    inner = y1 - arm_width
    base_top = seat_height - seat_cushion
    body_meshes = [
        box((x0, -inner, foot_height), (x1, inner, base_top)),
        box((x0, -y1, foot_height), (x0 + back_frame, y1, height)),
    ]
    if arm_width > 0:
        body_meshes += [
            box((x0, -y1, foot_height), (x1, -inner, arm_height)),
            box((x0, inner, foot_height), (x1, y1, arm_height)),
        ]
    cushion_width = (2 * inner - (n_seats - 1) * cushion_gap) / n_seats
    cushion_meshes = []
    for seat in range(n_seats):
        y_lo = -inner + seat * (cushion_width + cushion_gap)
        cushion_meshes.append(
            box((x0 + back_frame, y_lo, base_top), (x1, y_lo + cushion_width, seat_height))
        )
        if back_cushion > 0:
            cushion_meshes.append(
                box(
                    (x0 + back_frame, y_lo, seat_height),
                    (x0 + back_frame + back_cushion, y_lo + cushion_width, back_cushion_top),
                )
            )
    parts = [(body_meshes, body), (cushion_meshes, cushions)]
    if has_feet:
        feet_material = random_material(
            rng, ("wood", "metal", "plastic_dark")[int(rng.integers(3))]
        )
        inset = rng.uniform(0.03, 0.06)
        xs = (x0 + inset, x1 - inset)
        ys = (-y1 + inset, 0.0, y1 - inset) if width > 1.8 else (-y1 + inset, y1 - inset)
        foot = rng.uniform(0.02, 0.03)
        feet = [
            cylinder_between((x, y, 0.0), (x, y, foot_height + 0.01), foot, resolution=10)
            for x in xs
            for y in ys
        ]
        parts.append((feet, feet_material))
    return parts, {
        "width": width,
        "depth": depth,
        "back_height": height,
        "seat_height": seat_height,
        "seat_depth": seat_depth,
        "has_arms": arm_width > 0,
        "arm_width": arm_width,
        "arm_height": arm_height,
    }
