"""RGB-D recognition from files, as a user runs it: train-recognizer, evaluate-recognizer
and recognize on simulated frames of paper 001's first series, and what is refused."""

from __future__ import annotations

import json
import shutil

import cv2
import pytest

from app.cli import main
from models.rgbd.recognition import Recognizer
from workers.recognizers import train_recognizer

FAST = ["--words", "30", "--pairs", "5000", "--workers", "2"]


@pytest.fixture(scope="module")
def trained(fusion_series1, tmp_path_factory):
    """A recognizer trained by the CLI on the series' train split."""
    model = tmp_path_factory.mktemp("recognizer") / "series1.npz"
    assert (
        main(["train-recognizer", str(fusion_series1), "--out", str(model), "--quiet", *FAST]) == 0
    )
    return model


def test_training_records_what_it_saw(trained, fusion_series1):
    sidecar = json.loads(trained.with_suffix(".json").read_text())
    assert sidecar["format"] == "scandet.recognizer" and sidecar["classes"] == [
        "cabinet",
        "chair",
        "sofa",
    ]
    names = (fusion_series1 / "train.txt").read_text().split()
    dataset = sidecar["training"]["dataset"]
    assert dataset["split"] == "train" and dataset["frames"] == len(names) == 28
    assert sum(sidecar["training"]["examples"].values()) + dataset["left_out"] == 28
    assert sidecar["settings"]["n_words"] == 30 and sidecar["settings"]["modalities"] == [
        "sift",
        "hue",
        "surflet",
    ]


def test_training_is_reproducible(trained, fusion_series1, tmp_path):
    summary = train_recognizer(
        fusion_series1,
        tmp_path / "again.npz",
        settings=Recognizer.load(trained).settings,
        workers=1,
    )
    assert (
        summary["npz_sha256"] == json.loads(trained.with_suffix(".json").read_text())["npz_sha256"]
    )


def test_evaluation_recognises_held_out_frames(trained, fusion_series1, tmp_path):
    out = tmp_path / "report"
    assert (
        main(
            ["evaluate-recognizer", str(trained), str(fusion_series1), "--out", str(out), "--quiet"]
        )
        == 0
    )
    report = json.loads((out / "report.json").read_text())
    assert report["dataset"]["split"] == "test" and report["dataset"]["frames"] == 28
    assert report["n_objects"] + len(report["left_out"]) == 28
    # Three classes, chance 1/3 or less; the odd frames are near the even ones' views.
    assert report["accuracy"] >= 0.75, report["classes"]
    assert sum(sum(row.values()) for row in report["confusion"].values()) == report["n_objects"]
    assert cv2.imread(str(out / "rejection.png")) is not None


def test_recognize_prints_labelled_hypotheses(trained, fusion_series1, capsys):
    name = (fusion_series1 / "test.txt").read_text().split()[0]  # a chair, object 0
    assert main(["recognize", str(trained), str(fusion_series1 / name), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["recognizer"].startswith("series1:") and result["frame"].endswith(name)
    truth = json.loads((fusion_series1 / f"{name}.json").read_text())["shapes"][0]
    (x0, y0), (x1, y1) = truth["points"]
    from models.evaluation.boxes import iou

    best = max(result["hypotheses"], key=lambda h: iou(h["box"], [x0, y0, x1, y1]))
    assert iou(best["box"], [x0, y0, x1, y1]) > 0.5
    assert best["label"] == "chair" and best["score"] == max(best["probabilities"].values())
    assert sum(best["probabilities"].values()) == pytest.approx(1.0)
    assert best["mask"]["size"] == [480, 640] and best["n_points"] > 0
    # Threshold 1: nothing is ever accepted.
    assert (
        main(["recognize", str(trained), str(fusion_series1 / name), "--json", "--threshold", "1"])
        == 0
    )
    assert all(h["label"] is None for h in json.loads(capsys.readouterr().out)["hypotheses"])


def test_bad_input_exits_2_naming_it(trained, fusion_series1, tmp_path, capsys):
    def fails(argv, message):
        assert main(argv) == 2
        assert message in capsys.readouterr().err

    fails(
        ["train-recognizer", str(tmp_path / "none"), "--out", str(tmp_path / "m.npz")],
        "no such dataset folder",
    )
    fails(
        [
            "train-recognizer",
            str(fusion_series1),
            "--out",
            str(tmp_path / "m.npz"),
            "--modalities",
            "sift,depth",
        ],
        "modalities must be distinct names from sift, hue, surflet",
    )
    fails(
        ["train-recognizer", str(fusion_series1), "--out", str(tmp_path / "m.pkl")],
        "must end in .npz",
    )
    fails(
        [
            "train-recognizer",
            str(fusion_series1),
            "--out",
            str(tmp_path / "m.npz"),
            "--split",
            "nope",
        ],
        "no split file nope.txt",
    )
    fails(["recognize", str(tmp_path / "none.npz"), "frame"], "cannot read recognizer")

    # A frame without its pose: the floor, hence the segmentation, is unknown.
    folder = tmp_path / "nopose"
    folder.mkdir()
    name = (fusion_series1 / "train.txt").read_text().split()[0]
    for path in fusion_series1.glob(f"{name}.*"):
        if not path.name.endswith(".pose.json"):
            shutil.copy(path, folder)
    fails(["train-recognizer", str(folder), "--out", str(tmp_path / "m.npz")], "no pose")
    fails(["recognize", str(trained), str(folder / name)], "no pose")


def test_jpeg_frames_and_unknown_labels(trained, fusion_series1, tmp_path):
    """A user's frames in JPEG train as PNG ones do; an evaluation set with a class the
    recognizer never saw reports it apart instead of failing."""
    folder = tmp_path / "jpeg"
    folder.mkdir()
    names = (fusion_series1 / "test.txt").read_text().split()[:6]
    for name in names:
        for path in fusion_series1.glob(f"{name}.*"):
            if path.name.endswith(".color.png"):
                image = cv2.imread(str(path))
                cv2.imwrite(
                    str(folder / f"{name}.color.jpg"), image, [cv2.IMWRITE_JPEG_QUALITY, 95]
                )
            else:
                shutil.copy(path, folder)
    renamed = json.loads((folder / f"{names[0]}.json").read_text())
    renamed["shapes"][0]["label"] = "bin"
    (folder / f"{names[0]}.json").write_text(json.dumps(renamed))
    summary = train_recognizer(
        folder, tmp_path / "jpeg.npz", settings=Recognizer.load(trained).settings
    )
    assert summary["training"]["dataset"]["frames"] == 6
    out = tmp_path / "report"
    assert (
        main(["evaluate-recognizer", str(trained), str(folder), "--out", str(out), "--quiet"]) == 0
    )
    report = json.loads((out / "report.json").read_text())
    assert report["unknown_labels"] == {"bin": 1}
    assert report["n_objects"] + len(report["left_out"]) == 5
