"""Room composition follows the rules of real rooms."""

import numpy as np
import pytest

from models.sim.scenes import (
    CLEARANCE_M,
    ROBOT_RADIUS_M,
    compose_room,
    free_floor_point,
    parts_collide,
    rectangles_overlap,
)
from models.sim.world import STRUCTURE_LABELS

ROOMS = [compose_room(np.random.default_rng(seed)) for seed in range(40)]


def standing(scene):
    return [
        (i, o)
        for i, o in enumerate(scene.objects)
        if o.label not in STRUCTURE_LABELS and o.position[2] == 0
    ]


def test_separating_axis_test_against_hand_cases():
    square = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], float)
    assert rectangles_overlap(square, square + [1.5, 0])
    assert not rectangles_overlap(square, square + [2.5, 0])
    assert rectangles_overlap(square, square + [2.5, 0], margin=0.6)
    diamond = square @ np.array([[np.cos(0.785), np.sin(0.785)], [-np.sin(0.785), np.cos(0.785)]])
    assert not rectangles_overlap(square, diamond + [2.5, 2.5])  # corners apart
    assert rectangles_overlap(square, diamond + [2.3, 0])


@pytest.mark.parametrize("scene", ROOMS[:20])
def test_nothing_interpenetrates_but_chairs_under_their_desks(scene):
    objects = standing(scene)
    for a, (_, first) in enumerate(objects):
        for _, second in objects[a + 1 :]:
            if {first.label, second.label} == {"chair", "desk"}:
                continue  # a chair may be pushed under a desk top
            assert not rectangles_overlap(first.footprint(), second.footprint(), CLEARANCE_M / 2), (
                first.label,
                second.label,
            )


@pytest.mark.parametrize("scene", ROOMS)
def test_everything_is_inside_the_room(scene):
    x0, y0, x1, y1 = scene.bounds
    for _, obj in standing(scene):
        corners = obj.footprint()
        assert corners[:, 0].min() >= x0 - 1e-9 and corners[:, 0].max() <= x1 + 1e-9
        assert corners[:, 1].min() >= y0 - 1e-9 and corners[:, 1].max() <= y1 + 1e-9


def test_monitors_on_a_desk_stay_apart_and_inside_the_room():
    for scene in ROOMS:
        monitors = [o for o in scene.objects if o.label == "monitor"]
        x0, y0, x1, y1 = scene.bounds
        for a, first in enumerate(monitors):
            corners = first.footprint()
            assert corners[:, 0].min() >= x0 - 1e-9 and corners[:, 0].max() <= x1 + 1e-9
            assert corners[:, 1].min() >= y0 - 1e-9 and corners[:, 1].max() <= y1 + 1e-9
            for second in monitors[a + 1 :]:
                assert not parts_collide(first, second)


def test_pushed_chairs_do_not_enter_their_desks_parts():
    for scene in ROOMS:
        desks = [o for o in scene.objects if o.label == "desk"]
        for chair in (o for o in scene.objects if o.label == "chair"):
            for desk in desks:
                assert not parts_collide(chair, desk)


def test_parts_collide_in_3d_not_in_plan():
    from models.sim.objects import make_object

    rng = np.random.default_rng(4)
    desk = make_object("desk", rng, kind="four_legged")
    box = make_object("box", rng)
    box.position = (0.0, 0.0, 0.0)  # under the top, between the legs
    if box.extent[2] < desk.extent[2] - 0.1:
        assert rectangles_overlap(box.footprint(), desk.footprint())
        assert not parts_collide(box, desk)
    box.position = (0.0, 0.0, desk.extent[2] - 0.02)  # sunk into the top
    assert parts_collide(box, desk)


def test_monitors_stand_on_desks():
    monitors = 0
    for scene in ROOMS:
        desks = [o for o in scene.objects if o.label == "desk"]
        for monitor in (o for o in scene.objects if o.label == "monitor"):
            monitors += 1
            under = [d for d in desks if abs(d.extent[2] - monitor.position[2]) < 1e-9]
            assert under, "a monitor floats"
            square = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
            dot = np.array(monitor.position[:2]) + 1e-3 * square
            assert any(rectangles_overlap(d.footprint(), dot) for d in under)
    assert monitors > 20


def test_chairs_pushed_under_desks_face_them():
    pushed = 0
    for scene in ROOMS:
        desks = [o for o in scene.objects if o.label == "desk"]
        for chair in (o for o in scene.objects if o.label == "chair"):
            for desk in desks:
                if rectangles_overlap(chair.footprint(), desk.footprint()):
                    pushed += 1
                    to_desk = np.subtract(desk.position[:2], chair.position[:2])
                    facing = np.array([np.cos(chair.yaw), np.sin(chair.yaw)])
                    assert facing @ to_desk > 0  # the seat's front points at the desk
                    assert chair.attributes["seat_height"] < desk.extent[2]
    assert pushed > 10


def test_both_room_kinds_and_the_robot_has_room():
    assert {scene.kind for scene in ROOMS} == {"office", "household"}
    rng = np.random.default_rng(0)
    for scene in ROOMS[:10]:
        point = free_floor_point(scene, rng)
        square = point + ROBOT_RADIUS_M * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
        assert not any(rectangles_overlap(square, o.footprint()) for _, o in standing(scene))


def test_many_seeds_compose_without_error():
    for seed in range(100, 160):
        scene = compose_room(np.random.default_rng(seed))
        assert any(o.label == "wall" for o in scene.objects)
