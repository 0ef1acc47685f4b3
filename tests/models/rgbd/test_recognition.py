"""Paper 001's recognition pieces: training examples from segmented frames, the
recognizer's features, its file, and what it refuses."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from models.dataset.labelme import parse_annotation
from models.detection.artifact import ArtifactError, sidecar_path
from models.rgbd.frame import FrameError, RGBDFrame, read_frame
from models.rgbd.recognition import (
    Descriptors,
    Example,
    RecognitionSettings,
    Recognizer,
    fit_recognizer,
    frame_examples,
    mask_box,
)
from models.sim.rgbd_dataset import fusion_sample


@pytest.fixture(scope="module")
def frame_stem(tmp_path_factory):
    """A simulated chair frame (object 0, view 0) on disk; returns its stem."""
    folder = tmp_path_factory.mktemp("frame")
    sample = fusion_sample(0, 0, frames_per_view=1)
    for name, data in sample.files.items():
        if "/" not in name:
            (folder / name).write_bytes(data)
    return folder / next(n for n in sample.files if n.endswith(".json") and "." not in n[:-5])


def _annotation(stem):
    return parse_annotation(json.loads(stem.read_text()))


def test_mask_box_by_hand():
    mask = np.zeros((6, 8), bool)
    mask[2:4, 3:7] = True
    assert mask_box(mask) == (3, 2, 7, 4)


def test_settings_are_checked_and_ordered():
    assert RecognitionSettings(modalities=("surflet", "sift")).modalities == ("sift", "surflet")
    with pytest.raises(ValueError, match="modalities must be distinct names"):
        RecognitionSettings(modalities=("sift", "colour"))
    with pytest.raises(ValueError, match="rejection_threshold must be a number in"):
        RecognitionSettings(rejection_threshold=1.5)
    with pytest.raises(ValueError, match="surflet_bins must be an integer in \\[1, 20\\], got 5.0"):
        RecognitionSettings(surflet_bins=5.0)


def test_an_annotated_frame_gives_its_segmented_object(frame_stem):
    frame = read_frame(frame_stem.with_suffix(""))
    annotation = _annotation(frame_stem)
    settings = RecognitionSettings(surflet_pairs=5000)
    examples, left_out = frame_examples(frame_stem.stem, frame, annotation, settings)
    assert left_out == [] and [e.label for e in examples] == ["chair"]
    d = examples[0].descriptors
    assert d.sift.dtype == np.uint8 and d.sift.shape[1] == 128 and len(d.sift) > 10
    np.testing.assert_allclose(d.hue.sum(axis=1), 1.0, rtol=1e-5)
    assert d.surflet.shape == (625,) and d.surflet.sum() == pytest.approx(1.0)

    # A box where nothing stands (the top left corner) finds no segment.
    document = json.loads(frame_stem.read_text())
    document["shapes"][0]["points"] = [[0, 0], [40, 30]]
    examples, left_out = frame_examples("f", frame, parse_annotation(document), settings)
    assert examples == [] and "f: chair not segmented" in left_out[0]


def test_frames_that_cannot_be_described(frame_stem):
    frame = read_frame(frame_stem.with_suffix(""))
    document = json.loads(frame_stem.read_text())
    document["imageWidth"] = 320
    with pytest.raises(FrameError, match="annotation is for 320x480 images, the frame is 640x480"):
        frame_examples("f", frame, parse_annotation(document), RecognitionSettings())
    grey = RGBDFrame(frame.depth_m, frame.intrinsics, None, frame.pose)
    with pytest.raises(FrameError, match="no colour image, which sift, hue need"):
        frame_examples("f", grey, _annotation(frame_stem), RecognitionSettings())
    shape_only = RecognitionSettings(modalities=("surflet",), surflet_pairs=2000)
    assert len(frame_examples("f", grey, _annotation(frame_stem), shape_only)[0]) == 1
    no_pose = RGBDFrame(frame.depth_m, frame.intrinsics, frame.color, None)
    with pytest.raises(FrameError, match="no pose"):
        frame_examples("f", no_pose, _annotation(frame_stem), RecognitionSettings())


def test_objects_share_no_segment_and_need_a_positive_overlap(frame_stem):
    frame = read_frame(frame_stem.with_suffix(""))
    document = json.loads(frame_stem.read_text())
    chair = document["shapes"][0]
    shifted = [[x + 2, y + 2] for x, y in chair["points"]]
    corner = [[0, 0], [5, 5]]
    document["shapes"] = [
        {**chair, "label": "cabinet", "points": shifted},  # the same segment, a bit worse
        chair,
        {**chair, "label": "sofa", "points": corner},  # nothing there
    ]
    settings = RecognitionSettings(modalities=("surflet",), surflet_pairs=2000, min_match_iou=0.3)
    examples, left_out = frame_examples("f", frame, parse_annotation(document), settings)
    assert [e.label for e in examples] == ["chair"]
    assert left_out[0].startswith("f: cabinet not segmented (its best segment, IoU 0.")
    assert left_out[0].endswith("went to another object)")
    assert left_out[1].startswith("f: sofa not segmented (best IoU")
    # With no minimum, an overlap must still be positive.
    document["shapes"] = [document["shapes"][2]]
    settings = RecognitionSettings(modalities=("surflet",), surflet_pairs=2000, min_match_iou=0)
    examples, left_out = frame_examples("f", frame, parse_annotation(document), settings)
    assert examples == [] and left_out == ["f: sofa not segmented (best IoU 0.00)"]


def test_a_frame_of_floor_alone_has_nothing_to_recognise(frame_stem, rng):
    frame = read_frame(frame_stem.with_suffix(""))
    recognizer = fit_recognizer(_examples(rng, 5), RecognitionSettings(n_words=4))
    floor = frame.floor_plane()
    rows, cols = np.indices(frame.depth_m.shape)
    rays = np.stack(
        [
            (cols - frame.intrinsics["cx"]) / frame.intrinsics["fx"],
            (rows - frame.intrinsics["cy"]) / frame.intrinsics["fy"],
            np.ones(rows.shape),
        ],
        axis=-1,
    )
    along = rays @ floor[:3]
    depth = np.where(along < -1e-3, -floor[3] / np.where(along < -1e-3, along, -1), 0.0)
    empty = RGBDFrame(depth.astype(np.float32), frame.intrinsics, frame.color, frame.pose)
    assert recognizer.recognize(empty)["hypotheses"] == []


def _examples(rng, n_per_class=20):
    """Synthetic descriptors: each class its own SIFT, hue and surflet pattern."""
    examples = []
    for k, label in enumerate(["cabinet", "chair", "sofa"]):
        for i in range(n_per_class):
            sift = np.clip(rng.normal(40 + 60 * k, 10, (30, 128)), 0, 255).astype(np.uint8)
            hue = rng.dirichlet(np.full(37, 0.3) + 5 * (np.arange(37) == 10 * k), 40)
            surflet = rng.dirichlet(np.full(625, 0.5) + 20 * (np.arange(625) % 3 == k))
            examples.append(Example(f"{label}{i}", label, Descriptors(sift, hue, surflet)))
    return examples


def test_fit_save_load_round_trip(tmp_path, rng):
    examples = _examples(rng)
    settings = RecognitionSettings(n_words=8, seed=3)
    recognizer = fit_recognizer(examples, settings, training={"dataset": {"frames": 60}})
    X = recognizer.features([e.descriptors for e in examples])
    assert X.shape == (60, 8 + 8 + 625)
    assert (recognizer.classifier.predict(X) == [e.label for e in examples]).mean() == 1.0

    digest = recognizer.save(tmp_path / "r.npz")
    loaded = Recognizer.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(
        loaded.classifier.predict_proba(loaded.features([e.descriptors for e in examples])),
        recognizer.classifier.predict_proba(X),
    )
    assert loaded.settings == settings and loaded.classes == ["cabinet", "chair", "sofa"]
    assert loaded.training == {
        "examples": {"cabinet": 20, "chair": 20, "sofa": 20},
        "dataset": {"frames": 60},
    }
    # Same data, same seed: the same bytes.
    again = fit_recognizer(examples, settings, training={"dataset": {"frames": 60}})
    assert again.save(tmp_path / "again.npz") == digest

    data = bytearray((tmp_path / "r.npz").read_bytes())
    data[100] ^= 0xFF
    (tmp_path / "r.npz").write_bytes(bytes(data))
    with pytest.raises(ArtifactError, match="the archive was changed"):
        Recognizer.load(tmp_path / "r.npz")


def test_a_file_of_another_kind_is_refused(tmp_path, rng):
    from models.detection.artifact import write_artifact

    write_artifact(tmp_path / "d.npz", {"x": np.zeros(2)}, {"classes": ["chair"]})
    with pytest.raises(
        ArtifactError, match="format 'scandet.detector', expected 'scandet.recognizer'"
    ):
        Recognizer.load(tmp_path / "d.npz")
    recognizer = fit_recognizer(_examples(rng, 5), RecognitionSettings(n_words=4))
    recognizer.save(tmp_path / "r.npz")
    sidecar_path(tmp_path / "r.npz").unlink()  # the archive alone is enough to load
    assert Recognizer.load(tmp_path / "r.npz").classes == recognizer.classes


@pytest.mark.parametrize(
    "change, message",
    [
        (
            lambda a, m: a.update({"vocabulary/sift": a["vocabulary/sift"][:, :64]}),
            "sift vocabulary must be \\(4, 128\\)",
        ),
        (lambda a, m: a.pop("vocabulary/hue"), "no vocabulary for hue"),
        (lambda a, m: a["vocabulary/hue"].__setitem__((0, 0), np.nan), "hue vocabulary must be"),
        (lambda a, m: m["segmentation"].update(min_points="abc"), "min_points must be a number"),
        (
            lambda a, m: m["settings"].update(surflet_bins=5.0),
            "surflet_bins must be an integer in",
        ),
        (lambda a, m: m["settings"].update(n_words=5), "sift vocabulary must be \\(5, 128\\)"),
        (lambda a, m: a.pop("mlp/output_bias"), "missing arrays output_bias"),
    ],
)
def test_a_crafted_file_is_refused_at_load(tmp_path, rng, change, message):
    from models.detection.artifact import read_artifact, write_artifact
    from models.rgbd.recognition import FORMAT, FORMAT_VERSION

    fit_recognizer(_examples(rng, 5), RecognitionSettings(n_words=4)).save(tmp_path / "r.npz")
    arrays, metadata = read_artifact(tmp_path / "r.npz", {FORMAT: (FORMAT_VERSION,)})
    change(arrays, metadata)
    metadata = {k: v for k, v in metadata.items() if k not in ("format", "format_version")}
    write_artifact(tmp_path / "bad.npz", arrays, metadata, format=FORMAT, version=FORMAT_VERSION)
    with pytest.raises(ArtifactError, match=message):
        Recognizer.load(tmp_path / "bad.npz")


def test_training_data_that_cannot_make_a_recognizer(rng):
    examples = _examples(rng, 3)
    with pytest.raises(ValueError, match="at least two classes"):
        fit_recognizer([e for e in examples if e.label == "chair"])
    with pytest.raises(ValueError, match="fewer than the 5000 words"):
        fit_recognizer(examples, replace(RecognitionSettings(), n_words=5000))


@pytest.mark.realdata
def test_real_kinect_frames_are_described_and_classified(real_data, rng):
    """Real mOSD tabletop frames (Kinect, labelled objects; the table is the supporting
    plane): every hypothesis gets finite probabilities, the result is valid JSON, and the
    textured real objects give SIFT keypoints and colour windows."""
    import open3d as o3d

    from models.rgbd.recognition import describe
    from models.rgbd.segmentation import fit_plane, segment_frame

    recognizer = fit_recognizer(_examples(rng, 5), RecognitionSettings(n_words=4))
    for name in ("test0", "test20"):
        path = real_data / "pcl_data" / "mosd" / f"{name}.pcd"
        cloud = o3d.t.io.read_point_cloud(str(path), remove_nan_points=False)
        points = cloud.point["positions"].numpy().reshape(480, 640, 3).astype(np.float64)
        labels = cloud.point["label"].numpy().reshape(480, 640)
        colors = cloud.point["colors"].numpy().reshape(480, 640, 3)
        if colors.dtype != np.uint8:
            colors = np.clip(colors * 255, 0, 255).astype(np.uint8)
        depth = np.nan_to_num(points[..., 2], nan=0.0).astype(np.float32)
        intrinsics = {
            "fx": 525.0,
            "fy": 525.0,
            "cx": 319.5,
            "cy": 239.5,
            "width": 640,
            "height": 480,
        }
        frame = RGBDFrame(depth, intrinsics, colors)
        table = (labels >= 1) & (labels <= 9)
        plane = fit_plane(frame.points()[table], np.array([0.0, -1.0, 0.0]))

        result = recognizer.recognize(frame, floor_plane=plane)
        json.dumps(result, allow_nan=False)
        assert result["hypotheses"], name
        for h in result["hypotheses"]:
            assert sum(h["probabilities"].values()) == pytest.approx(1.0)
            assert 1 / 3 <= h["score"] <= 1.0
        segmentation = segment_frame(frame.points(), plane)
        descriptors = describe(frame, segmentation, segmentation.hypotheses, recognizer.settings)
        assert max(len(d.sift) for d in descriptors) > 20 and all(len(d.hue) for d in descriptors)
        assert all(d.surflet.sum() == pytest.approx(1.0) for d in descriptors)


def test_sift_once_per_frame_gives_each_segment_its_own_keypoints(frame_stem):
    """SIFT runs once on the frame; each hypothesis gets the keypoints in its mask, as
    (up to keypoints refined across a mask's edge) running it on each mask alone."""
    from models.rgbd.bag_of_words import sift_features
    from models.rgbd.recognition import describe
    from models.rgbd.segmentation import segment_frame

    frame = read_frame(frame_stem.with_suffix(""))
    segmentation = segment_frame(frame.points(), frame.floor_plane())
    settings = RecognitionSettings(modalities=("sift",))
    together = describe(frame, segmentation, segmentation.hypotheses, settings)
    assert len(together) == len(segmentation.hypotheses) >= 2
    for hypothesis, described in zip(segmentation.hypotheses, together, strict=True):
        positions, alone = sift_features(frame.color, hypothesis.mask)
        inside = hypothesis.mask[positions[:, 0], positions[:, 1]]
        alone = {d.tobytes() for d in np.rint(alone[inside]).astype(np.uint8)}
        got = {d.tobytes() for d in described.sift}
        assert len(got & alone) >= 0.9 * max(len(alone), 1), (len(got), len(alone))
