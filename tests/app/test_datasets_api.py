"""Datasets of annotated scans over HTTP, and the training and evaluation jobs on them:
the service trains and evaluates exactly what ``scandet train`` / ``evaluate`` give on
the same files."""

from __future__ import annotations

import json
import time

import cv2
import numpy as np
import pytest
from pydantic import ValidationError

from app.schemas import EvaluationCreate
from app.settings import with_service_defaults
from models.detection.artifact import sidecar_path
from workers.detectors import DetectionOptions, evaluate_detector

OCTET = {"Content-Type": "application/octet-stream"}


def fill_dataset(client, folder, name: str = "rooms") -> list[str]:
    """PUT every scan of the fixture folder as an item, split as its .txt files say."""
    splits = {
        item: split
        for split in ("train", "test")
        for item in (folder / f"{split}.txt").read_text().split()
    }
    assert client.put(f"/v1/datasets/{name}").status_code == 201
    for item, split in sorted(splits.items()):
        scan = client.post(
            "/v1/scans", content=(folder / f"{item}.npz").read_bytes(), headers=OCTET
        )
        body = {
            "scan_id": scan.json()["id"],
            "annotation": json.loads((folder / f"{item}.json").read_text()),
            "split": split,
        }
        response = client.put(f"/v1/datasets/{name}/items/{item}", json=body)
        assert response.status_code == 201, response.text
    return sorted(splits)


def test_a_dataset_counts_its_items_splits_and_labels(client, dataset):
    names = fill_dataset(client, dataset)
    assert client.put("/v1/datasets/rooms").status_code == 200  # exists
    summary = client.get("/v1/datasets/rooms").json()
    labels: dict[str, int] = {}
    for name in names:
        for shape in json.loads((dataset / f"{name}.json").read_text())["shapes"]:
            labels[shape["label"]] = labels.get(shape["label"], 0) + 1
    assert summary["items"] == 12 and summary["splits"] == {"train": 9, "test": 3}
    assert summary["labels"] == dict(sorted(labels.items()))
    item = client.get("/v1/datasets/rooms/items/scan0004").json()
    assert item["annotation"] == json.loads((dataset / "scan0004.json").read_text())
    assert item["split"] == "train"
    listed = client.get("/v1/datasets/rooms/items").json()
    assert [i["name"] for i in listed["data"]] == names and listed["data"][0]["annotation"] is None


@pytest.fixture
def one_scan(client, dataset):
    scan = client.post("/v1/scans", content=(dataset / "scan0000.npz").read_bytes(), headers=OCTET)
    annotation = json.loads((dataset / "scan0000.json").read_text())
    assert client.put("/v1/datasets/rooms").status_code == 201
    return scan.json()["id"], annotation


def _shape_changed(annotation, **change):
    return {**annotation, "shapes": [{**annotation["shapes"][0], **change}]}


def _shape_outside(annotation):
    shapes = [{**annotation["shapes"][0], "points": [[-5, 1], [20, 30]]}]
    return {**annotation, "shapes": shapes}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda scan, a: {"scan_id": "0" * 64, "annotation": a}, "scan_id: no scan with id"),
        (lambda scan, a: {"scan_id": scan, "annotation": {**a, "imageWidth": 7}}, "differs from"),
        (
            lambda scan, a: {"scan_id": scan, "annotation": _shape_outside(a)},
            "is outside the",
        ),
        (
            lambda scan, a: {"scan_id": scan, "annotation": {"imageHeight": 3}},
            "needs integer imageHeight, imageWidth and a shapes list",
        ),
        (
            lambda scan, a: {"scan_id": scan, "annotation": _shape_changed(a, description=7)},
            "description must be a string",
        ),
        (
            lambda scan, a: {
                "scan_id": scan,
                "annotation": _shape_changed(a, description="view=-2"),
            },
            "view=-2 is negative",
        ),
        (
            lambda scan, a: {
                "scan_id": scan,
                "annotation": _shape_changed(a, points=[[float("nan"), 1], [20, 30]]),
            },
            "points must be finite numbers",
        ),
        (
            lambda scan, a: {
                "scan_id": scan,
                "annotation": _shape_changed(a, flags={"difficult": "yes"}),
            },
            "flags.difficult must be true or false",
        ),
    ],
)
def test_bad_items_are_refused_and_nothing_is_kept(client, one_scan, change, message):
    # json.dumps writes NaN as the token NaN, as a careless client would.
    body = json.dumps(change(*one_scan))
    response = client.put(
        "/v1/datasets/rooms/items/scan0000",
        content=body,
        headers={"Content-Type": "application/json"},
    )
    assert response.status_code == 422
    assert message in response.json()["detail"]
    assert client.get("/v1/datasets/rooms").json()["items"] == 0


