"""``scandet train / detect / evaluate`` on a small simulated dataset folder."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import numpy as np
import pytest

import workers.detectors
from app.cli import main
from models.detection.artifact import dataset_digest, sha256_bytes
from models.detection.detector import PEAK_THRESHOLD, SCORE_SIGMA, Detector
from models.detection.height_gate import scan_floor
from models.detection.images import detection_images
from models.detection.training import load_image
from models.scan.formats import read_scan
from models.scan.formats.npz import read_npz
from models.scan.geometry import polar_to_cartesian
from workers.detectors import DetectionOptions, detect_scan, load_named


def test_train_writes_archive_and_sidecar(dataset, model):
    sidecar = json.loads(model.with_suffix(".json").read_text())
    assert sidecar["npz_sha256"] == sha256_bytes(model.read_bytes())
    assert sidecar["classes"] == ["chair", "monitor", "desk", "sofa"]
    assert sidecar["n_rounds"] == 20 and sidecar["image_kind"] == "bearing_angle"
    detection = sidecar["detection"]
    assert detection["threshold"] == PEAK_THRESHOLD and detection["score_sigma"] == SCORE_SIGMA
    assert detection["mirror_average"] is False
    data = sidecar["training"]["dataset"]
    assert data["split"] == "train" and data["names"] == 9
    files = [dataset / f"scan{i:04d}{s}" for i in range(9) for s in (".npz", ".json")]
    assert data["sha256"] == dataset_digest(files)
    assert sidecar["training"]["n_thresholds"] == 32
    # Both stages: a reclassifier per class with training objects.
    stages = sidecar["reclassification"]
    assert stages["config"]["n_rounds"] == 10 and stages["config"]["majority_share"] == 0.8
    assert set(stages["classes"]) <= {"chair", "monitor", "desk", "sofa"} and stages["classes"]
    for entry in stages["classes"].values():
        assert len(entry["window"]) == 2 and 1 <= entry["n_rounds"] <= 10


def test_train_help_states_the_detection_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default {PEAK_THRESHOLD:g})" in text and f"(default {SCORE_SIGMA:g};" in text


def test_train_records_the_given_smoothing_and_threshold(small_args, dataset, tmp_path):
    out = tmp_path / "smooth.npz"
    argv = ["train", str(dataset), "--out", str(out), "--quiet", "--no-reclassify", *small_args]
    assert main([*argv, "--score-sigma", "0.5", "--threshold", "-1", "--mirror-average"]) == 0
    settings = Detector.load(out).settings
    assert (settings.score_sigma, settings.threshold, settings.mirror_average) == (0.5, -1.0, True)


def test_train_on_the_mirror_images_too(small_args, dataset, model, tmp_path, monkeypatch):
    """``--mirror-scans``: every scan and its mirror image, twice the positives of the
    same annotations, and the second stage fitted on all of them; mirror-averaged, the
    calibration on the originals alone (a copy's voting detections are its original's,
    mirrored). The sidecar records it and the dataset it names is the files'."""
    calibrated_on = []
    calibrate = workers.detectors.calibrate_detector

    def recording(detector, images, voted):
        calibrated_on.append([item.name for item in images])
        return calibrate(detector, images, voted)

    monkeypatch.setattr(workers.detectors, "calibrate_detector", recording)
    out = tmp_path / "mirrored.npz"
    argv = ["train", str(dataset), "--out", str(out), "--quiet", *small_args]
    assert main([*argv, "--mirror-scans", "--mirror-average", "--calibrate"]) == 0
    sidecar = json.loads(out.with_suffix(".json").read_text())
    training, plain = sidecar["training"], Detector.load(model).training
    assert training["mirror_scans"] is True and plain["mirror_scans"] is False
    assert (training["images"], training["dataset"]["names"]) == (18, 9)
    assert training["dataset"]["sha256"] == plain["dataset"]["sha256"]
    assert training["examples"]["positives"] == 2 * plain["examples"]["positives"]
    assert sidecar["reclassification"]["config"]["images"] == 18
    assert calibrated_on == [[f"scan{i:04d}" for i in range(9)]]


