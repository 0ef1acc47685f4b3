"""Procedural objects: dimensions, frame convention, determinism, mesh quality, the
meaning of +x (checked by ray casting), intra-class variety; and the material library."""

from __future__ import annotations

import numpy as np
import pytest

from models.sim.materials import FAMILIES, MATERIALS, random_material
from models.sim.objects import OBJECT_KINDS, make_chair, make_object
from models.sim.raycast import RayCaster
from models.sim.world import DISTRACTOR_LABELS, TARGET_LABELS, Scene, SimObject

SEEDS = range(20)
KINDS = [(label, kind) for label, kinds in OBJECT_KINDS.items() for kind in kinds]
TEXTURES = {"plain", "wood", "fabric", "grain", "checker", "screen"}

#: (x, y, z) extent ranges, metres, from the documented ranges of each kind plus what
#: their construction adds (tilted backrests, handles, casters, turned boxes).
EXTENT_RANGES = {
    ("chair", "four_legged"): ((0.40, 0.58), (0.40, 0.48), (0.80, 0.96)),
    ("chair", "swivel"): ((0.50, 0.76), (0.50, 0.72), (0.89, 1.215)),
    ("chair", "armchair"): ((0.70, 0.90), (0.70, 0.95), (0.75, 1.00)),
    ("monitor", "flat"): ((0.12, 0.32), (0.39, 0.76), (0.29, 0.65)),
    ("monitor", "crt"): ((0.35, 0.455), (0.35, 0.48), (0.31, 0.45)),
    ("desk", "four_legged"): ((0.60, 0.90), (1.00, 1.80), (0.72, 0.76)),
    ("desk", "pedestal"): ((0.60, 0.90), (1.20, 1.80), (0.72, 0.76)),
    ("sofa", "two_seat"): ((0.80, 0.95), (1.40, 1.70), (0.75, 0.90)),
    ("sofa", "three_seat"): ((0.80, 0.95), (1.90, 2.30), (0.75, 0.90)),
    ("cabinet", "filing"): ((0.60, 0.72), (0.38, 0.50), (0.61, 1.40)),
    ("cabinet", "storage"): ((0.40, 0.60), (0.80, 1.20), (0.75, 2.00)),
    ("shelf", "shelf"): ((0.25, 0.40), (0.60, 1.20), (0.80, 2.00)),
    ("box", "box"): ((0.20, 1.00), (0.15, 1.00), (0.15, 1.201)),
    ("bin", "bin"): ((0.19, 0.43), (0.19, 0.43), (0.28, 0.50)),
    ("plant", "plant"): ((0.20, 1.00), (0.20, 1.00), (0.50, 1.80)),
    ("door", "door"): ((0.16, 0.20), (0.80, 0.90), (2.00, 2.10)),
    ("radiator", "on_legs"): ((0.10, 0.26), (0.34, 1.60), (0.38, 1.05)),
    ("radiator", "wall_mounted"): ((0.037, 0.165), (0.40, 2.00), (0.40, 1.10)),
    ("person", "person"): ((0.20, 0.70), (0.35, 0.78), (1.55, 1.95)),
}
SEAT_HEIGHTS = {"four_legged": (0.43, 0.48), "swivel": (0.42, 0.55), "armchair": (0.38, 0.45)}
EPS = 1e-9


def build(label: str, kind: str, seed: int) -> SimObject:
    return make_object(label, np.random.default_rng(seed), kind)


def vertices_of(obj: SimObject) -> np.ndarray:
    return np.vstack([np.asarray(part.mesh.vertices) for part in obj.parts])


def horizontal_depths(obj: SimObject, z: float, y: float = 0.0):
    """How far past the object's box face a ray at height ``z`` travels before it hits,
    shot along -x from in front (+x) and along +x from behind; inf for a miss. Also the
    caster and the hits, front ray first."""
    caster = RayCaster(Scene([obj], bounds=(-5.0, -5.0, 5.0, 5.0), height=3.0))
    start = obj.extent[0] / 2 + 1.0
    origins = np.array([[start, y, z], [-start, y, z]])
    directions = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    hits = caster.cast(origins, directions)
    return hits.distance - 1.0, caster, hits


def test_every_label_has_a_generator():
    assert set(OBJECT_KINDS) == set(TARGET_LABELS) | set(DISTRACTOR_LABELS)
    assert set(EXTENT_RANGES) == set(KINDS)


@pytest.mark.parametrize(("label", "kind"), KINDS)
def test_extent_is_in_the_documented_range(label, kind):
    for seed in SEEDS:
        obj = build(label, kind, seed)
        assert (obj.label, obj.kind) == (label, kind)
        for axis, (low, high) in enumerate(EXTENT_RANGES[label, kind]):
            assert low - EPS <= obj.extent[axis] <= high + EPS, (seed, axis, obj.extent)


