"""Detectors, detection and jobs over HTTP: a detector trained by ``scandet train`` is
uploaded, run in the worker pool on stored scans, and gives what ``scandet detect``
gives on the same files."""

from __future__ import annotations

import io
import json
import zipfile
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.cli import main
from app.main import create_app
from app.settings import with_service_defaults
from app.tables import JobRow
from models.detection.artifact import npz_bytes
from models.detection.detector import PEAK_THRESHOLD, SCORE_SIGMA
from workers.detectors import DetectionOptions, detect_files

OCTET = {"Content-Type": "application/octet-stream"}


def upload_detector(client: TestClient, model, name: str = "small") -> dict:
    response = client.post(
        f"/v1/detectors/{name}/versions", content=model.read_bytes(), headers=OCTET
    )
    assert response.status_code == 201, response.text
    return response.json()


def upload_scan(client: TestClient, path) -> str:
    response = client.post("/v1/scans", content=path.read_bytes(), headers=OCTET)
    assert response.status_code == 201, response.text
    return response.json()["id"]


def test_detection_in_the_pool_equals_the_command_line(client, model, dataset):
    scan = dataset / "scan0009.npz"
    detector = upload_detector(client, model)
    assert detector["reference"] == "small:1" and detector["two_stage"]
    assert detector["classes"] == ["chair", "monitor", "desk", "sofa"]
    scan_id = upload_scan(client, scan)

    response = client.post(f"/v1/scans/{scan_id}/detections", params={"detector": "small"})
    assert response.status_code == 201, response.text
    result = response.json()
    expected = detect_files(model, [scan])[0]
    assert result["detector"] == "small:1" and result["scan_id"] == scan_id
    assert result["image_size"] == expected["image_size"]
    assert result["detections"] == expected["detections"] and result["detections"]
    assert set(result["timings_ms"]) == {"image", "detect", "segment"}

    listed = client.get(response.headers["Location"]).json()
    assert listed["count"] == 1 and listed["data"] == [result]


def test_request_options_change_the_run_and_are_recorded(client, model, dataset):
    """The query's options run as ``scandet detect``'s flags do, and the stored result
    says what ran. A higher peak threshold keeps exactly the voting detections above it
    (NMS is greedy by score, so no survivor's suppressor is cut)."""
    scan = dataset / "scan0010.npz"
    upload_detector(client, model)
    scan_id = upload_scan(client, scan)
    url = f"/v1/scans/{scan_id}/detections"

    default = client.post(url, params={"detector": "small"}).json()
    assert default["settings"] == {
        "threshold": PEAK_THRESHOLD,
        "max_detections": 3000,
        "score_sigma": SCORE_SIGMA,
        "mirror_average": False,
        "gates": ["range", "height"],
        "reclassify": True,
        "calibrated": False,
        "keep_rejected": False,
    }
    votes_params = {"detector": "small", "reclassify": "false"}
    votes = client.post(url, params=votes_params).json()
    assert votes["settings"]["reclassify"] is False
    assert all(d["stage"] == "vote" for d in votes["detections"])
    cut = float(np.median([d["score"] for d in votes["detections"]]))
    high = client.post(url, params={**votes_params, "threshold": cut}).json()
    assert high["settings"]["threshold"] == cut
    assert high["detections"] == [d for d in votes["detections"] if d["score"] > cut]
    assert 0 < len(high["detections"]) < len(votes["detections"])

    capped = client.post(url, params={**votes_params, "max_detections": 2}).json()
    assert capped["settings"]["max_detections"] == 2
    assert capped["detections"] == votes["detections"][:2]  # the best two by voting score
    refused = client.post(url, params={**votes_params, "max_detections": 0})
    assert refused.status_code == 422 and "max_detections" in json.dumps(refused.json())

    params = {"detector": "small", "skip_gate": ["height", "range"], "calibrated": "false"}
    ungated = client.post(url, params=params).json()
    options = DetectionOptions(calibrated=False, skip_gates=("range", "height"))
    assert ungated["detections"] == detect_files(model, [scan], options=options)[0]["detections"]
    assert ungated["settings"]["gates"] == []
    kept = client.post(url, params={"detector": "small", "keep_rejected": "true"}).json()
    assert kept["settings"]["keep_rejected"] is True
    n = len(default["detections"])
    assert kept["detections"][:n] == default["detections"]
    assert {d["stage"] for d in kept["detections"][n:]} == {"rejected"}
    listed = client.get(url).json()["data"]
    assert [r["settings"] for r in listed] == [
        r["settings"] for r in (default, votes, high, capped, ungated, kept)
    ]


