"""Standing people.

Front convention (world.py): the person faces +x (face, toes). Heights from the floor,
metres. Stature 1.55-1.95 m (about the 5th-percentile woman to the 99th-percentile man
of adult populations); body segments follow Drillis & Contini's (1966) proportions of
stature H: chin 0.870 H, shoulder 0.818 H, elbow 0.630 H, wrist 0.485 H, hip 0.530 H,
knee 0.285 H, ankle 0.039 H, shoulder width 0.259 H, hip width 0.191 H, foot length
0.152 H. A girth factor of 0.9-1.15 widens or narrows the limbs and torso; the arms
swing 0-15 deg, hang 2-5 deg out and bend 0-30 deg at the elbow; the feet stand
0.05-0.07 H from the midline with 5-15 deg toe-out.
"""

from __future__ import annotations

import numpy as np

from models.sim.materials import random_material
from models.sim.objects.primitives import (
    assemble,
    box,
    cylinder_between,
    ellipsoid,
    hexahedron,
    pick_kind,
    rotate_about_z,
)
from models.sim.world import SimObject

PERSON_KINDS = ("person",)


def make_person(rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """A standing person facing +x; ``attributes``: stature (m), girth (factor),
    long_sleeves, has_hair."""
    kind = pick_kind(rng, PERSON_KINDS, kind)
    stature = rng.uniform(1.55, 1.95)
    girth = rng.uniform(0.9, 1.15)
    swing = rng.uniform(-1.0, 1.0) * np.deg2rad(15.0)
    bends = rng.uniform(0.0, np.deg2rad(30.0), size=2)
    abduction = rng.uniform(np.deg2rad(2.0), np.deg2rad(5.0))
    stance = rng.uniform(0.05, 0.07) * stature
    toe_out = rng.uniform(np.deg2rad(5.0), np.deg2rad(15.0))
    long_sleeves = bool(rng.random() < 0.6)
    has_hair = bool(rng.random() < 0.85)
    skin = random_material(rng, "skin")
    shirt = random_material(rng, "clothes")
    trousers = random_material(rng, "clothes")
    shoes = random_material(rng, ("rubber", "leather", "plastic_dark")[int(rng.integers(3))])
    h = stature

    head_radii = np.array([0.057, 0.044, 0.065]) * h
    head = ellipsoid((0.0, 0.0, h - head_radii[2]), head_radii)
    neck = cylinder_between((0, 0, 0.80 * h), (0, 0, 0.89 * h), 0.03 * h, resolution=10)
    skin_meshes = [head, neck]
    hair = None
    if has_hair:
        hair_radii = head_radii * [1.04, 1.08, 0.90]
        hair = ellipsoid((-0.15 * head_radii[0], 0.0, h - hair_radii[2]), hair_radii)

    # The shoulder width (0.259 H) spans the torso and both upper arms; the torso is a
    # frustum from the hips (0.50 H, slightly below the joints) to the shoulders.
    upper_radius, fore_radius = 0.022 * h * girth, 0.018 * h * girth
    torso_half_width = 0.1295 * h * girth - 2 * upper_radius
    corners = np.empty((2, 2, 2, 3))
    for k, (z, half_width, half_depth) in enumerate(
        (
            (0.50 * h, 0.090 * h * girth, 0.055 * h * girth),
            (0.83 * h, torso_half_width, 0.060 * h * girth),
        )
    ):
        for i in range(2):
            for j in range(2):
                corners[i, j, k] = ((2 * i - 1) * half_depth, (2 * j - 1) * half_width, z)
    shirt_meshes = [hexahedron(corners)]

    for side, (sign, bend) in enumerate(zip((1.0, -1.0), bends, strict=True)):
        arm_swing = swing if side == 0 else -swing  # arms swing in opposition
        shoulder = np.array([0.0, sign * (torso_half_width + upper_radius), 0.80 * h])
        elbow = shoulder + 0.188 * h * _limb_direction(arm_swing, sign * abduction)
        wrist = elbow + 0.145 * h * _limb_direction(arm_swing + bend, sign * abduction)
        fingertip = wrist + 0.108 * h * _limb_direction(arm_swing + bend, sign * abduction)
        shirt_meshes.append(cylinder_between(shoulder, elbow, upper_radius, resolution=10))
        forearm = cylinder_between(elbow, wrist, fore_radius, resolution=10)
        (shirt_meshes if long_sleeves else skin_meshes).append(forearm)
        skin_meshes.append(cylinder_between(wrist, fingertip, 0.8 * fore_radius, resolution=8))

    trouser_meshes, shoe_meshes = [], []
    for sign in (1.0, -1.0):
        hip = np.array([0.0, sign * 0.05 * h * girth, 0.53 * h])
        ankle = np.array([0.0, sign * stance, 0.039 * h])
        knee = hip + (ankle - hip) * (0.530 - 0.285) / (0.530 - 0.039)
        trouser_meshes.append(cylinder_between(hip, knee, 0.040 * h * girth, resolution=10))
        trouser_meshes.append(
            cylinder_between(knee, ankle + [0, 0, 0.01 * h], 0.028 * h * girth, resolution=10)
        )
        foot = box(
            (-0.035 * h, ankle[1] - 0.0275 * h, 0.0), (0.117 * h, ankle[1] + 0.0275 * h, 0.045 * h)
        )
        shoe_meshes.append(rotate_about_z(foot, sign * toe_out, (0.0, ankle[1], 0.0)))

    parts = [
        (skin_meshes, skin),
        (shirt_meshes, shirt),
        (trouser_meshes, trousers),
        (shoe_meshes, shoes),
    ]
    if hair is not None:
        parts.append((hair, random_material(rng, "hair")))
    return assemble(
        "person",
        kind,
        parts,
        {
            "stature": stature,
            "girth": girth,
            "long_sleeves": long_sleeves,
            "has_hair": has_hair,
        },
    )


def _limb_direction(swing: float, abduction: float) -> np.ndarray:
    """Unit vector of a hanging limb swung forward (+x) by ``swing`` and out sideways by
    ``abduction`` (rad, positive towards +y)."""
    return np.array(
        [
            np.sin(swing) * np.cos(abduction),
            np.sin(abduction),
            -np.cos(swing) * np.cos(abduction),
        ]
    )