@pytest.mark.parametrize(("label", "kind"), KINDS)
def test_origin_is_the_footprint_centre_on_the_floor(label, kind):
    for seed in SEEDS:
        obj = build(label, kind, seed)
        points = vertices_of(obj)
        lo, hi = points.min(axis=0), points.max(axis=0)
        np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-9)
        assert lo[2] == 0.0
        np.testing.assert_allclose(obj.extent, hi - lo, atol=1e-12)
        assert obj.position == (0.0, 0.0, 0.0) and obj.yaw == 0.0


@pytest.mark.parametrize(("label", "kind"), KINDS)
def test_same_seed_gives_identical_meshes(label, kind):
    for seed in (0, 7):
        first, second = build(label, kind, seed), build(label, kind, seed)
        assert len(first.parts) == len(second.parts)
        for a, b in zip(first.parts, second.parts, strict=True):
            assert np.asarray(a.mesh.vertices).tobytes() == np.asarray(b.mesh.vertices).tobytes()
            assert np.array_equal(np.asarray(a.mesh.triangles), np.asarray(b.mesh.triangles))
            assert a.material == b.material
        assert first.attributes == second.attributes
    other = build(label, kind, 8)
    assert vertices_of(other).tobytes() != vertices_of(build(label, kind, 7)).tobytes()


@pytest.mark.parametrize(("label", "kind"), KINDS)
def test_parts_are_closed_meshes_with_valid_materials(label, kind):
    for seed in SEEDS:
        obj = build(label, kind, seed)
        n_triangles = 0
        for part in obj.parts:
            mesh, material = part.mesh, part.material
            vertices, triangles = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
            assert len(triangles) > 0
            n_triangles += len(triangles)
            corners = vertices[triangles]
            areas = (
                np.linalg.norm(
                    np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
                )
                / 2
            )
            assert areas.min() > 1e-8, (seed, areas.min())  # no degenerate triangles
            assert mesh.is_edge_manifold(allow_boundary_edges=False)  # closed surfaces
            assert mesh.has_triangle_normals() and mesh.has_vertex_normals()
            assert 0.0 <= material.reflectance <= 1.0
            assert 0.0 <= material.specular <= 1.0
            assert all(0.0 <= c <= 1.0 for c in material.color)
            assert material.texture in TEXTURES
        assert 12 <= n_triangles < 5000, (seed, n_triangles)


@pytest.mark.parametrize("kind", OBJECT_KINDS["chair"])
def test_chair_seat_opens_to_plus_x(kind):
    for seed in SEEDS:
        chair = build("chair", kind, seed)
        seat_height = chair.attributes["seat_height"]
        assert SEAT_HEIGHTS[kind][0] <= seat_height <= SEAT_HEIGHTS[kind][1]
        (front, back), _, _ = horizontal_depths(chair, seat_height + 0.1)
        # From +x the ray passes over the seat and meets the backrest; from -x it meets the
        # backrest at once.
        assert np.isfinite(front) and np.isfinite(back), seed
        assert front > back + 0.15, (seed, front, back)


def test_chair_seat_is_at_its_seat_height():
    for kind in OBJECT_KINDS["chair"]:
        for seed in SEEDS:
            chair = build("chair", kind, seed)
            caster = RayCaster(Scene([chair], bounds=(-5, -5, 5, 5), height=3.0))
            xs = np.linspace(-chair.extent[0] / 2, chair.extent[0] / 2, 41)
            origins = np.stack([xs, np.zeros_like(xs), np.full_like(xs, 3.0)], axis=1)
            hits = caster.cast(origins, np.tile([0.0, 0.0, -1.0], (len(xs), 1)))
            heights = 3.0 - hits.distance[hits.hit]
            assert np.min(np.abs(heights - chair.attributes["seat_height"])) < 1e-5, seed


@pytest.mark.parametrize("kind", OBJECT_KINDS["sofa"])
def test_sofa_back_is_at_minus_x(kind):
    for seed in SEEDS:
        sofa = build("sofa", kind, seed)
        assert 0.40 <= sofa.attributes["seat_height"] <= 0.45
        assert sofa.attributes["n_seats"] == (2 if kind == "two_seat" else 3)
        (front, back), _, _ = horizontal_depths(sofa, sofa.attributes["seat_height"] + 0.1)
        assert np.isfinite(front) and front > back + 0.3, (seed, front, back)


@pytest.mark.parametrize("kind", OBJECT_KINDS["monitor"])
def test_monitor_screen_faces_plus_x(kind):
    for seed in SEEDS:
        monitor = build("monitor", kind, seed)
        _, caster, hits = horizontal_depths(monitor, monitor.attributes["screen_center_height"])
        assert hits.hit.all(), seed
        front, back = (caster.materials[index] for index in hits.material)
        assert front.texture == "screen" and front.reflectance < 0.1, seed
        assert back.texture != "screen", seed