def test_bad_item_requests(client, one_scan):
    scan_id, annotation = one_scan
    body = {"scan_id": scan_id, "annotation": annotation}
    assert client.put("/v1/datasets/nope/items/a", json=body).status_code == 404
    assert client.put("/v1/datasets/rooms/items/.hidden", json=body).status_code == 422
    reserved = client.put("/v1/datasets/rooms/items/dataset", json=body)
    assert (
        reserved.status_code == 422
        and reserved.json()["detail"] == "item name 'dataset' is reserved"
    )
    bad_split = {**body, "split": "validation"}
    assert client.put("/v1/datasets/rooms/items/a", json=bad_split).status_code == 422
    assert client.get("/v1/datasets/rooms/items/a").status_code == 404
    # Replacing an item keeps one item.
    assert client.put("/v1/datasets/rooms/items/a", json=body).status_code == 201
    replaced = client.put("/v1/datasets/rooms/items/a", json={**body, "split": "test"})
    assert replaced.status_code == 200 and replaced.json()["split"] == "test"
    assert client.get("/v1/datasets/rooms").json()["splits"] == {"test": 1}


def test_training_on_a_dataset_equals_the_command_line(
    wait_for_job, client, dataset, model, small_training
):
    fill_dataset(client, dataset)
    # scandet train's recipe (model); the service's own defaults are BA, depth and
    # height with probes, shrinkage, calibration, mirror averaging and mirrored scans
    # (SERVICE_TRAINING_DEFAULTS).
    paper = {
        "image_kind": "bearing_angle",
        "learning_rate": 1.0,
        "calibrate": False,
        "mirror_average": False,
        "mirror_scans": False,
    }
    body = {"detector": "mine", "options": {**small_training, **paper}}
    response = client.post("/v1/datasets/rooms/trainings", json=body)
    assert response.status_code == 202, response.text
    job = wait_for_job(client, response.json()["id"])
    assert job["status"] == "succeeded", job["error"]
    assert job["kind"] == "train-detector" and job["result"]["detector"] == "mine:1"
    # The task's last progress report: the reclassifier of each of the four classes.
    assert job["progress"]["stage"] == "reclassifiers"
    assert job["progress"]["done"] == job["progress"]["total"] == 4
    detector = client.get("/v1/detectors/mine/versions/1").json()
    assert detector["metadata"]["training"]["dataset"]["names"] == 9  # the train split

    # The same arrays as `scandet train` on the fixture folder (model); the metadata
    # differs where it names the dataset's folder and files.
    stored = client.app.state.settings.detector_dir / f"{detector['npz_sha256']}.npz"
    with np.load(stored) as mine, np.load(model) as reference:
        assert sorted(mine.files) == sorted(reference.files)
        for name in mine.files:
            if name != "metadata":
                np.testing.assert_array_equal(mine[name], reference[name], err_msg=name)


