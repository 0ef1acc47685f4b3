"""RGB-D frames over HTTP (paper 001): segmentation and recognition in the worker pool
give what ``scandet segment`` and ``scandet recognize`` give on the same files;
recognizers share the detector registry, and each kind is refused where the other
belongs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from models.sim.rgbd_dataset import fusion_sample

OCTET = {"Content-Type": "application/octet-stream"}
#: Objects 0 (chair), 3 (cabinet) and 5 (sofa), views 0 and 1, two frames each.
TRAINING_SAMPLES = (0, 1, 18, 19, 30, 31)
HELD_OUT_SAMPLE = 6  # object 1, a chair, view 0


def _write_sample(folder: Path, index: int) -> list[str]:
    sample = fusion_sample(0, index, frames_per_view=2)
    for name, data in sample.files.items():
        if "/" not in name:
            (folder / name).write_bytes(data)
    return sorted(n[: -len(".depth.png")] for n in sample.files if n.endswith(".depth.png"))


@pytest.fixture(scope="module")
def frames(tmp_path_factory) -> dict:
    """A recognizer trained by ``scandet train-recognizer`` on 12 frames, and two held-out
    frame stems."""
    folder = tmp_path_factory.mktemp("frames")
    names = [n for index in TRAINING_SAMPLES for n in _write_sample(folder, index)]
    (folder / "train.txt").write_text("\n".join(names) + "\n")
    held_out = _write_sample(folder, HELD_OUT_SAMPLE)
    model = folder / "recognizer.npz"
    argv = ["train-recognizer", str(folder), "--out", str(model), "--quiet"]
    assert main([*argv, "--words", "10", "--pairs", "5000"]) == 0
    return {"model": model, "stems": [folder / n for n in held_out]}


def _parts(stem: Path, drop: tuple[str, ...] = ()) -> dict:
    files = {
        "color": f"{stem}.color.png",
        "depth": f"{stem}.depth.png",
        "intrinsics": f"{stem}.intrinsics.json",
        "pose": f"{stem}.pose.json",
    }
    return {
        part: (Path(path).name, Path(path).read_bytes())
        for part, path in files.items()
        if part not in drop
    }


def _upload_recognizer(client, model: Path, name: str = "fusion") -> dict:
    response = client.post(
        f"/v1/detectors/{name}/versions", content=model.read_bytes(), headers=OCTET
    )
    assert response.status_code == 201, response.text
    return response.json()


def test_segmentation_equals_the_command_line(client, frames, capsys):
    stem = frames["stems"][0]
    response = client.post("/v1/frames/segmentations", files=_parts(stem))
    assert response.status_code == 200, response.text
    assert main(["segment", str(stem), "--json"]) == 0
    expected = json.loads(capsys.readouterr().out)
    result = response.json()
    assert result["hypotheses"] == expected["hypotheses"] and result["hypotheses"]
    assert result["floor_plane"] == expected["floor_plane"]


def test_recognition_equals_the_command_line(client, frames, capsys):
    registered = _upload_recognizer(client, frames["model"])
    assert registered["kind"] == "recognizer" and registered["image_kind"] == "rgbd"
    assert registered["classes"] == ["cabinet", "chair", "sofa"]
    for stem in frames["stems"]:
        response = client.post(
            "/v1/frames/recognitions", params={"recognizer": "fusion"}, files=_parts(stem)
        )
        assert response.status_code == 200, response.text
        assert main(["recognize", str(frames["model"]), str(stem), "--json"]) == 0
        expected = json.loads(capsys.readouterr().out)
        result = response.json()
        assert result["recognizer"] == "fusion:1"
        assert result["hypotheses"] == expected["hypotheses"] and result["hypotheses"]
    # The held-out chair: its segment is found and called a chair.
    labels = {h["label"] for h in result["hypotheses"]}
    assert "chair" in labels

    rejected = client.post(
        "/v1/frames/recognitions",
        params={"recognizer": "fusion:1", "threshold": 1},
        files=_parts(stem),
    )
    assert all(h["label"] is None for h in rejected.json()["hypotheses"])


def test_each_kind_is_refused_where_the_other_belongs(client, frames, model, dataset):
    _upload_recognizer(client, frames["model"])
    scan = (dataset / "scan0009.npz").read_bytes()
    response = client.post("/v1/detect", params={"detector": "fusion"}, content=scan, headers=OCTET)
    assert response.status_code == 422
    assert (
        response.json()["detail"]
        == "fusion:1 is a recognizer, not a detector; it runs on /v1/frames/recognitions"
    )
    client.post("/v1/detectors/small/versions", content=model.read_bytes(), headers=OCTET)
    response = client.post(
        "/v1/frames/recognitions", params={"recognizer": "small"}, files=_parts(frames["stems"][0])
    )
    assert response.status_code == 422
    assert (
        response.json()["detail"]
        == "small:1 is a detector, not a recognizer; it runs on /v1/detect"
    )
    kinds = {d["reference"]: d["kind"] for d in client.get("/v1/detectors").json()["data"]}
    assert kinds == {"fusion:1": "recognizer", "small:1": "detector"}


def test_bad_frames_are_refused_naming_the_part(client, frames):
    stem = frames["stems"][0]
    _upload_recognizer(client, frames["model"])

    def refused(files, expected, status=422, path="/v1/frames/segmentations", **params):
        response = client.post(path, files=files, params=params)
        assert response.status_code == status, response.text
        assert expected in response.json()["detail"]

    refused(_parts(stem, drop=("pose",)), "missing or empty: pose")
    refused(
        {**_parts(stem), "depth": ("d.png", b"not a png")},
        "part 'depth': not a 16-bit single-channel PNG",
    )
    refused(
        {**_parts(stem), "intrinsics": ("i.json", b"{}")}, "part 'intrinsics': needs fx, fy, cx, cy"
    )
    refused(
        {**_parts(stem), "pose": ("p.json", b'{"height_m": "x"}')}, "part 'pose': needs height_m"
    )
    small = json.dumps(
        {"fx": 525, "fy": 525, "cx": 10, "cy": 10, "width": 20, "height": 20}
    ).encode()
    refused(
        {**_parts(stem), "intrinsics": ("i.json", small)}, "depth is 640x480, intrinsics say 20x20"
    )
    refused(
        {**_parts(stem), "color": ("c.png", b"junk")}, "part 'color': not a 640x480 colour image"
    )
    refused(
        _parts(stem, drop=("color",)),
        "fusion:1 describes colour (sift, hue): the upload needs a 'color' part",
        path="/v1/frames/recognitions",
        recognizer="fusion",
    )
    refused(
        _parts(stem),
        "no detector nope",
        status=404,
        path="/v1/frames/recognitions",
        recognizer="nope",
    )
    response = client.post("/v1/frames/segmentations", content=b"x", headers=OCTET)
    assert response.status_code == 415 and "multipart/form-data" in response.json()["detail"]


def test_float_depth_in_metres_gives_the_same_segments(client, frames):
    stem = frames["stems"][0]
    import cv2

    depth = cv2.imread(f"{stem}.depth.png", cv2.IMREAD_UNCHANGED).astype(np.float32) / 1000
    import io

    buffer = io.BytesIO()
    np.save(buffer, depth)
    png = client.post("/v1/frames/segmentations", files=_parts(stem)).json()
    npy = client.post(
        "/v1/frames/segmentations", files={**_parts(stem), "depth": ("d.npy", buffer.getvalue())}
    ).json()
    assert npy["hypotheses"] == png["hypotheses"]
