"""``/v1/scans``: upload, metadata, listing, images and points, checked against values
computed here from the arrays the test made."""

import hashlib

import cv2
import numpy as np
import open3d as o3d
import pytest

OCTET = {"Content-Type": "application/octet-stream"}


def upload(client, data: bytes):
    return client.post("/v1/scans", content=data, headers=OCTET)


def decode_png(response) -> np.ndarray:
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "image/png"
    image = cv2.imdecode(np.frombuffer(response.content, np.uint8), cv2.IMREAD_UNCHANGED)
    assert image is not None, "not a decodable PNG"
    return image


def file_to_image(values: np.ndarray) -> np.ndarray:
    """(n_rot, n_beam) file layout -> (n_beam, n_rot), row 0 at the highest theta,
    for the test scans whose theta increases along the file."""
    return values.T[::-1]


@pytest.fixture
def scan_id(client, scan_bytes) -> str:
    response = upload(client, scan_bytes)
    assert response.status_code == 201, response.text
    return response.json()["id"]


def test_upload_octet_stream_creates_the_scan(client, scan_bytes, scan_arrays):
    response = upload(client, scan_bytes)
    assert response.status_code == 201, response.text
    body = response.json()
    expected_id = hashlib.sha256(scan_bytes).hexdigest()
    assert body["id"] == expected_id
    assert body["size_bytes"] == len(scan_bytes)
    assert response.headers["location"].endswith(f"/v1/scans/{expected_id}")
    assert body["created_at"].endswith(("Z", "+00:00"))

    ranges = scan_arrays["range"]
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(ranges) & (ranges > 0)
    metadata = body["metadata"]
    assert (metadata["n_rot"], metadata["n_beam"]) == ranges.shape == (7, 5)
    assert (metadata["image_height"], metadata["image_width"]) == (5, 7)
    assert metadata["valid_fraction"] == pytest.approx(valid.sum() / ranges.size)
    assert metadata["valid_fraction"] == pytest.approx(32 / 35)
    assert metadata["has_reflectance"] is True
    assert metadata["range_m"]["min"] == pytest.approx(ranges[valid].min())
    assert metadata["theta"]["max_deg"] == pytest.approx(np.rad2deg(0.3))


def test_upload_multipart(client, scan_bytes):
    response = client.post(
        "/v1/scans", files={"file": ("scan.npz", scan_bytes, "application/octet-stream")}
    )
    assert response.status_code == 201, response.text
    assert response.json()["id"] == hashlib.sha256(scan_bytes).hexdigest()


def test_same_bytes_give_the_same_scan(client, scan_bytes, stored):
    first = upload(client, scan_bytes)
    again = upload(client, scan_bytes)
    by_form = client.post("/v1/scans", files={"file": ("s.npz", scan_bytes)})
    assert first.status_code == 201
    assert again.status_code == by_form.status_code == 200
    assert again.json() == by_form.json() == first.json()
    assert again.headers["location"] == first.headers["location"]
    rows, blobs = stored()
    assert rows == 1
    assert len(blobs) == 1 and blobs[0].read_bytes() == scan_bytes


def test_get_scan_and_list(client, scan_id, make_npz, scan_arrays):
    assert client.get(f"/v1/scans/{scan_id}").json()["id"] == scan_id
    assert client.get(f"/v1/scans/{scan_id.upper()}").json()["id"] == scan_id

    narrower = {key: scan_arrays[key][..., :4] for key in ("range", "theta", "reflectance")}
    other_id = upload(client, make_npz(**dict(scan_arrays, **narrower))).json()["id"]
    listing = client.get("/v1/scans").json()
    assert listing["count"] == 2
    assert [(s["id"], s["n_rot"], s["n_beam"]) for s in listing["data"]] == [
        (scan_id, 7, 5),
        (other_id, 7, 4),
    ]
    page = client.get("/v1/scans", params={"limit": 1, "offset": 1}).json()
    assert page["count"] == 2
    assert [s["id"] for s in page["data"]] == [other_id]
    assert client.get("/v1/scans", params={"limit": 0}).status_code == 422


def test_unknown_scan_is_404_everywhere(client):
    unknown = "0" * 64
    for path in ("", "/images/ba.png", "/images/mask.png", "/points.ply"):
        response = client.get(f"/v1/scans/{unknown}{path}")
        assert response.status_code == 404
        assert response.json() == {"detail": f"no scan with id {unknown}"}


@pytest.mark.parametrize("bad_id", ["abc", "g" * 64, "0" * 63, "0" * 65])
def test_malformed_scan_id_is_422(client, bad_id):
    response = client.get(f"/v1/scans/{bad_id}")
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"] == ["path", "scan_id"]


@pytest.mark.parametrize(
    ("kind", "params", "dtype"),
    [
        ("ba", {}, np.uint8),
        ("depth", {}, np.uint16),
        ("depth", {"bits": 16}, np.uint16),
        ("depth", {"bits": 8}, np.uint8),
        ("reflectance", {}, np.uint8),
        ("mask", {}, np.uint8),
        ("ba", {"direction": "horizontal", "fill": "false"}, np.uint8),
    ],
)
def test_every_image_is_a_png_in_image_layout(client, scan_id, kind, params, dtype):
    image = decode_png(client.get(f"/v1/scans/{scan_id}/images/{kind}.png", params=params))
    assert image.shape == (5, 7)
    assert image.dtype == dtype


