"""The fusion preset: paper 001's database shape, frames that follow the RGB-D contract."""

import io
import json

import cv2
import numpy as np

from models.sim.rgbd_dataset import (
    DISTANCE_M,
    FUSION_OBJECTS,
    N_FUSION_VIEWS,
    fusion_catalogue,
    fusion_sample,
    fusion_splits,
)


def test_catalogue_is_53_objects_of_7_classes_with_the_first_series_first():
    catalogue = fusion_catalogue()
    assert len(catalogue) == 53 == sum(FUSION_OBJECTS.values())
    assert len({label for label, _ in catalogue}) == 7
    assert {label for label, _ in catalogue[:7]} == {"cabinet", "chair", "sofa"}
    assert len(set(catalogue)) == 53


def test_a_sample_holds_contract_frames_of_one_object_and_view():
    sample = fusion_sample(seed=0, index=2 * N_FUSION_VIEWS + 4, frames_per_view=3)  # obj 2, v4
    assert len(sample.images) == 3
    for name, info in sample.images.items():
        assert info["view"] == 4 and info["object_id"] == 2
        color = cv2.imdecode(np.frombuffer(sample.files[f"{name}.color.png"], np.uint8), -1)
        depth = cv2.imdecode(np.frombuffer(sample.files[f"{name}.depth.png"], np.uint8), -1)
        assert color.shape == (480, 640, 3) and color.dtype == np.uint8
        assert depth.shape == (480, 640) and depth.dtype == np.uint16
        intrinsics = json.loads(sample.files[f"{name}.intrinsics.json"])
        assert intrinsics == {
            "fx": 525.0,
            "fy": 525.0,
            "cx": 319.5,
            "cy": 239.5,
            "width": 640,
            "height": 480,
        }
        pose = json.loads(sample.files[f"{name}.pose.json"])
        assert 0.5 < pose["height_m"] < 0.8 and -25 < pose["pitch_deg"] < 0
        truth = json.loads(sample.files[f"truth/{name}.json"])
        assert DISTANCE_M[0] - 0.3 <= truth["distance_m"] <= DISTANCE_M[1] + 0.5
        masks = np.load(io.BytesIO(sample.files[f"truth/{name}.npz"]), allow_pickle=False)
        rows, cols = np.nonzero(masks["object"])
        shape = json.loads(sample.files[f"{name}.json"])["shapes"][0]
        assert shape["label"] == truth["label"] and shape["description"] == "view=4"
        assert shape["points"] == [[cols.min(), rows.min()], [cols.max() + 1, rows.max() + 1]]
        # The object's pixels carry valid depth close to its distance.
        object_depth = depth[masks["object"] == 1] / 1000.0
        assert np.mean(object_depth > 0) > 0.5
        assert masks["class"].shape == (480, 640) and masks["class"].dtype == np.uint8
        assert 0 < truth["visible_fraction"] <= 1 and 0 <= truth["truncation"] <= 1
        assert abs(np.linalg.norm(truth["box3d_camera"]["front"]) - 1) < 1e-3


def test_fusion_samples_are_deterministic():
    first, second = fusion_sample(3, 7, 1), fusion_sample(3, 7, 1)
    assert first.files.keys() == second.files.keys()
    assert all(first.files[k] == second.files[k] for k in first.files)


def test_the_same_object_in_every_view():
    extents = [
        json.loads(
            fusion_sample(0, 5 * N_FUSION_VIEWS + v, 1).files[
                f"truth/obj05_{fusion_catalogue()[5][0]}_v{v}_f000.json"
            ]
        )["box3d_camera"]["extent"]
        for v in (0, 3)
    ]
    assert extents[0] == extents[1]


def test_protocol_splits():
    images = {
        f"o_v{v}_f{f}": {"view": v, "frame": f, "labels": ["chair"]}
        for v in range(6)
        for f in range(4)
    }
    splits = fusion_splits(images)
    assert all(images[n]["view"] in (0, 1) and images[n]["frame"] % 2 == 0 for n in splits["train"])
    assert len(splits["train"]) == len(splits["test"]) == 4
    assert {images[n]["view"] for n in splits["generalization_test"]} == {2, 5}