def test_training_again_writes_the_same_bytes(small_args, dataset, model, tmp_path, capsys):
    """Same files, seed and settings: the same detector file, both stages included."""
    again = tmp_path / "again.npz"
    assert main(["train", str(dataset), "--out", str(again), "--json", *small_args]) == 0
    assert again.read_bytes() == model.read_bytes()
    summary = json.loads(capsys.readouterr().out)
    assert summary["seconds"] > 0 and "seconds" not in summary["training"]
    other = tmp_path / "other.npz"
    assert (
        main(["train", str(dataset), "--out", str(other), "--quiet", "--seed", "1", *small_args])
        == 0
    )
    assert other.read_bytes() != model.read_bytes()
    calibrated = [tmp_path / "calibrated1.npz", tmp_path / "calibrated2.npz"]
    for path in calibrated:
        assert (
            main(["train", str(dataset), "--out", str(path), "--quiet", "--calibrate", *small_args])
            == 0
        )
    assert calibrated[0].read_bytes() == calibrated[1].read_bytes()


def test_detect_prints_one_json_result_per_scan(dataset, model, capsys):
    scans = [str(dataset / "scan0009.npz"), str(dataset / "scan0010.npz")]
    assert main(["detect", str(model), *scans, "--json", "--threshold", "0.5"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2
    for line, scan in zip(lines, scans, strict=True):
        result = json.loads(line)
        assert result["scan"] == scan
        assert result["detector"].startswith("model:")
        assert set(result["timings_ms"]) == {"image", "detect", "segment"}
        assert result["settings"] == {
            "threshold": 0.5,
            "max_detections": 3000,
            "score_sigma": SCORE_SIGMA,
            "mirror_average": False,
            "gates": ["range", "height"],
            "reclassify": True,
            "calibrated": False,  # trained without --calibrate
            "keep_rejected": False,
        }
        for d in result["detections"]:
            assert d["label"] in ("chair", "monitor", "desk", "sofa")
            assert d["score"] > 0.5 and len(d["box"]) == 4
            assert d["stage"] in ("vote", "reclassified")
            assert d["low_confidence"] == (d["stage"] == "reclassified")
            # The object's points: a count, a full-image RLE mask and a 3-D box.
            assert d["mask"]["size"] == [result["image_size"][1], result["image_size"][0]]
            assert sum(d["mask"]["counts"][1::2]) == d["points"]
            assert (d["box3d"] is None) == (d["points"] == 0)


def test_detect_without_the_second_stage_keeps_every_vote(dataset, model, capsys):
    scan = str(dataset / "scan0011.npz")
    assert main(["detect", str(model), scan, "--json", "--no-reclassify", "--no-segment"]) == 0
    votes = json.loads(capsys.readouterr().out)["detections"]
    assert all(d["stage"] == "vote" and "points" not in d for d in votes)
    assert main(["detect", str(model), scan, "--json", "--no-segment"]) == 0
    final = json.loads(capsys.readouterr().out)["detections"]
    # The cascade removes boxes and never adds or moves one.
    assert len(final) <= len(votes)
    assert {(d["label"], d["score"]) for d in final} <= {(d["label"], d["score"]) for d in votes}
    # --max-detections: the voting stage's best boxes only.
    argv = ["detect", str(model), scan, "--json", "--no-reclassify", "--no-segment"]
    assert main([*argv, "--max-detections", "3"]) == 0
    capped = json.loads(capsys.readouterr().out)
    assert capped["settings"]["max_detections"] == 3 and capped["detections"] == votes[:3]
    # --keep-rejected: the same list, then the removed boxes, below the threshold.
    assert main(["detect", str(model), scan, "--json", "--no-segment", "--keep-rejected"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["settings"]["keep_rejected"] is True
    kept, rejected = result["detections"][: len(final)], result["detections"][len(final) :]
    assert kept == final and rejected
    assert all(d["stage"] == "rejected" and d["score"] <= -1.0 for d in rejected)
    assert sorted((d["label"], d["vote_score"]) for d in final + rejected) == sorted(
        (d["label"], d["score"]) for d in votes
    )


def test_evaluate_writes_report_and_plot(dataset, model, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["evaluate", str(model), str(dataset), "--out", str(out), "--quiet"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["dataset"]["split"] == "test" and report["dataset"]["images"] == 3
    assert set(report["classes"]) == {"chair", "monitor", "desk", "sofa"}
    for entry in report["classes"].values():
        assert entry["ap"] is None or 0.0 <= entry["ap"] <= 1.0
    assert (out / "pr.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert report["protocol"] == {
        "name": "full",
        "threshold": PEAK_THRESHOLD,
        "max_detections": 3000,
        "score_sigma": SCORE_SIGMA,
        "mirror_average": False,
        "reclassify": True,
        "calibrated": False,
        "keep_rejected": False,
    }
    assert report["gates"] == ["range", "height"] and report["scans_without_floor"] == []


def test_detect_and_evaluate_can_skip_the_models_gates(dataset, model, tmp_path, capsys):
    """``--skip-gate`` runs the detector as the library does without that gate's input:
    no floor (height), no depth at all (range and height)."""
    detector = Detector.load(model)
    assert detector.gates == ("range", "height")
    item = load_image(dataset, "scan0010")
    argv = ["detect", str(model), str(dataset / "scan0010.npz"), "--json", "--no-segment"]
    argv += ["--no-reclassify", "--threshold", "-1"]
    expected = {
        (): detector.detect(item.image, item.depth, item.floor, reclassify=False, threshold=-1.0),
        ("height",): detector.detect(
            item.image, item.depth, None, reclassify=False, threshold=-1.0
        ),
        ("height", "range"): detector.detect(item.image, reclassify=False, threshold=-1.0),
    }
    for skipped, detections in expected.items():
        assert main([*argv, *[a for name in skipped for a in ("--skip-gate", name)]]) == 0
        result = json.loads(capsys.readouterr().out)
        assert [(d["label"], d["score"]) for d in result["detections"]] == [
            (d["label"], d["score"]) for d in detector.detections_json(detections)
        ]
        assert result["settings"]["gates"] == [g for g in detector.gates if g not in skipped]
        assert not result["settings"]["reclassify"] and result["settings"]["threshold"] == -1
    # Fewer than max_detections, which would cap them all alike.
    assert len(expected[()]) < len(expected[("height",)]) < len(expected[("height", "range")])
    assert len(expected[("height", "range")]) < detector.settings.max_detections
    for skipped, applied in (([], ["range", "height"]), (["height"], ["range"])):
        out = tmp_path / f"report-{len(skipped)}"
        argv = ["evaluate", str(model), str(dataset), "--out", str(out), "--quiet"]
        assert main([*argv, *[a for name in skipped for a in ("--skip-gate", name)]]) == 0
        assert json.loads((out / "report.json").read_text())["gates"] == applied
    with pytest.raises(ValueError, match="unknown gates"):
        detector.without_gates(["floor"])
    with pytest.raises(ValueError, match="unknown gates"):
        DetectionOptions(skip_gates=["floor"])
    with pytest.raises(ValueError, match="finite number within"):
        DetectionOptions(threshold=1e300)
    for cap in (0, 2.5, True):
        with pytest.raises(ValueError, match="max_detections must be an integer >= 1"):
            DetectionOptions(max_detections=cap)


def test_a_scan_without_a_floor_is_not_height_gated_and_says_so(dataset, model):
    scan = read_npz(dataset / "scan0010.npz")
    points = polar_to_cartesian(scan.range, scan.theta, scan.phi, scan.c, scan.epsilon)
    below = points[..., 2] < 0  # (n_rot, n_beam), as the ranges: no return below the sensor
    floorless = replace(scan, range=np.where(below, np.nan, scan.range))
    assert scan_floor(scan) is not None and scan_floor(floorless) is None
    detector, name = load_named(model)
    found = detect_scan(detector, name, floorless, segment=False)
    skipped = detect_scan(detector, name, floorless, False, DetectionOptions(skip_gates=["height"]))
    assert found["settings"]["gates"] == skipped["settings"]["gates"] == ["range"]
    assert found["detections"] == skipped["detections"]
    gated = detect_scan(detector, name, scan, segment=False)
    assert gated["settings"]["gates"] == ["range", "height"]


@pytest.mark.parametrize("protocol", ["cropped", "cropped_gated"])
def test_evaluate_cropped_protocol_counts_one_crop_per_object(
    dataset, model, tmp_path, capsys, protocol
):
    out = tmp_path / "cropped"
    argv = ["evaluate", str(model), str(dataset), "--out", str(out), "--protocol", protocol]
    assert main(argv) == 0
    assert protocol in capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    assert report["protocol"]["name"] == protocol
    # The paper's crops have no gates; the gated ones the model's, in the scan.
    assert report["gates"] == ([] if protocol == "cropped" else ["range", "height"])
    # One crop per test object of at least 10 x 10 px, counted per class.
    test_names = (dataset / "test.txt").read_text().split()
    expected = dict.fromkeys(report["classes"], 0)
    for name in test_names:
        for shape in json.loads((dataset / f"{name}.json").read_text())["shapes"]:
            (x0, y0), (x1, y1) = shape["points"]
            if abs(x1 - x0) >= 10 and abs(y1 - y0) >= 10 and shape["label"] in expected:
                expected[shape["label"]] += 1
    assert report["protocol"]["crops"] == expected


def test_changed_model_is_refused(model, dataset, tmp_path, capsys):
    copy = tmp_path / "model.npz"
    shutil.copy(model, copy)
    shutil.copy(model.with_suffix(".json"), copy.with_suffix(".json"))
    data = bytearray(copy.read_bytes())
    data[100] ^= 0x01
    copy.write_bytes(bytes(data))
    assert main(["detect", str(copy), str(dataset / "scan0009.npz")]) == 2
    assert "does not match model.json" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "{missing}", "--out", "{tmp}/m.npz"], "no such dataset folder"),
        (["train", "{dataset}", "--out", "{tmp}/m.bin"], "must end in .npz"),
        (["train", "{dataset}", "--out", "{tmp}/m.npz", "--split", "val"], "no split file val.txt"),
        (
            ["train", "{dataset}", "--out", "{tmp}/m.npz", "--classes", "lamp"],
            "no training objects",
        ),
        (
            ["train", "{dataset}", "--out", "{tmp}/m.npz", "--mask-radius", "-1"],
            "mask_radius must be a whole number >= 0",
        ),
        (
            ["train", "{dataset}", "--out", "{tmp}/m.npz", "--score-sigma", "-1"],
            "score_sigma must be a finite number >= 0",
        ),
        (
            ["train", "{dataset}", "--out", "{tmp}/m.npz", "--mirror-average", "--views", "2"],
            "mirror_average needs a detector without views",
        ),
        (["detect", "{tmp}/none.npz", "{dataset}/scan0000.npz"], "cannot read detector"),
        (
            ["evaluate", "{model}", "{dataset}", "--out", "{tmp}/r", "--protocol", "cropped"]
            + ["--keep-rejected"],
            "keep_rejected with the cropped protocol needs a threshold",
        ),
        (
            ["evaluate", "{model}", "{dataset}", "--out", "{tmp}/r"]
            + ["--protocol", "cropped_gated", "--keep-rejected"],
            "keep_rejected with the cropped_gated protocol needs a threshold",
        ),
    ],
)
def test_bad_input_exits_2_naming_the_problem(
    small_args, dataset, model, tmp_path, capsys, argv, message
):
    names = {"missing": tmp_path / "nope", "tmp": tmp_path, "dataset": dataset, "model": model}
    argv = [a.format(**names) for a in argv]
    assert main([*argv, *small_args] if argv[0] == "train" else argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_an_ensemble_cannot_bootstrap(small_args, dataset, tmp_path, capsys):
    argv = ["train", str(dataset), "--out", str(tmp_path / "m.npz"), *small_args]
    assert main([*argv, "--members", "2", "--bootstrap", "1"]) == 2
    assert "bootstrap_rounds needs n_members = 1" in capsys.readouterr().err
    assert not (tmp_path / "m.npz").exists()


def test_train_multiview_without_range_gate(small_args, dataset, tmp_path, capsys):
    path = tmp_path / "chair2.npz"
    argv = ["train", str(dataset), "--out", str(path), "--classes", "chair", "--views", "2"]
    assert main([*argv, "--no-range-gate", "--json", *small_args]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_views"] == 2 and summary["source_views"] == 12
    assert summary["labels"] == [{"class": "chair", "view": 0}, {"class": "chair", "view": 1}]
    assert summary["training"]["use_range"] is False
    assert summary["training"]["use_height"] is True
    assert json.loads(path.with_suffix(".json").read_text())["format_version"] == 4
    assert list(summary["reclassification"]["classes"]) == ["chair"]
    assert main(["detect", str(path), str(dataset / "scan0010.npz"), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert all(d["view"] in (0, 1) and d["label"] == "chair" for d in result["detections"])


def test_train_without_height_gate(small_args, dataset, tmp_path, capsys):
    path = tmp_path / "ungated.npz"
    argv = ["train", str(dataset), "--out", str(path), "--no-reclassify", "--json"]
    assert main([*argv, "--no-height-gate", *small_args]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["training"]["use_height"] is False
    assert json.loads(path.with_suffix(".json").read_text())["format_version"] == 2
    assert "height_gates" not in np.load(path).files


def test_train_and_detect_on_ba_and_depth_together(small_args, dataset, tmp_path, capsys):
    path = tmp_path / "both.npz"
    argv = ["train", str(dataset), "--out", str(path), "--json", "--image", "bearing_angle+depth"]
    assert main([*argv, *small_args]) == 0  # both stages: the reclassifier reads both channels
    summary = json.loads(capsys.readouterr().out)
    assert summary["image_kind"] == "bearing_angle+depth" and summary["reclassification"]
    assert json.loads(path.with_suffix(".json").read_text())["format_version"] == 5
    assert main(["detect", str(path), str(dataset / "scan0010.npz"), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["detections"] and result["detector"].startswith("both:")
    # [width, height]: the ranges are (rotation steps = columns, beams = rows).
    assert result["image_size"] == list(np.load(dataset / "scan0010.npz")["range"].shape)
    with pytest.raises(SystemExit):
        main(["train", str(dataset), "--out", str(tmp_path / "x.npz"), "--image", "rgb"])
    assert "invalid choice: 'rgb'" in capsys.readouterr().err


PROBE_IMAGE = "bearing_angle+depth+height"


@pytest.fixture(scope="module")
def probes_model(dataset, tmp_path_factory, small_args):
    """A small two-stage detector with metric probes, trained by ``scandet train``."""
    path = tmp_path_factory.mktemp("probes") / "probes.npz"
    argv = ["train", str(dataset), "--out", str(path), "--quiet", "--image", PROBE_IMAGE]
    assert main([*argv, "--probes", *small_args]) == 0
    return path


def test_train_and_detect_with_metric_probes(probes_model, dataset, small_args, tmp_path, capsys):
    path = probes_model
    summary = json.loads(path.with_suffix(".json").read_text())
    assert summary["image_kind"] == PROBE_IMAGE and summary["training"]["probes"] is True
    assert summary["n_probes"] > 0 and summary["reclassification"]  # it reads 3 channels
    assert summary["format_version"] == 6
    assert main(["detect", str(path), str(dataset / "scan0010.npz"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["detections"]
    argv = ["train", str(dataset), "--out", str(tmp_path / "x.npz"), "--image", PROBE_IMAGE]
    assert main([*argv, *small_args]) == 2
    assert "height channel of bearing_angle+depth+height images is there for probes" in (
        capsys.readouterr().err
    )


@pytest.mark.realdata
def test_probes_read_the_floor_of_a_real_3dtk_scan(probes_model, real_data, capsys):
    """The height channel of the real pitching-SICK capture comes from its own floor."""
    path = probes_model
    scan = real_data / "3dtk" / "scan000.3d"
    polar = read_scan(scan)
    floor = scan_floor(polar)
    assert floor is not None
    image, depth = detection_images(polar, "bearing_angle+depth+height", floor)
    height = image[..., 2][np.isfinite(depth)]
    # A third of the hall's returns lie on its floor (within 5 cm), its walls metres above.
    assert np.mean(np.abs(height) < 0.05) > 0.25 and np.percentile(height, 90) > 2
    assert main(["detect", str(path), str(scan), "--json", "--threshold", "-5"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["image_size"] == [226, 360] and result["detections"]


def test_train_voting_stage_only(small_args, dataset, tmp_path, capsys):
    path = tmp_path / "votes.npz"
    argv = ["train", str(dataset), "--out", str(path), "--no-reclassify", "--json", *small_args]
    assert main([*argv, "--learning-rate", "0.5"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["reclassification"] is None and summary["training"]["learning_rate"] == 0.5
    assert main(["detect", str(path), str(dataset / "scan0010.npz"), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert all(d["stage"] == "vote" for d in result["detections"])
    assert all(d["vote_score"] == d["score"] for d in result["detections"])


def test_train_calibrated_detector_ranks_by_calibrated_scores(
    small_args, dataset, tmp_path, capsys
):
    path = tmp_path / "calibrated.npz"
    argv = ["train", str(dataset), "--out", str(path), "--calibrate", *small_args]  # both stages
    assert main(argv) == 0
    assert "scores calibrated per (class, pyramid level)" in capsys.readouterr().out
    counts = json.loads(path.with_suffix(".json").read_text())["calibration"]
    assert len(counts["training_detections"]) == 4
    assert main(["detect", str(path), str(dataset / "scan0010.npz"), "--json"]) == 0
    found = json.loads(capsys.readouterr().out)["detections"]
    assert found and any(d["score"] != d["vote_score"] for d in found)
    assert [d["score"] for d in found] == sorted((d["score"] for d in found), reverse=True)
    scan = str(dataset / "scan0010.npz")
    assert main(["detect", str(path), scan, "--json", "--uncalibrated"]) == 0
    raw = json.loads(capsys.readouterr().out)["detections"]
    assert all(d["score"] == d["vote_score"] for d in raw)
    assert sorted(d["vote_score"] for d in raw) == sorted(d["vote_score"] for d in found)
    for flag, calibrated in (([], True), (["--uncalibrated"], False)):
        out = tmp_path / f"report{len(flag)}"
        argv = ["evaluate", str(path), str(dataset), "--out", str(out), "--quiet", *flag]
        assert main(argv) == 0
        report = json.loads((out / "report.json").read_text())
        assert report["protocol"]["calibrated"] is calibrated


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--rus", "1.5"], "(0, 1)"),
        (["--rus", "1"], "(0, 1)"),
        (["--rus", "x"], "(0, 1)"),
        (["--precision", "0"], "(0, 1]"),
        (["--precision", "1.01"], "(0, 1]"),
        (["--learning-rate", "0"], "(0, 1]"),
        (["--learning-rate", "2"], "(0, 1]"),
    ],
)
def test_bad_fractions_exit_2(dataset, tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", str(dataset), "--out", str(tmp_path / "m.npz"), *argv])
    assert exit_info.value.code == 2
    assert f"expected a number in {message}" in capsys.readouterr().err


@pytest.mark.parametrize("verb", ["detect", "evaluate", "train"])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "high"])
def test_thresholds_must_be_finite_numbers(dataset, model, tmp_path, capsys, verb, value):
    argv = {
        "detect": ["detect", str(model), str(dataset / "scan0009.npz")],
        "evaluate": ["evaluate", str(model), str(dataset), "--out", str(tmp_path / "r")],
        "train": ["train", str(dataset), "--out", str(tmp_path / "m.npz")],
    }[verb]
    with pytest.raises(SystemExit) as exit_info:
        main([*argv, f"--threshold={value}"])  # = keeps "-inf" a value
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    reason = "not a number" if value == "high" else "must be a finite number"
    assert "--threshold" in err and reason in err
    assert not (tmp_path / "m.npz").exists() and not (tmp_path / "r").exists()


def test_views_must_divide_the_annotated_views(small_args, dataset, tmp_path, capsys):
    argv = ["train", str(dataset), "--out", str(tmp_path / "m.npz"), "--views", "5", *small_args]
    assert main(argv) == 2
    assert "5 views must divide the 12 annotated views" in capsys.readouterr().err


def test_detect_summary_lists_the_best(dataset, model, capsys):
    assert main(["detect", str(model), str(dataset / "scan0009.npz"), "--top", "3"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith(str(dataset / "scan0009.npz"))
    assert len(lines) <= 4
    scores = [float(line.split()[1]) for line in lines[1:]]
    assert scores == sorted(scores, reverse=True)


@pytest.mark.realdata
def test_two_stage_detect_copes_with_a_real_3dtk_scan(model, real_data, capsys):
    """A model trained on simulated scans, run on the real pitching-SICK capture: every
    box is judged by both stages and segmented, with masks and points that fit the scan.
    The hall holds no furniture, so the threshold is lowered until boxes come: at the
    default 0 the height gate leaves none."""
    scan = real_data / "3dtk" / "scan000.3d"
    assert main(["detect", str(model), str(scan), "--json", "--threshold", "-5"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["image_size"] == [226, 360]  # (n_rot, n_beam): columns, rows
    assert result["detections"]
    for d in result["detections"]:
        assert d["stage"] in ("vote", "reclassified")
        assert d["mask"]["size"] == [360, 226]
        assert sum(d["mask"]["counts"]) == 360 * 226
        assert sum(d["mask"]["counts"][1::2]) == d["points"]
        # A box keeps its class's size at the border, so it may reach past the image,
        # but it overlaps it.
        x0, y0, x1, y1 = d["box"]
        assert x0 < x1 and y0 < y1 and x0 < 226 and x1 > 0 and y0 < 360 and y1 > 0