def test_mask_marks_the_returns(client, scan_id, scan_arrays):
    image = decode_png(client.get(f"/v1/scans/{scan_id}/images/mask.png"))
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(scan_arrays["range"]) & (scan_arrays["range"] > 0)
    np.testing.assert_array_equal(image, file_to_image(valid).astype(np.uint8) * 255)


def test_depth_in_millimetres_with_and_without_hole_filling(client, scan_id, scan_arrays):
    raw = client.get(f"/v1/scans/{scan_id}/images/depth.png", params={"fill": "false"})
    assert raw.headers["x-hole-fill-passes"] == "0"
    ranges = scan_arrays["range"]
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(ranges) & (ranges > 0)
    expected = np.where(valid, np.rint(np.nan_to_num(ranges, posinf=0.0) * 1000), 0)
    np.testing.assert_array_equal(decode_png(raw), file_to_image(expected).astype(np.uint16))

    filled = client.get(f"/v1/scans/{scan_id}/images/depth.png")
    assert int(filled.headers["x-hole-fill-passes"]) >= 1
    depth = decode_png(filled)
    assert np.all(depth > 0), "hole filling should leave no pixel without depth"
    image_valid = file_to_image(valid)
    np.testing.assert_array_equal(depth[image_valid], decode_png(raw)[image_valid])


def test_depth_8_bit_spans_the_full_range(client, scan_id):
    image = decode_png(client.get(f"/v1/scans/{scan_id}/images/depth.png", params={"bits": 8}))
    assert (image.min(), image.max()) == (0, 255)


def test_reflectance_missing_is_404_with_a_clear_detail(client, make_npz, scan_arrays):
    arrays = {key: value for key, value in scan_arrays.items() if key != "reflectance"}
    scan_id = upload(client, make_npz(**arrays)).json()["id"]
    response = client.get(f"/v1/scans/{scan_id}/images/reflectance.png")
    assert response.status_code == 404
    assert "no reflectance" in response.json()["detail"]


def test_unknown_image_kind_or_parameter_is_422(client, scan_id):
    assert client.get(f"/v1/scans/{scan_id}/images/colour.png").status_code == 422
    params = {"direction": "sideways"}
    assert client.get(f"/v1/scans/{scan_id}/images/ba.png", params=params).status_code == 422
    params = {"bits": 12}
    assert client.get(f"/v1/scans/{scan_id}/images/depth.png", params=params).status_code == 422


def test_bearing_angle_of_a_wall_is_half_pi_plus_theta(client, make_npz):
    # A wall y = d seen by a centred scanner (c = 0, epsilon = 0): along a scan line
    # the points (D, D tan theta) lie on a vertical line, so the angle between the
    # beam back to the sensor and the segment to the beam above is pi/2 + theta.
    theta = np.deg2rad(np.arange(-19.0, 21.1, 2.5))
    phi = np.deg2rad(np.arange(-15.0, 15.1, 3.0))
    expected_ba = np.pi / 2 + theta
    levels = expected_ba / np.pi * 255
    assert np.all(np.abs(levels - np.floor(levels) - 0.5) > 0.02), "pick thetas off .5"
    ranges = 3.0 / (np.cos(theta)[None, :] * np.cos(phi)[:, None])
    data = make_npz(range=ranges.astype(np.float32), theta=theta, phi=phi, c=0.0, epsilon=0.0)
    scan_id = upload(client, data).json()["id"]

    response = client.get(f"/v1/scans/{scan_id}/images/ba.png")
    assert response.headers["x-hole-fill-passes"] == "0"
    image = decode_png(response)
    # Image row r holds theta[::-1][r]; the top row has no beam above it (NaN -> 0).
    ba = np.tile(expected_ba[::-1, None], (1, phi.size))
    ba[0] = np.nan
    np.testing.assert_array_equal(image, np.rint(np.nan_to_num(ba) / np.pi * 255))


def test_points_ply_holds_every_valid_return(client, scan_id, scan_arrays, tmp_path):
    response = client.get(f"/v1/scans/{scan_id}/points.ply")
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/x-ply"
    path = tmp_path / "points.ply"
    path.write_bytes(response.content)
    points = np.asarray(o3d.io.read_point_cloud(str(path)).points)
    with np.errstate(invalid="ignore"):
        n_valid = int((np.isfinite(scan_arrays["range"]) & (scan_arrays["range"] > 0)).sum())
    assert points.shape == (n_valid, 3)
    assert np.all(np.isfinite(points))


def test_a_corrupted_blob_is_never_served(client, scan_id, settings):
    blob = settings.blob_dir / scan_id[:2] / scan_id[2:]
    blob.write_bytes(b"bit rot" + blob.read_bytes()[7:])
    for path in ("/images/ba.png", "/points.ply"):
        response = client.get(f"/v1/scans/{scan_id}{path}")
        assert response.status_code == 500
        assert response.headers["content-type"] == "application/json"
        assert response.json() == {"detail": f"the stored data of scan {scan_id} cannot be read"}
    assert client.get(f"/v1/scans/{scan_id}").status_code == 200
