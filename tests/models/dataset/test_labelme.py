import json

import pytest

from models.dataset.labelme import AnnotationError, parse_annotation, read_annotation
from models.sim.ground_truth import labelme_document


def test_round_trip_with_the_simulator_writer(tmp_path):
    shapes = [
        {"label": "chair", "box": [3, 4, 50, 60], "view": 7},
        {"label": "desk", "box": [0, 0, 10, 10]},
    ]
    path = tmp_path / "scan.json"
    path.write_text(json.dumps(labelme_document(shapes, 361, 400, "scan.png")))
    annotation = read_annotation(path)
    assert (annotation.image_height, annotation.image_width) == (361, 400)
    chair, desk = annotation.objects
    assert chair.box == (3, 4, 50, 60) and chair.view == 7 and chair.label == "chair"
    assert desk.view is None


def test_polygon_gives_its_bounding_box_and_points_may_be_reversed():
    doc = {
        "imageHeight": 10,
        "imageWidth": 10,
        "shapes": [
            {
                "label": "sofa",
                "points": [[5, 1], [2, 8], [9, 4]],
                "shape_type": "polygon",
                "description": "view=2",
            },
            {"label": "sofa", "points": [[9, 9], [1, 1]], "shape_type": "rectangle"},
        ],
    }
    first, second = parse_annotation(doc).objects
    assert first.box == (2, 1, 9, 8) and first.view == 2
    assert second.box == (1, 1, 9, 9)


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"shapes": []}, "imageHeight"),
        (
            {"imageHeight": 5, "imageWidth": 5, "shapes": [{"points": [[0, 0], [1, 1]]}]},
            "string label",
        ),
        (
            {
                "imageHeight": 5,
                "imageWidth": 5,
                "shapes": [{"label": "x", "points": [[0, 0], [1, 1]], "shape_type": "circle"}],
            },
            "circle",
        ),
        (
            {
                "imageHeight": 5,
                "imageWidth": 5,
                "shapes": [{"label": "x", "points": [[1, 1], [1, 3]], "shape_type": "rectangle"}],
            },
            "no area",
        ),
    ],
)
def test_bad_documents_say_where(doc, message):
    with pytest.raises(AnnotationError, match=message):
        parse_annotation(doc, "a.json")


def _with_flags(*flags):
    shape = {"label": "chair", "points": [[0, 0], [4, 4]], "shape_type": "rectangle"}
    shapes = [shape if f is ... else {**shape, "flags": f} for f in flags]
    return {"imageHeight": 5, "imageWidth": 5, "shapes": shapes}


def test_a_shape_flagged_difficult_is_difficult():
    document = _with_flags({"difficult": True}, {"difficult": False}, {}, None, ..., {"x": True})
    flags = [obj.difficult for obj in parse_annotation(document).objects]
    assert flags == [True, False, False, False, False, False]


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["difficult"], r"shapes\[0\]: flags must be an object"),
        ({"difficult": "yes"}, r"shapes\[0\]: flags.difficult must be true or false"),
        ({"difficult": 1}, "flags.difficult must be true or false"),
    ],
)
def test_bad_flags_say_where(flags, message):
    with pytest.raises(AnnotationError, match=message):
        parse_annotation(_with_flags(flags), "a.json")
