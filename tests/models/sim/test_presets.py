"""Presets: deterministic bytes, class counts of paper 000's tables, views, truth."""

import json
import os

import numpy as np
import pytest

from models.dataset.labelme import read_annotation
from models.sim.laser_dataset import N_VIEWS, is_difficult
from models.sim.presets import TABLE_III_IMAGES, TABLE_IV_IMAGES, generate, multiview_sample

REDUCED = os.environ.get("SCANDET_CI_REDUCED") == "1"


def files_of(folder):
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def test_same_seed_same_bytes_whatever_the_workers(tmp_path):
    generate("dut3d", tmp_path / "a", seed=5, n_scenes=3, workers=1)
    generate("dut3d", tmp_path / "b", seed=5, n_scenes=3, workers=2)
    a, b = files_of(tmp_path / "a"), files_of(tmp_path / "b")
    assert a.keys() == b.keys() and all(a[k] == b[k] for k in a)
    generate("dut3d", tmp_path / "c", seed=6, n_scenes=1, workers=1)
    assert files_of(tmp_path / "c")["scan0000.npz"] != a["scan0000.npz"]


def test_annotations_match_the_truth_masks(tmp_path):
    generate("dut3d", tmp_path, seed=11, n_scenes=2, workers=1)
    for name in ("scan0000", "scan0001"):
        annotation = read_annotation(tmp_path / f"{name}.json")
        truth = json.loads((tmp_path / "truth" / f"{name}.json").read_text())
        masks = np.load(tmp_path / "truth" / f"{name}.npz", allow_pickle=False)
        assert masks["instance"].shape == (annotation.image_height, annotation.image_width)
        assert len(truth["objects"]) == len(annotation.objects)
        for obj, shape in zip(truth["objects"], annotation.objects, strict=True):
            rows, cols = np.nonzero(masks["instance"] == obj["instance"])
            assert list(shape.box) == [cols.min(), rows.min(), cols.max() + 1, rows.max() + 1]
            assert shape.label == obj["label"] and shape.view == obj["view"]
            assert 0 < obj["visible_fraction"] <= 1 and 0 <= obj["truncation"] <= 1
            assert obj["pixels"] == rows.size


@pytest.mark.parametrize(
    ("visible", "truncation", "seen", "difficult"),
    [
        (0.49, 0.0, 0.5, True),  # half hidden behind something
        (0.5, 0.5, 0.5, False),  # exactly the share allowed, both ways
        (1.0, 0.51, 0.5, True),  # half outside the field of view
        (0.7, 0.25, 0.8, True),
        (0.1, 0.9, None, False),  # no flags asked for
        (0.0, 1.0, 0.0, False),  # nothing need be seen
    ],
)
def test_what_is_difficult(visible, truncation, seen, difficult):
    assert is_difficult(visible, truncation, seen) is difficult


def test_difficult_objects_are_flagged_as_the_truth_says_and_nothing_else_changes(tmp_path):
    generate("dut3d", tmp_path / "plain", seed=4, n_scenes=6, workers=1)
    generate("dut3d", tmp_path / "flagged", seed=4, n_scenes=6, workers=1, difficult=0.6)
    plain, flagged = files_of(tmp_path / "plain"), files_of(tmp_path / "flagged")
    assert plain.keys() == flagged.keys()
    annotations = [n for n in plain if n.startswith("scan") and n.endswith(".json")]
    for name in set(plain) - set(annotations) - {"dataset.json"}:
        assert plain[name] == flagged[name], name  # scans, truth, splits
    n_flagged = 0
    for name in annotations:
        truth = json.loads(plain[f"truth/{name}"])["objects"]
        a, b = json.loads(plain[name]), json.loads(flagged[name])
        assert {**a, "shapes": None} == {**b, "shapes": None}
        for obj, shape, marked in zip(truth, a["shapes"], b["shapes"], strict=True):
            hard = obj["visible_fraction"] < 0.6 or obj["truncation"] > 0.4
            assert marked == {**shape, "flags": {"difficult": True} if hard else {}}
            n_flagged += hard
    assert n_flagged > 0, "no object of these scans is difficult: pick another seed"
    assert json.loads(flagged["dataset.json"])["options"] == {"difficult": 0.6}
    with pytest.raises(ValueError, match=r"in \[0, 1\], got 1.5"):
        generate("dut3d", tmp_path / "bad", seed=4, n_scenes=1, workers=1, difficult=1.5)


@pytest.mark.slow
def test_dut3d_meets_the_paper_class_counts(tmp_path):
    """Tables III / IV of paper 000, scaled to the reduced size in CI."""
    n = 40 if REDUCED else 400
    manifest = generate("dut3d", tmp_path, seed=0, n_scenes=n, workers=2)
    scale = n / 400
    for label in TABLE_III_IMAGES:
        need = max(TABLE_III_IMAGES[label], TABLE_IV_IMAGES[label]) * scale
        assert manifest["images_per_class"][label] >= need, label
    assert sum(manifest["objects_per_class"].values()) > 600 * scale
    train = (tmp_path / "train.txt").read_text().split()
    test = (tmp_path / "test.txt").read_text().split()
    assert not set(train) & set(test) and len(train) + len(test) == n
    assert manifest["splits"]["train"] >= 20  # at least Table III's 20 per class


@pytest.mark.parametrize("view", [0, 3, 7, 11])
def test_multiview_chairs_have_their_view(view):
    sample = multiview_sample(seed=0, index=view * 10 + 4)
    annotation = json.loads(sample.files[f"chair_v{view:02d}_04.json"])
    truth = json.loads(sample.files[f"truth/chair_v{view:02d}_04.json"])
    placed = max(truth["objects"], key=lambda o: o["instance"])  # the chair added last
    assert placed["label"] == "chair" and placed["view"] == view
    assert placed["n_views"] == N_VIEWS
    assert any(s["description"] == f"view={view}" for s in annotation["shapes"])


def test_table_iii_split_gives_every_class_its_training_images():
    from models.sim.presets import split_train_test

    rng = np.random.default_rng(0)
    labels = ["chair", "monitor", "desk", "sofa"]
    images = {
        f"s{i:03d}": {"labels": [lab for lab in labels if rng.random() < 0.5]} for i in range(200)
    }
    splits = split_train_test(images, seed=1, per_class=20)
    train = splits["train"]
    for label in labels:
        assert sum(label in images[name]["labels"] for name in train) >= 20
    assert set(train).isdisjoint(splits["test"]) and len(train) + len(splits["test"]) == 200


def test_turning_a_chair_by_90_degrees_in_a_scan_moves_its_view_by_a_quarter():
    from models.sim.laser import LaserConfig, LaserPose, simulate_laser
    from models.sim.laser_dataset import annotate_capture, sample_rng
    from models.sim.objects import make_object
    from models.sim.scenes import empty_room

    views = []
    for turn in (0.0, np.pi / 2):
        rng = sample_rng(0, 0, stream=9)
        scene = empty_room(rng, "office")
        chair = make_object("chair", rng, kind="swivel")
        chair.position, chair.yaw = (2.0, 0.0, 0.0), np.pi + turn  # facing the sensor at 0
        scene.objects.append(chair)
        pose = LaserPose(position=(0.0, 0.0, 0.8), heading=0.0)
        capture = simulate_laser(scene, pose, LaserConfig.noiseless(), rng)
        truth = json.loads(annotate_capture(scene, capture, "s", rng).files["truth/s.json"])
        views.append([o["view"] for o in truth["objects"] if o["label"] == "chair"][0])
    assert views == [0, N_VIEWS // 4]