@pytest.mark.parametrize(("kind", "diagonals"), [("flat", (19, 32)), ("crt", (15, 19))])
def test_monitor_sizes(kind, diagonals):
    for seed in SEEDS:
        attributes = build("monitor", kind, seed).attributes
        assert diagonals[0] <= attributes["diagonal_in"] <= diagonals[1]
        aspect = attributes["screen_width"] / attributes["screen_height"]
        assert attributes["aspect"] in ({"16:9", "16:10", "4:3"} if kind == "flat" else {"4:3"})
        numerator, denominator = map(int, attributes["aspect"].split(":"))
        assert aspect == pytest.approx(numerator / denominator)
        diagonal = np.hypot(attributes["screen_width"], attributes["screen_height"]) / 0.0254
        assert diagonal == pytest.approx(attributes["diagonal_in"])


@pytest.mark.parametrize("kind", OBJECT_KINDS["desk"])
def test_desk_knee_space_opens_to_plus_x(kind):
    panels = 0
    for seed in SEEDS:
        desk = build("desk", kind, seed)
        assert desk.extent[2] == pytest.approx(desk.attributes["top_height"])
        (front, back), _, _ = horizontal_depths(desk, 0.4)
        if desk.attributes["has_modesty_panel"]:
            panels += 1
            assert np.isfinite(front) and front > back + 0.25, (seed, front, back)
        else:  # an open frame: the ray passes between the legs
            assert np.isinf(front) and np.isinf(back), seed
        for side in desk.attributes["pedestals"]:  # drawer fronts face the user
            y = (1 if side == "+y" else -1) * (desk.extent[1] / 2 - 0.2)
            (front, _), _, _ = horizontal_depths(desk, 0.4, y)
            assert front < 0.1, (seed, side, front)
    assert (panels == len(SEEDS)) if kind == "pedestal" else (0 < panels < len(SEEDS))


def test_person_faces_plus_x():
    for seed in SEEDS:
        person = build("person", "person", seed)
        assert person.extent[2] == pytest.approx(person.attributes["stature"])
        head_centre = 0.935 * person.attributes["stature"]
        _, caster, hits = horizontal_depths(person, head_centre)
        face, back_of_head = (caster.materials[index] for index in hits.material)
        assert face.name == "skin", seed
        if person.attributes["has_hair"]:
            assert back_of_head.name != "skin", seed


def test_swivel_chairs_vary():
    chairs = [make_chair(np.random.default_rng(seed), "swivel") for seed in range(50)]
    assert np.std([chair.attributes["seat_height"] for chair in chairs]) > 0.01
    assert np.std([chair.attributes["back_height"] for chair in chairs]) > 0.01
    assert len({chair.attributes["has_arms"] for chair in chairs}) == 2


@pytest.mark.parametrize(("label", "kind"), KINDS)
def test_every_kind_varies_in_size_and_material(label, kind):
    objects = [build(label, kind, seed) for seed in SEEDS]
    extents = np.array([obj.extent for obj in objects])
    assert (extents.std(axis=0) > 0.005).all(), extents.std(axis=0)
    assert len({obj.parts[0].material for obj in objects}) > len(SEEDS) // 2


def test_kind_is_drawn_when_not_given():
    for label, kinds in OBJECT_KINDS.items():
        drawn = {make_object(label, np.random.default_rng(seed)).kind for seed in range(30)}
        assert drawn == set(kinds), label


def test_unknown_label_or_kind_is_refused():
    with pytest.raises(ValueError, match="no generator for label 'table'"):
        make_object("table", np.random.default_rng(0))
    with pytest.raises(ValueError, match="unknown kind 'stool'"):
        make_object("chair", np.random.default_rng(0), "stool")


def test_random_materials_stay_in_their_family():
    rng = np.random.default_rng(3)
    for family, spec in FAMILIES.items():
        draws = [random_material(rng, family) for _ in range(20)]
        for material in draws:
            assert material.name == family
            assert spec.reflectance[0] <= material.reflectance <= spec.reflectance[1]
            assert spec.specular[0] <= material.specular <= spec.specular[1]
            assert material.texture in spec.textures and material.texture in TEXTURES
            assert all(0.0 <= c <= 1.0 for c in material.color)
        assert len(set(draws)) == len(draws)  # two chairs of one family differ
    with pytest.raises(ValueError, match="unknown material family 'velvet'"):
        random_material(rng, "velvet")


def test_library_materials_are_plausible():
    for material in MATERIALS.values():
        assert 0.0 <= material.reflectance <= 1.0 and material.texture in TEXTURES
    assert MATERIALS["black_plastic"].reflectance < MATERIALS["wood"].reflectance
    assert MATERIALS["wood"].reflectance < MATERIALS["white_paint"].reflectance
    screen = MATERIALS["glass_screen"]
    assert screen.reflectance <= 0.07 and screen.specular >= 0.85