def test_evaluation_of_a_detector_equals_the_command_line(
    wait_for_job, client, dataset, model, tmp_path
):
    fill_dataset(client, dataset)
    client.post("/v1/detectors/small/versions", content=model.read_bytes(), headers=OCTET)
    response = client.post("/v1/evaluations", json={"detector": "small", "dataset": "rooms"})
    assert response.status_code == 202, response.text
    job = wait_for_job(client, response.json()["id"])
    assert job["status"] == "succeeded", job["error"]
    assert job["progress"]["stage"] == "detecting"
    assert job["progress"]["done"] == job["progress"]["total"] == 3  # the test split
    evaluation = client.get(f"/v1/evaluations/{job['result']['evaluation_id']}").json()

    expected = evaluate_detector(model, dataset, tmp_path / "cli")
    assert evaluation["detector"] == "small:1" and evaluation["split"] == "test"
    assert evaluation["map"] == job["result"]["map"] == expected["map"]
    assert evaluation["report"]["classes"] == expected["classes"]
    assert evaluation["plots"] == ["pr.png"]
    png = client.get(f"/v1/evaluations/{evaluation['id']}/plots/pr.png")
    assert png.headers["content-type"] == "image/png"
    image = cv2.imdecode(np.frombuffer(png.content, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None and image.shape[0] > 100
    assert client.get(f"/v1/evaluations/{evaluation['id']}/plots/roc.png").status_code == 404
    listed = client.get("/v1/evaluations").json()
    assert listed["count"] == 1 and listed["data"][0]["report"] is None


def test_an_evaluation_runs_with_the_requests_options(
    wait_for_job, client, dataset, model, tmp_path
):
    fill_dataset(client, dataset)
    client.post("/v1/detectors/small/versions", content=model.read_bytes(), headers=OCTET)
    body = {"detector": "small", "dataset": "rooms", "threshold": -1.0, "reclassify": False}
    body["skip_gates"] = ["height"]
    job = wait_for_job(client, client.post("/v1/evaluations", json=body).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    assert job["params"]["options"] == {
        "threshold": -1.0,
        "reclassify": False,
        "calibrated": True,
        "skip_gates": ["height"],
        "keep_rejected": False,
        "max_detections": None,
    }
    report = client.get(f"/v1/evaluations/{job['result']['evaluation_id']}").json()["report"]
    options = DetectionOptions(threshold=-1.0, reclassify=False, skip_gates=("height",))
    expected = evaluate_detector(model, dataset, tmp_path / "cli", options=options)
    default = evaluate_detector(model, dataset, tmp_path / "default")
    assert report["classes"] == expected["classes"] != default["classes"]
    assert report["gates"] == ["range"] and report["protocol"]["threshold"] == -1.0
    assert report["protocol"]["reclassify"] is False
    assert report["detections_per_image"] > default["detections_per_image"]
    # The gated crops, through the same job: the CLI's report.
    body = {**body, "protocol": "cropped_gated"}
    del body["threshold"]
    job = wait_for_job(client, client.post("/v1/evaluations", json=body).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    report = client.get(f"/v1/evaluations/{job['result']['evaluation_id']}").json()["report"]
    options = DetectionOptions(reclassify=False, skip_gates=("height",))
    expected = evaluate_detector(
        model, dataset, tmp_path / "crops", protocol="cropped_gated", options=options
    )
    assert report["classes"] == expected["classes"]
    assert report["protocol"]["name"] == "cropped_gated" and report["gates"] == ["range"]


def test_bad_job_requests_are_refused(client, dataset, model, one_scan):
    client.post("/v1/detectors/small/versions", content=model.read_bytes(), headers=OCTET)
    bogus = client.post("/v1/datasets/rooms/trainings", json={"detector": "m", "options": {"x": 1}})
    assert bogus.status_code == 422
    assert bogus.json()["detail"] == "options: unknown training options ['x']"
    body = {"detector": "m", "options": {"image_kind": "rgb"}}
    bogus = client.post("/v1/datasets/rooms/trainings", json=body)
    assert bogus.status_code == 422 and "image_kind must be one of" in bogus.json()["detail"]
    for options, message in (
        ({"image_kind": "bearing_angle", "probes": True}, "probes read depth or height"),
        ({"image_kind": "bearing_angle+depth+height", "probes": False}, "there for probes"),
    ):
        bogus = client.post(
            "/v1/datasets/rooms/trainings", json={"detector": "m", "options": options}
        )
        assert bogus.status_code == 422 and message in bogus.json()["detail"]
    empty = client.post("/v1/datasets/rooms/trainings", json={"detector": "m"})
    assert empty.status_code == 422 and empty.json()["detail"] == "dataset rooms has no items"
    scan_id, annotation = one_scan
    client.put("/v1/datasets/rooms/items/a", json={"scan_id": scan_id, "annotation": annotation})
    for body, status, detail in [
        ({"detector": "nope", "dataset": "rooms"}, 404, "no detector nope"),
        ({"detector": "small", "dataset": "nope"}, 404, "no dataset nope"),
        (
            {"detector": "small", "dataset": "rooms", "split": "test"},
            422,
            "split: dataset rooms has no test items",
        ),
    ]:
        response = client.post("/v1/evaluations", json=body)
        assert response.status_code == status and response.json()["detail"] == detail
    bad_protocol = {"detector": "small", "dataset": "rooms", "protocol": "sideways"}
    assert client.post("/v1/evaluations", json=bad_protocol).status_code == 422
    for text, field in [
        ('{"detector": "small", "dataset": "rooms", "threshold": NaN}', "threshold"),
        ('{"detector": "small", "dataset": "rooms", "skip_gates": ["floor"]}', "skip_gates"),
        (
            '{"detector": "small", "dataset": "rooms", "protocol": "cropped", '
            '"keep_rejected": true}',
            "keep_rejected with the cropped protocol needs a threshold",
        ),
    ]:
        response = client.post(
            "/v1/evaluations", content=text, headers={"Content-Type": "application/json"}
        )
        assert response.status_code == 422 and field in json.dumps(response.json()["detail"])
    assert client.get("/v1/jobs").json()["count"] == 0


def test_a_cancelled_training_ends_failed_and_registers_nothing(
    make_client, settings, dataset, small_training
):
    client = make_client()
    fill_dataset(client, dataset)
    job = client.post(
        "/v1/datasets/rooms/trainings", json={"detector": "mine", "options": small_training}
    ).json()
    assert job["params"]["options"] == with_service_defaults(small_training)
    cancelled = client.post(f"/v1/jobs/{job['id']}/cancel")
    assert cancelled.status_code == 200, cancelled.text
    assert cancelled.json()["status"] == "failed"
    assert cancelled.json()["error"] == "cancelled: a client cancelled it"
    again = client.post(f"/v1/jobs/{job['id']}/cancel")
    assert again.status_code == 409
    assert again.json() == {"detail": f"job {job['id']} has already finished (failed)"}
    assert client.post(f"/v1/jobs/{'f' * 32}/cancel").status_code == 404
    assert client.get("/v1/detectors").json()["count"] == 0
    # Its task runs on (Dask cannot stop it) and stores a file no version refers to; the
    # next start removes it, and nothing else.
    stored = settings.detector_dir
    deadline = time.monotonic() + 300
    while not list(stored.glob("?" * 64 + ".json")) and time.monotonic() < deadline:
        time.sleep(0.5)  # the sidecar is moved into place last
    (orphan,) = stored.glob("?" * 64 + ".npz")
    (stored / "notes.txt").write_text("not a model")
    make_client()
    assert not orphan.exists() and not sidecar_path(orphan).exists()
    assert sorted(p.name for p in stored.iterdir()) == ["notes.txt"]


def test_json_bodies_over_the_limit_are_413_declared_or_streamed(make_client, dataset):
    client = make_client(max_json_bytes=2000)
    assert client.put("/v1/datasets/rooms").status_code == 201
    annotation = json.loads((dataset / "scan0000.json").read_text())
    body = json.dumps({"scan_id": "0" * 64, "annotation": annotation, "pad": "x" * 3000})
    headers = {"Content-Type": "application/json"}
    declared = client.put("/v1/datasets/rooms/items/a", content=body, headers=headers)
    assert declared.status_code == 413
    assert declared.json() == {"detail": "JSON body is larger than the limit of 2000 bytes"}

    def chunks():  # no Content-Length: the body is counted as it streams
        for start in range(0, len(body), 500):
            yield body[start : start + 500].encode()

    streamed = client.put("/v1/datasets/rooms/items/a", content=chunks(), headers=headers)
    assert streamed.status_code == 413 and streamed.json() == declared.json()
    small = client.put("/v1/datasets/rooms/items/a", json={"scan_id": "0" * 64, "annotation": {}})
    assert small.status_code == 422  # under the limit: read and judged


def test_a_multiview_detector_trained_and_evaluated_over_http(
    wait_for_job, client, dataset, small_training
):
    fill_dataset(client, dataset)
    options = {**small_training, "classes": ["chair"], "n_views": 2, "use_range": False}
    training = client.post(
        "/v1/datasets/rooms/trainings", json={"detector": "chairs", "options": options}
    )
    job = wait_for_job(client, training.json()["id"])
    assert job["status"] == "succeeded", job["error"]
    detector = client.get("/v1/detectors/chairs/versions/1").json()
    assert detector["classes"] == ["chair"] and detector["n_views"] == 2
    evaluation = client.post("/v1/evaluations", json={"detector": "chairs:1", "dataset": "rooms"})
    job = wait_for_job(client, evaluation.json()["id"])
    assert job["status"] == "succeeded", job["error"]
    stored = client.get(f"/v1/evaluations/{job['result']['evaluation_id']}").json()
    assert stored["plots"] == ["pr.png", "pr_views.png"]
    assert set(stored["report"]["classes"]) == {"chair"}
    assert client.get(f"/v1/evaluations/{stored['id']}/plots/pr_views.png").status_code == 200


def test_a_dataset_counts_its_own_views(client, one_scan):
    scan_id, annotation = one_scan  # "rooms" exists with DUT-3-D's 12 views
    assert client.get("/v1/datasets/rooms").json()["n_views"] == 12
    conflict = client.put("/v1/datasets/rooms", json={"n_views": 4})
    assert conflict.status_code == 409
    assert conflict.json() == {"detail": "dataset rooms exists with n_views=12"}
    created = client.put("/v1/datasets/four", json={"n_views": 4})
    assert created.status_code == 201 and created.json()["n_views"] == 4
    body = {"scan_id": scan_id, "annotation": _shape_changed(annotation, description="view=5")}
    response = client.put("/v1/datasets/four/items/a", json=body)
    assert response.status_code == 422
    assert "has view=5; dataset four counts 4 views (0..3)" in response.json()["detail"]
    body["annotation"] = _shape_changed(annotation, description="view=3")
    assert client.put("/v1/datasets/four/items/a", json=body).status_code == 201


def test_keep_rejected_needs_a_threshold_only_where_it_ranks_below_one():
    """Cropped scores every peak unless given a threshold; without the second stage
    nothing is rejected, so nothing needs one. The refusal names the field."""
    cropped = {"detector": "small", "dataset": "rooms", "protocol": "cropped"}
    EvaluationCreate(**cropped, keep_rejected=True, threshold=-5.0)
    EvaluationCreate(**cropped, keep_rejected=True, reclassify=False)
    EvaluationCreate(detector="small", dataset="rooms", keep_rejected=True)  # full
    with pytest.raises(ValidationError, match="max_detections"):
        EvaluationCreate(**cropped, max_detections=0)
    for protocol in ("cropped", "cropped_gated"):
        with pytest.raises(ValidationError) as refused:
            EvaluationCreate(**{**cropped, "protocol": protocol}, keep_rejected=True)
        (error,) = refused.value.errors()
        assert error["loc"] == ("keep_rejected",) and "needs a threshold" in error["msg"]