def test_a_calibrated_detector_ranks_by_the_voting_score_when_asked(
    client, dataset, small_args, tmp_path
):
    path = tmp_path / "calibrated.npz"
    argv = ["train", str(dataset), "--out", str(path), "--quiet", "--calibrate", *small_args]
    assert main(argv) == 0
    upload_detector(client, path, "calibrated")
    scan = (dataset / "scan0010.npz").read_bytes()
    results = {
        calibrated: client.post(
            "/v1/detect",
            params={"detector": "calibrated", "calibrated": calibrated, "reclassify": "false"},
            content=scan,
            headers=OCTET,
        ).json()
        for calibrated in ("true", "false")
    }
    assert results["true"]["settings"]["calibrated"] is True
    assert results["false"]["settings"]["calibrated"] is False
    ranked = results["true"]["detections"]
    assert ranked and all(d["vote_score"] is not None for d in ranked)
    # The same detections; uncalibrated, each scores its voting score.
    assert sorted((d["label"], d["box"], d["vote_score"]) for d in ranked) == sorted(
        (d["label"], d["box"], d["score"]) for d in results["false"]["detections"]
    )


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"threshold": "nan"}, "threshold"),
        ({"threshold": "inf"}, "threshold"),
        ({"threshold": "1e300"}, "threshold"),
        ({"threshold": "high"}, "threshold"),
        ({"skip_gate": "floor"}, "skip_gate"),
        ({"reclassify": "perhaps"}, "reclassify"),
    ],
)
def test_bad_request_options_are_refused_and_nothing_is_stored(
    client, model, dataset, params, field
):
    upload_detector(client, model)
    scan_id = upload_scan(client, dataset / "scan0010.npz")
    response = client.post(
        f"/v1/scans/{scan_id}/detections", params={"detector": "small", **params}
    )
    assert response.status_code == 422, response.text
    assert field in json.dumps(response.json()["detail"])
    assert client.get(f"/v1/scans/{scan_id}/detections").json()["count"] == 0


def test_start_up_removes_only_the_files_no_version_refers_to(make_client, settings, model):
    client = make_client()
    first = upload_detector(client, model, "small")
    upload_detector(client, model, "same-bytes")  # two versions, one stored file
    kept = sorted(p.name for p in settings.detector_dir.iterdir())
    assert len(kept) == 2 and {n.split(".")[1] for n in kept} == {"npz", "json"}
    orphans = [settings.detector_dir / f"{'ab' * 32}{suffix}" for suffix in (".npz", ".json")]
    for path in orphans:
        path.write_bytes(b"a model nobody registered")
    (settings.detector_dir / "notes.txt").write_text("not a model file")
    make_client()  # the next start
    assert sorted(p.name for p in settings.detector_dir.iterdir()) == sorted([*kept, "notes.txt"])
    assert client.get(f"/v1/detectors/small/versions/{first['version']}").status_code == 200


def test_detect_uploads_the_scan_then_detects(client, model, dataset):
    upload_detector(client, model)
    scan = dataset / "scan0010.npz"
    response = client.post(
        "/v1/detect", params={"detector": "small:1"}, content=scan.read_bytes(), headers=OCTET
    )
    assert response.status_code == 201, response.text
    result = response.json()
    assert client.get(f"/v1/scans/{result['scan_id']}").status_code == 200
    assert result["detections"] == detect_files(model, [scan])[0]["detections"]


def test_a_ba_and_depth_detector_detects_over_http(client, dataset, small_args, tmp_path):
    model = tmp_path / "both.npz"
    argv = ["train", str(dataset), "--out", str(model), "--quiet", *small_args]
    assert main([*argv, "--image", "bearing_angle+depth", "--no-reclassify"]) == 0
    registered = upload_detector(client, model, "both")
    assert registered["image_kind"] == "bearing_angle+depth"
    scan = dataset / "scan0010.npz"
    response = client.post(
        "/v1/detect", params={"detector": "both:1"}, content=scan.read_bytes(), headers=OCTET
    )
    assert response.status_code == 201, response.text
    result, expected = response.json(), detect_files(model, [scan])[0]
    assert result["detections"] == expected["detections"] and result["detections"]
    # [width, height]: the ranges are (rotation steps = columns, beams = rows).
    assert result["image_size"] == expected["image_size"] == list(np.load(scan)["range"].shape)


