"""Surface materials of the simulated world and their near-infrared reflectance.

Both sensors work in the near infrared (the SICK laser at 905 nm, the Kinect's pattern
projector at 830 nm), where a material's albedo can differ a lot from its visible colour:
dyed fabrics and plastics that look black may still return a good share of the light,
vegetation is bright ("red edge"), glass screens and carbon-black plastics are nearly
black. ``reflectance`` below is that NIR albedo, ``color`` the visible linear-RGB albedo
the RGB-D camera renders.

Where the numbers come from: they are typical, rounded values for each material class,
chosen to be consistent with published spectral libraries (ECOSTRESS / ASTER, USGS
splib07) near 850-905 nm and with the 10 % "black" and 90 % "white" targets that laser
scanner data sheets use for their range specifications. They are typical values for
the class, not measurements of particular items; :func:`random_material` spreads them
over a range per family so that two chairs of the same kind do not look identical.

=================  ===========  =========  ===========================================
family             reflectance  specular   typical items
=================  ===========  =========  ===========================================
plastic_dark       0.05-0.10    0.1-0.3    monitor housings, chair bases, casters
plastic_light      0.40-0.65    0.1-0.3    light monitor housings, bins
fabric             0.20-0.45    0.0-0.05   upholstery in mid and light colours
fabric_dark        0.10-0.20    0.0-0.05   black / navy upholstery, office chair mesh
leather            0.10-0.35    0.2-0.4    sofas, armchairs
wood               0.30-0.50    0.1-0.3    varnished solid wood and veneer
laminate           0.35-0.70    0.1-0.3    desk tops, shelves (white to beech decor)
paint              0.70-0.85    0.0-0.1    white / light grey painted steel, doors
paint_colored      0.25-0.60    0.0-0.1    coloured powder coat (filing cabinets)
metal              0.55-0.65    0.6-0.8    chrome and brushed steel
screen             0.03-0.07    0.85-0.95  glass or anti-glare display faces
cardboard          0.45-0.60    0.0        corrugated boxes
paper              0.25-0.75    0.0-0.1    book covers
foliage            0.40-0.55    0.0-0.1    leaves (high NIR albedo)
ceramic            0.30-0.50    0.1-0.3    terracotta and glazed pots
soil               0.08-0.15    0.0        potting soil
skin               0.35-0.60    0.05-0.15  human skin (light to dark)
hair               0.10-0.45    0.05-0.2   black and brown (dark) to blond and grey hair
clothes            0.15-0.60    0.0-0.05   shirts, jackets, trousers
rubber             0.02-0.05    0.0-0.1    shoe soles, caster tyres
carpet             0.15-0.25    0.0        grey carpet tiles
=================  ===========  =========  ===========================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.sim.world import Material

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class MaterialFamily:
    """The range a family's materials are drawn from.

    ``reflectance``, ``specular``, ``texture_scale_m``: (low, high) uniform ranges
    (``texture_scale_m`` in metres). ``colors``: base linear-RGB albedos, one is picked
    and then scaled per channel by a factor in [1 - color_jitter, 1 + color_jitter].
    ``textures``: one is picked per material.
    """

    reflectance: tuple[float, float]
    colors: tuple[RGB, ...]
    textures: tuple[str, ...] = ("plain",)
    texture_scale_m: tuple[float, float] = (0.05, 0.05)
    specular: tuple[float, float] = (0.0, 0.0)
    color_jitter: float = 0.15


FAMILIES: dict[str, MaterialFamily] = {
    "plastic_dark": MaterialFamily(
        (0.05, 0.10),
        ((0.02, 0.02, 0.02), (0.04, 0.04, 0.045), (0.06, 0.06, 0.06)),
        specular=(0.1, 0.3),
    ),
    "plastic_light": MaterialFamily(
        (0.40, 0.65),
        ((0.55, 0.55, 0.52), (0.70, 0.70, 0.68), (0.45, 0.47, 0.50)),
        specular=(0.1, 0.3),
    ),
    "fabric": MaterialFamily(
        (0.20, 0.45),
        (
            (0.30, 0.08, 0.06),
            (0.10, 0.16, 0.35),
            (0.25, 0.25, 0.25),
            (0.12, 0.25, 0.10),
            (0.45, 0.38, 0.28),
            (0.40, 0.30, 0.10),
        ),
        textures=("fabric",),
        texture_scale_m=(0.005, 0.02),
        specular=(0.0, 0.05),
    ),
    "fabric_dark": MaterialFamily(
        (0.10, 0.20),
        ((0.03, 0.03, 0.03), (0.03, 0.04, 0.09), (0.06, 0.06, 0.06)),
        textures=("fabric",),
        texture_scale_m=(0.003, 0.01),
        specular=(0.0, 0.05),
    ),
    "leather": MaterialFamily(
        (0.10, 0.35),
        ((0.03, 0.02, 0.02), (0.20, 0.08, 0.03), (0.35, 0.20, 0.10), (0.55, 0.50, 0.45)),
        textures=("grain",),
        texture_scale_m=(0.002, 0.006),
        specular=(0.2, 0.4),
    ),
    "wood": MaterialFamily(
        (0.30, 0.50),
        ((0.40, 0.25, 0.12), (0.55, 0.38, 0.20), (0.20, 0.10, 0.05), (0.60, 0.48, 0.32)),
        textures=("wood",),
        texture_scale_m=(0.01, 0.04),
        specular=(0.1, 0.3),
    ),
    "laminate": MaterialFamily(
        (0.35, 0.70),
        ((0.75, 0.75, 0.72), (0.60, 0.45, 0.28), (0.45, 0.45, 0.45), (0.70, 0.60, 0.45)),
        textures=("plain", "wood"),
        texture_scale_m=(0.01, 0.04),
        specular=(0.1, 0.3),
    ),
    "paint": MaterialFamily(
        (0.70, 0.85),
        ((0.80, 0.80, 0.78), (0.70, 0.70, 0.70), (0.78, 0.76, 0.70)),
        specular=(0.0, 0.1),
        color_jitter=0.05,
    ),
    "paint_colored": MaterialFamily(
        (0.25, 0.60),
        ((0.40, 0.42, 0.45), (0.10, 0.20, 0.40), (0.50, 0.10, 0.08), (0.25, 0.30, 0.20)),
        specular=(0.0, 0.1),
        color_jitter=0.1,
    ),
    "metal": MaterialFamily(
        (0.55, 0.65),
        ((0.60, 0.60, 0.62), (0.50, 0.50, 0.50)),
        specular=(0.6, 0.8),
        color_jitter=0.05,
    ),
    "screen": MaterialFamily(
        (0.03, 0.07),
        ((0.010, 0.010, 0.015), (0.02, 0.02, 0.025)),
        textures=("screen",),
        texture_scale_m=(0.002, 0.002),
        specular=(0.85, 0.95),
        color_jitter=0.1,
    ),
    "cardboard": MaterialFamily(
        (0.45, 0.60),
        ((0.45, 0.30, 0.15), (0.55, 0.40, 0.22)),
        textures=("grain",),
        texture_scale_m=(0.005, 0.01),
        color_jitter=0.08,
    ),
    "paper": MaterialFamily(
        (0.25, 0.75),
        (
            (0.70, 0.10, 0.08),
            (0.08, 0.15, 0.45),
            (0.80, 0.78, 0.70),
            (0.10, 0.35, 0.15),
            (0.85, 0.60, 0.10),
            (0.05, 0.05, 0.05),
            (0.45, 0.25, 0.45),
        ),
        specular=(0.0, 0.1),
        color_jitter=0.2,
    ),
    "foliage": MaterialFamily(
        (0.40, 0.55),
        ((0.05, 0.20, 0.04), (0.10, 0.28, 0.06), (0.03, 0.12, 0.03)),
        textures=("fabric",),
        texture_scale_m=(0.02, 0.06),
        specular=(0.0, 0.1),
    ),
    "ceramic": MaterialFamily(
        (0.30, 0.50),
        ((0.50, 0.22, 0.10), (0.75, 0.75, 0.72), (0.10, 0.10, 0.10)),
        specular=(0.1, 0.3),
    ),
    "soil": MaterialFamily(
        (0.08, 0.15),
        ((0.08, 0.05, 0.03),),
        textures=("grain",),
        texture_scale_m=(0.003, 0.008),
    ),
    "skin": MaterialFamily(
        (0.35, 0.60),
        ((0.65, 0.45, 0.35), (0.45, 0.28, 0.18), (0.20, 0.12, 0.08)),
        specular=(0.05, 0.15),
        color_jitter=0.05,
    ),
    "hair": MaterialFamily(
        (0.10, 0.45),
        ((0.02, 0.015, 0.01), (0.10, 0.05, 0.02), (0.45, 0.35, 0.18), (0.40, 0.40, 0.40)),
        textures=("fabric",),
        texture_scale_m=(0.001, 0.003),
        specular=(0.05, 0.2),
    ),
    "clothes": MaterialFamily(
        (0.15, 0.60),
        (
            (0.05, 0.05, 0.06),
            (0.10, 0.15, 0.35),
            (0.70, 0.70, 0.68),
            (0.35, 0.10, 0.08),
            (0.30, 0.30, 0.28),
            (0.20, 0.25, 0.15),
        ),
        textures=("fabric", "checker"),
        texture_scale_m=(0.005, 0.03),
        specular=(0.0, 0.05),
    ),
    "rubber": MaterialFamily(
        (0.02, 0.05),
        ((0.02, 0.02, 0.02),),
        specular=(0.0, 0.1),
        color_jitter=0.05,
    ),
    "carpet": MaterialFamily(
        (0.15, 0.25),
        ((0.15, 0.15, 0.15), (0.10, 0.11, 0.13)),
        textures=("fabric",),
        texture_scale_m=(0.003, 0.01),
    ),
}

#: Typical single materials, for code that needs one fixed surface.
BLACK_PLASTIC = Material("black_plastic", 0.07, (0.02, 0.02, 0.02), specular=0.2)
DARK_FABRIC = Material("dark_fabric", 0.15, (0.04, 0.04, 0.05), "fabric", 0.008)
WOOD = Material("wood", 0.40, (0.40, 0.25, 0.12), "wood", 0.02, specular=0.2)
LAMINATE = Material("laminate", 0.55, (0.70, 0.68, 0.62), specular=0.2)
WHITE_PAINT = Material("white_paint", 0.80, (0.80, 0.80, 0.78), specular=0.05)
GREY_CARPET = Material("grey_carpet", 0.20, (0.15, 0.15, 0.15), "fabric", 0.005)
CHROME = Material("chrome", 0.60, (0.60, 0.60, 0.62), specular=0.7)
GLASS_SCREEN = Material("glass_screen", 0.05, (0.01, 0.01, 0.015), "screen", 0.002, 0.9)
CARDBOARD = Material("cardboard", 0.52, (0.50, 0.35, 0.18), "grain", 0.008)
FOLIAGE = Material("foliage", 0.48, (0.07, 0.22, 0.05), "fabric", 0.04, 0.05)
SKIN = Material("skin", 0.50, (0.60, 0.42, 0.32), specular=0.1)
CLOTHES = Material("clothes", 0.35, (0.15, 0.18, 0.30), "fabric", 0.01)
RUBBER = Material("rubber", 0.03, (0.02, 0.02, 0.02))

MATERIALS: dict[str, Material] = {
    material.name: material
    for material in (
        BLACK_PLASTIC,
        DARK_FABRIC,
        WOOD,
        LAMINATE,
        WHITE_PAINT,
        GREY_CARPET,
        CHROME,
        GLASS_SCREEN,
        CARDBOARD,
        FOLIAGE,
        SKIN,
        CLOTHES,
        RUBBER,
    )
}


def random_material(rng: np.random.Generator, family: str) -> Material:
    """A material drawn from ``family`` (a key of :data:`FAMILIES`).

    Reflectance, specularity and texture period are uniform in the family's ranges; the
    colour is one of the family's base colours scaled per channel. The material's name is
    the family name, so ground truth can group surfaces by family.
    """
    try:
        spec = FAMILIES[family]
    except KeyError:
        raise ValueError(
            f"unknown material family {family!r}; known: {', '.join(sorted(FAMILIES))}"
        ) from None
    reflectance = rng.uniform(*spec.reflectance)
    base = np.asarray(spec.colors[rng.integers(len(spec.colors))])
    factor = rng.uniform(1.0 - spec.color_jitter, 1.0 + spec.color_jitter, size=3)
    color = np.clip(base * factor, 0.0, 1.0)
    texture = spec.textures[rng.integers(len(spec.textures))]
    return Material(
        name=family,
        reflectance=float(reflectance),
        color=(float(color[0]), float(color[1]), float(color[2])),
        texture=texture,
        texture_scale_m=float(rng.uniform(*spec.texture_scale_m)),
        specular=float(rng.uniform(*spec.specular)),
    )
