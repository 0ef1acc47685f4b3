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
        assert response.status_code == 201, response.text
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
    assert rejected.json()["rejection_threshold"] == 1.0 and result["rejection_threshold"] == 0.5


def test_frames_and_their_recognitions_are_stored(client, frames, capsys):
    _upload_recognizer(client, frames["model"])
    stem = frames["stems"][1]
    first = client.post("/v1/frames", files=_parts(stem))
    again = client.post("/v1/frames", files=_parts(stem))
    assert (first.status_code, again.status_code) == (201, 200), first.text
    frame = first.json()
    assert again.json() == frame and first.headers["Location"].endswith(f"/v1/frames/{frame['id']}")
    assert (frame["width"], frame["height"]) == (640, 480)
    assert frame["parts"] == ["color", "depth", "intrinsics", "pose"]
    assert client.get(f"/v1/frames/{frame['id']}").json() == frame
    # Without the colour it is another frame.
    other = client.post("/v1/frames", files=_parts(stem, drop=("color",))).json()
    assert other["id"] != frame["id"] and other["parts"] == ["depth", "intrinsics", "pose"]

    stored = client.post(f"/v1/frames/{frame['id']}/recognitions", params={"recognizer": "fusion"})
    assert stored.status_code == 201, stored.text
    assert main(["recognize", str(frames["model"]), str(stem), "--json"]) == 0
    assert stored.json()["hypotheses"] == json.loads(capsys.readouterr().out)["hypotheses"]
    uploaded = client.post(
        "/v1/frames/recognitions", params={"recognizer": "fusion"}, files=_parts(stem)
    )
    assert uploaded.json()["frame_id"] == frame["id"]
    listed = client.get(stored.headers["Location"]).json()
    assert listed["count"] == 2 and listed["data"] == [stored.json(), uploaded.json()]

    missing = "0" * 64
    assert client.get(f"/v1/frames/{missing}").status_code == 404
    response = client.post(f"/v1/frames/{missing}/recognitions", params={"recognizer": "fusion"})
    assert (
        response.status_code == 404 and response.json()["detail"] == f"no frame with id {missing}"
    )
    assert client.get(f"/v1/frames/{missing}/recognitions").status_code == 404


def test_a_damaged_stored_frame_is_never_used(client, frames, settings):
    _upload_recognizer(client, frames["model"])
    frame = client.post("/v1/frames", files=_parts(frames["stems"][0])).json()
    import hashlib

    from app.blobstore import BlobStore

    depth = _parts(frames["stems"][0])["depth"][1]
    damaged = BlobStore(settings.blob_dir).path(hashlib.sha256(depth).hexdigest())
    damaged.write_bytes(b"x" + damaged.read_bytes()[1:])
    response = client.post(
        f"/v1/frames/{frame['id']}/recognitions", params={"recognizer": "fusion"}
    )
    assert response.status_code == 500
    assert response.json()["detail"] == f"the stored data of frame {frame['id']} cannot be read"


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
        "part 'depth': not a PNG or JPEG image",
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
        {**_parts(stem), "intrinsics": ("i.json", small)},
        "part 'depth': the header says 640x480, intrinsics say 20x20",
    )
    refused({**_parts(stem), "color": ("c.png", b"junk")}, "part 'color': not a PNG or JPEG image")
    refused(
        _parts(stem, drop=("color",)),
        "fusion:1 describes colour (sift, hue): the frame needs a 'color' part",
        path="/v1/frames/recognitions",
        recognizer="fusion",
    )
    refused(
        _parts(stem),
        "no recognizer nope",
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


def _png_header(width: int, height: int, bit_depth: int = 16) -> bytes:
    """A PNG declaring ``width`` x ``height`` with a few bytes of data: what a
    decompression bomb shows before its (tiny, highly compressed) data expands."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, 0, 0, 0, 0)
    idat = zlib.compress(b"\0" * 1000)
    signature = b"\x89PNG\r\n\x1a\n"
    return signature + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def test_frames_are_bounded_before_anything_is_decoded(make_client, frames):
    client = make_client(max_frame_pixels=640 * 480)
    stem = frames["stems"][0]

    def refused(part, data, expected):
        response = client.post(
            "/v1/frames/segmentations", files={**_parts(stem), part: ("x", data)}
        )
        assert response.status_code == 422, response.text
        assert expected in response.json()["detail"]

    big = {"fx": 525, "fy": 525, "cx": 10, "cy": 10, "width": 20000, "height": 20000}
    refused(
        "intrinsics", json.dumps(big).encode(), "20000x20000 is over the limit of 307200 pixels"
    )
    refused("depth", _png_header(15000, 10000), "part 'depth': the header says 15000x10000")
    refused("color", _png_header(40000, 40000, 8), "part 'color': the header declares more pixels")
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000, 1000000), }"
    npy = b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode()
    refused("depth", npy, "part 'depth': the header says 1000000x1000000")
    import cv2

    _, tiff = cv2.imencode(".tiff", np.zeros((480, 640), np.uint16))
    refused("depth", tiff.tobytes(), "part 'depth': not a PNG or JPEG image")
    refused(
        "intrinsics",
        b'{"fx": NaN, "fy": 1, "cx": 1, "cy": 1, "width": 640, "height": 480}',
        "NaN is not a number",
    )
    refused("intrinsics", b"[" * 100_000, "part 'intrinsics': needs fx")
    refused("pose", b'{"height_m": 1e999, "pitch_deg": 0}', "the pose must be finite numbers")


def test_a_camera_looking_straight_down(client, frames):
    stem = frames["stems"][0]
    pose = json.dumps({"height_m": 1.5, "pitch_deg": -90.0, "roll_deg": 0.0}).encode()
    response = client.post(
        "/v1/frames/segmentations", files={**_parts(stem), "pose": ("p.json", pose)}
    )
    assert response.status_code == 200, response.text


def test_a_name_holds_one_kind_and_default_holds_detectors(client, frames, model):
    _upload_recognizer(client, frames["model"])
    response = client.post(
        "/v1/detectors/fusion/versions", content=model.read_bytes(), headers=OCTET
    )
    assert response.status_code == 409
    assert response.json()["detail"] == "fusion holds recognizers; a detector needs another name"
    response = client.post(
        "/v1/detectors/default/versions", content=frames["model"].read_bytes(), headers=OCTET
    )
    assert response.status_code == 422
    assert response.json()["detail"] == "the name default is for laser detectors, not a recognizer"
    assert [d["reference"] for d in client.get("/v1/detectors").json()["data"]] == ["fusion:1"]


def test_no_detector_is_trained_into_a_recognizer_name(client, frames):
    _upload_recognizer(client, frames["model"])
    assert client.put("/v1/datasets/office").status_code == 201
    response = client.post("/v1/datasets/office/trainings", json={"detector": "fusion"})
    assert response.status_code == 409, response.text
    assert response.json()["detail"] == "fusion holds recognizers; a detector needs another name"


def test_a_stored_frame_outlives_a_lower_size_limit(make_client, frames):
    """Stored frames were checked at upload: lowering SCANDET_MAX_FRAME_PIXELS later does
    not turn them into storage errors."""
    first = make_client()
    _upload_recognizer(first, frames["model"])
    frame = first.post("/v1/frames", files=_parts(frames["stems"][0])).json()
    later = make_client(max_frame_pixels=100)
    response = later.post(f"/v1/frames/{frame['id']}/recognitions", params={"recognizer": "fusion"})
    assert response.status_code == 201, response.text
    assert later.post("/v1/frames", files=_parts(frames["stems"][0])).status_code == 422