def test_versions_count_up_and_are_listed(client, model):
    first, second = upload_detector(client, model), upload_detector(client, model)
    assert (first["version"], second["version"]) == (1, 2)
    listed = client.get("/v1/detectors").json()
    assert [d["reference"] for d in listed["data"]] == ["small:1", "small:2"]
    assert client.get("/v1/detectors/small/versions/2").json() == second
    missing = client.get("/v1/detectors/small/versions/3")
    assert missing.status_code == 404 and missing.json() == {"detail": "no detector small:3"}


def _rewritten(model, drop: str) -> bytes:
    """The detector archive without its member ``drop``."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(model) as source, zipfile.ZipFile(buffer, "w") as target:
        for info in source.infolist():
            if info.filename != drop:
                target.writestr(info, source.read(info))
    return buffer.getvalue()


def _with_detection(model, **changes) -> bytes:
    """The detector archive with its detection settings changed."""
    with np.load(model) as archive:
        arrays = {name: archive[name] for name in archive.files}
    metadata = json.loads(str(arrays.pop("metadata")))
    metadata["detection"].update(changes)
    return npz_bytes({**arrays, "metadata": np.array(json.dumps(metadata, sort_keys=True))})


@pytest.mark.parametrize(
    ("make_body", "message"),
    [
        (lambda model, scan: b"not a zip at all", "the upload is not a detector archive (.npz)"),
        (
            lambda model, scan: _with_detection(model, mirror_average="yes"),
            "the upload: invalid detector: mirror_average must be true or false, got 'yes'",
        ),
        (lambda model, scan: scan, "the upload: not a detector archive (no metadata)"),
        (
            lambda model, scan: _rewritten(model, "label_levels.npy"),
            "the upload: incomplete detector (KeyError('label_levels'))",
        ),
    ],
)
def test_bad_detector_uploads_are_refused_and_nothing_is_kept(
    client, settings, model, scan_bytes, make_body, message
):
    body = make_body(model, scan_bytes)
    response = client.post("/v1/detectors/small/versions", content=body, headers=OCTET)
    assert response.status_code == 422
    assert response.json()["detail"].startswith(message)
    assert client.get("/v1/detectors").json()["count"] == 0
    assert list(settings.detector_dir.iterdir()) == []


def _with_metadata(model, change) -> bytes:
    """The detector archive with its metadata document replaced by ``change(metadata)``."""
    with np.load(model, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in archive.files}
    arrays["metadata"] = np.array(json.dumps(change(json.loads(str(arrays["metadata"])))))
    return npz_bytes(arrays)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda meta: [1], "metadata is not a JSON object"),
        (lambda meta: {**meta, "image_kind": "thermal"}, "detects on 'thermal' images"),
        (lambda meta: {**meta, "classes": "chair"}, "the upload: classes must be a list of names"),
    ],
)
def test_uploads_with_bad_metadata_are_refused(client, model, change, message):
    body = _with_metadata(model, change)
    response = client.post("/v1/detectors/small/versions", content=body, headers=OCTET)
    assert response.status_code == 422, response.text
    assert message in response.json()["detail"]


def test_a_detector_that_expands_too_far_is_refused_unread(make_client, model):
    client = make_client(max_uncompressed_bytes=1000)
    response = client.post(
        "/v1/detectors/small/versions", content=model.read_bytes(), headers=OCTET
    )
    assert response.status_code == 422
    assert "over the limit of 1000 (SCANDET_MAX_UNCOMPRESSED_BYTES)" in response.json()["detail"]


def test_unknown_scans_detectors_and_bad_references(client, model, dataset):
    upload_detector(client, model)
    scan_id = upload_scan(client, dataset / "scan0009.npz")
    unknown_scan = client.post(f"/v1/scans/{'0' * 64}/detections", params={"detector": "small"})
    assert unknown_scan.status_code == 404
    assert unknown_scan.json() == {"detail": f"no scan with id {'0' * 64}"}
    for reference in ("nope", "small:7"):
        response = client.post(f"/v1/scans/{scan_id}/detections", params={"detector": reference})
        assert response.status_code == 404 and response.json() == {
            "detail": f"no detector {reference}"
        }
    for reference in ("Small", "small:0", "small:-x", "small:1a", ""):
        response = client.post(f"/v1/scans/{scan_id}/detections", params={"detector": reference})
        assert response.status_code == 422, reference
    # No default detector and no start-up training: a plain 404.
    response = client.post(f"/v1/scans/{scan_id}/detections")
    assert response.status_code == 404 and response.json() == {"detail": "no detector default"}


def test_concurrent_detections_are_all_stored(client, model, dataset):
    upload_detector(client, model)
    scan_id = upload_scan(client, dataset / "scan0009.npz")

    def detect(_):
        return client.post(f"/v1/scans/{scan_id}/detections", params={"detector": "small"})

    with ThreadPoolExecutor(3) as pool:
        responses = list(pool.map(detect, range(3)))
    assert [r.status_code for r in responses] == [201] * 3, [r.text for r in responses]
    listed = client.get(f"/v1/scans/{scan_id}/detections").json()
    assert listed["count"] == 3
    assert len({json.dumps(r["detections"]) for r in listed["data"]}) == 1


def test_detect_keeps_the_scan_when_the_detector_is_unknown(client, dataset):
    scan = (dataset / "scan0009.npz").read_bytes()
    response = client.post("/v1/detect", params={"detector": "nope"}, content=scan, headers=OCTET)
    assert response.status_code == 404
    assert client.get("/v1/scans").json()["count"] == 1


def test_a_damaged_scan_blob_is_a_500_not_a_result(client, settings, model, dataset):
    upload_detector(client, model)
    scan_id = upload_scan(client, dataset / "scan0009.npz")
    blob = settings.blob_dir / scan_id[:2] / scan_id[2:]
    blob.write_bytes(blob.read_bytes()[:-10])
    response = client.post(f"/v1/scans/{scan_id}/detections", params={"detector": "small"})
    assert response.status_code == 500
    assert response.json()["detail"].endswith("cannot be read")
    assert client.get(f"/v1/scans/{scan_id}/detections").json()["count"] == 0


def test_detection_past_its_timeout_is_a_504(make_client, model, dataset):
    client = make_client(detect_timeout_s=0.001)
    upload_detector(client, model)
    scan_id = upload_scan(client, dataset / "scan0009.npz")
    response = client.post(f"/v1/scans/{scan_id}/detections", params={"detector": "small"})
    assert response.status_code == 504
    assert "took longer than 0.001 s" in response.json()["detail"]


def test_first_start_trains_the_default_detector(
    wait_for_job, make_client, small_training, dataset
):
    client = make_client(
        bootstrap_detector=True, bootstrap_scenes=12, bootstrap_training=small_training
    )
    (job,) = client.get("/v1/jobs").json()["data"]
    assert job["kind"] == "bootstrap-default-detector" and job["status"] == "running"
    assert job["params"]["training"] == with_service_defaults(small_training)
    assert job["params"]["difficult"] == 0.5
    early = client.post(
        "/v1/detect", content=(dataset / "scan0011.npz").read_bytes(), headers=OCTET
    )
    assert early.status_code == 503 and early.headers["Retry-After"] == "60"
    assert early.json()["detail"].startswith(
        f"the default detector is being trained (job {job['id']}"
    )

    job = wait_for_job(client, job["id"])
    assert job["status"] == "succeeded", job["error"]
    (detector,) = client.get("/v1/detectors").json()["data"]
    assert detector["reference"] == "default:1" and detector["job_id"] == job["id"]
    assert detector["metadata"]["n_rounds"] == small_training["n_rounds"]
    assert detector["metadata"]["image_kind"] == "bearing_angle+depth+height"
    assert detector["metadata"]["n_probes"] > 0
    assert detector["metadata"]["detection"]["mirror_average"] is True
    assert detector["metadata"]["training"]["mirror_scans"] is True
    assert detector["npz_sha256"] == job["result"]["npz_sha256"]
    response = client.post(
        "/v1/detect", content=(dataset / "scan0011.npz").read_bytes(), headers=OCTET
    )
    assert response.status_code == 201 and response.json()["detector"] == "default:1"
    # The service's defaults: calibrated, both stages; and it finds something.
    result = response.json()
    assert result["settings"]["calibrated"] is True and result["settings"]["reclassify"] is True
    assert result["settings"]["mirror_average"] is True
    assert result["detections"], "the default detector found nothing on a training-like scan"
    # Trained on a dataset of its own whose objects less than half in view are flagged.
    folder = client.app.state.settings.data_dir / "datasets" / "dut3d-seed0-n12-difficult0.5"
    assert json.loads((folder / "dataset.json").read_text())["options"] == {"difficult": 0.5}


def test_a_job_cut_off_by_a_stop_is_marked_failed_at_the_next_start(make_settings, pool):
    settings = make_settings()
    with TestClient(create_app(settings, pool=pool)) as client:
        with client.app.state.session_factory() as session:
            session.add(
                JobRow(id="a" * 32, kind="bootstrap-default-detector", status="running", params={})
            )
            session.commit()
    with TestClient(create_app(settings, pool=pool)) as client:
        job = client.get(f"/v1/jobs/{'a' * 32}").json()
    assert job["status"] == "failed"
    assert job["error"] == "interrupted: the service stopped while it ran"
    assert job["finished_at"] is not None


def test_a_failed_default_training_is_reported_on_detection(wait_for_job, make_client, dataset):
    # A value JointBoost refuses: the job fails in the worker.
    client = make_client(
        bootstrap_detector=True, bootstrap_scenes=2, bootstrap_training={"search": "sideways"}
    )
    (job,) = client.get("/v1/jobs").json()["data"]
    job = wait_for_job(client, job["id"])
    assert job["status"] == "failed" and "sideways" in job["error"]
    response = client.post(
        "/v1/detect", content=(dataset / "scan0011.npz").read_bytes(), headers=OCTET
    )
    assert response.status_code == 503
    assert response.json()["detail"].startswith(
        f"training the default detector failed (job {job['id']})"
    )
    assert "Retry-After" not in response.headers


def test_listing_jobs_pages_newest_first(make_settings, pool):
    settings = make_settings()
    start = datetime(2026, 1, 1, tzinfo=UTC)
    with TestClient(create_app(settings, pool=pool)) as client:
        with client.app.state.session_factory() as session:
            for i in range(3):
                created = start + timedelta(minutes=i)
                session.add(
                    JobRow(
                        id=f"{i:032x}", kind="k", status="succeeded", params={}, created_at=created
                    )
                )
            session.commit()
        first = client.get("/v1/jobs", params={"limit": 2}).json()
        rest = client.get("/v1/jobs", params={"limit": 2, "offset": 2}).json()
    assert first["count"] == rest["count"] == 3
    assert [job["id"] for job in first["data"] + rest["data"]] == [f"{i:032x}" for i in (2, 1, 0)]


def test_aliases_point_at_versions_and_move(client, model, dataset):
    upload_detector(client, model)
    upload_detector(client, model)
    scan_id = upload_scan(client, dataset / "scan0009.npz")
    created = client.put("/v1/detectors/small/aliases/production", json={"version": 1})
    assert created.status_code == 201 and created.json()["version"] == 1

    def detector_used(reference: str) -> str:
        response = client.post(f"/v1/scans/{scan_id}/detections", params={"detector": reference})
        assert response.status_code == 201, response.text
        return response.json()["detector"]

    assert detector_used("small:production") == "small:1"
    assert detector_used("small") == "small:2"
    moved = client.put("/v1/detectors/small/aliases/production", json={"version": 2})
    assert moved.status_code == 200
    assert detector_used("small:production") == "small:2"
    listed = client.get("/v1/detectors/small/aliases").json()
    assert [(a["alias"], a["version"]) for a in listed["data"]] == [("production", 2)]

    missing = client.put("/v1/detectors/small/aliases/staging", json={"version": 9})
    assert missing.status_code == 404 and missing.json() == {"detail": "no detector small:9"}
    unknown = client.post(f"/v1/scans/{scan_id}/detections", params={"detector": "small:staging"})
    assert unknown.status_code == 404
    assert unknown.json() == {"detail": "no alias staging of detector small"}
    assert client.put("/v1/detectors/small/aliases/9lives", json={"version": 1}).status_code == 422


def test_concurrent_uploads_get_distinct_versions(client, model):
    data = model.read_bytes()

    def upload(_):
        return client.post("/v1/detectors/small/versions", content=data, headers=OCTET)

    with ThreadPoolExecutor(4) as pool:
        responses = list(pool.map(upload, range(4)))
    assert [r.status_code for r in responses] == [201] * 4, [r.text for r in responses]
    assert sorted(r.json()["version"] for r in responses) == [1, 2, 3, 4]
