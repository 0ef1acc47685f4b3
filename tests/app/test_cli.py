"""``scandet convert`` end to end: files written, their content, bad input -> exit 2."""

import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import open3d as o3d
import pytest

from app.cli import main
from models.scan.formats.npz import write_npz
from models.scan.formats.point_cloud import write_points
from models.scan.geometry import polar_to_cartesian
from models.scan.polar import PolarScan


@pytest.fixture
def wall_npz(tmp_path):
    """A wall y = 3 m seen along scan lines at phi = -10..10 deg, centred scanner,
    with reflectance and one missing return."""
    theta = np.deg2rad(np.arange(-20, 20.01, 1.0))
    phi = np.deg2rad(np.arange(-10, 10.01, 1.0))
    rho = 3.0 / (np.cos(theta)[None, :] * np.cos(phi)[:, None])
    rho[4, 6] = 0.0
    scan = PolarScan(
        range=rho,
        theta=theta,
        phi=phi,
        reflectance=np.tile(np.arange(41.0), (21, 1)),
        c=0.0,
        epsilon=0.0,
    )
    return write_npz(scan, tmp_path / "wall.npz"), scan


def test_convert_writes_every_image_and_the_points(tmp_path, wall_npz, capsys):
    path, scan = wall_npz
    out = tmp_path / "out"
    assert main(["convert", str(path), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["points"] == scan.valid.sum() == 21 * 41 - 1
    assert summary["hole_fill_passes"] == 1
    expected_files = {
        "ba.png",
        "ba.npy",
        "depth.png",
        "depth.npy",
        "mask.png",
        "reflectance.png",
        "points.ply",
    }
    assert {p.name for p in out.iterdir()} == expected_files
    ba = np.load(out / "ba.npy", allow_pickle=False)
    assert ba.shape == (41, 21)
    # Wall along the scan line: BA = pi/2 + theta, rows from the highest theta down.
    theta_rows = np.deg2rad(np.arange(20, -20.01, -1.0))
    np.testing.assert_allclose(ba[1:, 0], np.pi / 2 + theta_rows[1:], atol=2e-5)
    png = cv2.imread(str(out / "ba.png"), cv2.IMREAD_UNCHANGED)
    assert png.dtype == np.uint8
    # [0, pi] -> [0, 255] rounded to nearest (float32 ties may round either way).
    assert np.abs(png - np.nan_to_num(ba).astype(np.float64) / np.pi * 255).max() <= 0.5 + 1e-4
    depth = cv2.imread(str(out / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and depth[20, 10] == 3000  # theta = phi = 0: 3 m
    mask = cv2.imread(str(out / "mask.png"), cv2.IMREAD_UNCHANGED)
    assert (mask == 0).sum() == 1
    reflectance = cv2.imread(str(out / "reflectance.png"), cv2.IMREAD_UNCHANGED)
    assert reflectance[0, 0] > reflectance[-1, 0]  # reflectance grows with beam index
    cloud = np.asarray(o3d.io.read_point_cloud(str(out / "points.ply")).points)
    assert cloud.shape == (21 * 41 - 1, 3)
    np.testing.assert_allclose(cloud[:, 1], 3.0, atol=1e-5)  # every point on the wall


def test_convert_prints_a_one_line_summary(tmp_path, wall_npz, capsys):
    path, _ = wall_npz
    assert main(["convert", str(path), "--out", str(tmp_path / "o"), "--no-fill"]) == 0
    line = capsys.readouterr().out.strip()
    assert "\n" not in line and "41x21 image" in line and "0 passes" in line


@pytest.mark.parametrize(
    ("content", "suffix", "message"),
    [
        (b"not a zip", ".npz", "file: is not an .npz archive"),
        (b"1 2\n", ".3d", "expected at least two lines of 'x y z'"),
        (b"x", ".xyz", "unknown scan format"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, content, suffix, message):
    bad = tmp_path / f"bad{suffix}"
    bad.write_bytes(content)
    assert main(["convert", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not (tmp_path / "o").exists()


def test_unwritable_output_exits_2(tmp_path, wall_npz, capsys):
    (tmp_path / "taken").write_text("a file, not a folder")
    assert main(["convert", str(wall_npz[0]), "--out", str(tmp_path / "taken")]) == 2
    assert "taken" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--n-beam=0", "--n-beam=-2", "--max-range=-1"])
def test_non_positive_reader_numbers_are_refused(tmp_path, option):
    with pytest.raises(SystemExit) as info:
        main(["convert", "scan.3d", "--out", str(tmp_path), option])
    assert info.value.code == 2


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["convert", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err


@pytest.mark.realdata
def test_convert_a_real_3dtk_scan(tmp_path, real_data, capsys):
    out = tmp_path / "real"
    assert (
        main(["convert", str(real_data / "3dtk" / "scan000.3d"), "--out", str(out), "--json"]) == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert (summary["n_rot"], summary["n_beam"]) == (226, 360)
    ba = cv2.imread(str(out / "ba.png"), cv2.IMREAD_UNCHANGED)
    assert ba.shape == (360, 226)
    assert len(np.unique(ba)) > 100  # a real scene, not a flat image


def test_console_script_is_installed(tmp_path, wall_npz):
    script = shutil.which("scandet", path=str(__import__("pathlib").Path(sys.executable).parent))
    assert script, "the scandet console script is not installed next to this Python"
    done = subprocess.run(
        [script, "convert", str(wall_npz[0]), "--out", str(tmp_path / "s")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "41x21 image" in done.stdout


def test_reader_options_that_do_not_apply_are_refused(tmp_path, wall_npz, capsys):
    path, _ = wall_npz
    assert main(["convert", str(path), "--out", str(tmp_path / "o"), "--up-axis=-y"]) == 2
    assert "--up-axis does not apply to .npz scans" in capsys.readouterr().err


def test_point_cloud_options_reach_the_projection(tmp_path, capsys):
    theta = np.deg2rad(np.arange(-10, 10.01, 2.0))
    phi = np.deg2rad(np.arange(-20, 20.01, 2.0))
    cloud = polar_to_cartesian(np.full((phi.size, theta.size), 4.0), theta, phi, 0, 0, np.float64)
    camera = cloud.reshape(-1, 3)[:, [0, 2, 1]] * [1, -1, 1]  # x right, y down, z forward
    path = write_points(camera, tmp_path / "cam.ply")
    args = ["convert", str(path), "--out", str(tmp_path / "o"), "--json", "--resolution-deg", "2"]
    assert main(args + ["--up-axis=-y", "--forward-axis", "+z"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["n_beam"], summary["n_rot"]) == (theta.size, phi.size)
    assert summary["valid_fraction"] == 1.0


def test_simulate_then_render(tmp_path, capsys):
    out = tmp_path / "sim"
    assert (
        main(
            [
                "simulate",
                "laser",
                "--preset",
                "dut3d",
                "--out",
                str(out),
                "--seed",
                "3",
                "--scenes",
                "2",
                "--workers",
                "1",
            ]
        )
        == 0
    )
    manifest = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert manifest["samples"] == 2 and (out / "dataset.json").is_file()
    assert sorted(p.name for p in out.glob("*.npz")) == ["scan0000.npz", "scan0001.npz"]
    sheet = tmp_path / "sheet.png"
    assert main(["render", str(out), "--out", str(sheet), "--columns", "2"]) == 0
    image = cv2.imread(str(sheet))
    assert image is not None and image.shape[1] == 2 * 360


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "rgbd", "--preset", "dut3d"], "is for the laser"),
        (["simulate", "laser", "--preset", "nope"], "unknown preset"),
        (
            ["simulate", "laser", "--preset", "dut3d", "--difficult", "-0.1"],
            "--difficult: the share of an object that must be seen is in [0, 1], got -0.1",
        ),
        (
            ["simulate", "rgbd", "--preset", "fusion", "--difficult", "0.5"],
            "--difficult applies to the laser presets only",
        ),
    ],
)
def test_simulate_refuses_bad_presets(tmp_path, capsys, args, message):
    assert main([*args, "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err


def test_render_needs_an_image_suffix(tmp_path, capsys):
    assert main(["render", str(tmp_path), "--out", str(tmp_path / "sheet.foo")]) == 2
    assert "as .png or .jpg" in capsys.readouterr().err


def test_render_of_a_folder_without_annotations(tmp_path, capsys):
    assert main(["render", str(tmp_path), "--out", str(tmp_path / "s.png")]) == 2
    assert "no NAME.json" in capsys.readouterr().err


def test_segment_prints_the_hypotheses_of_a_frame(tmp_path, capsys):
    from models.rgbd.frame import read_frame
    from models.rgbd.segmentation import segment_frame
    from models.sim.rgbd_dataset import fusion_sample

    sample = fusion_sample(0, 7, frames_per_view=1)
    for name, data in sample.files.items():
        if "/" not in name:
            (tmp_path / name).write_bytes(data)
    stem = (
        tmp_path / next(n for n in sample.files if n.endswith(".depth.png"))[: -len(".depth.png")]
    )
    assert main(["segment", str(stem), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    frame = read_frame(stem)
    expected = segment_frame(frame.points(), frame.floor_plane()).to_json()
    assert result["hypotheses"] == expected["hypotheses"] and result["hypotheses"]
    for hypothesis in result["hypotheses"]:
        assert set(hypothesis) == {"mask", "box3d", "n_points"}
        assert hypothesis["mask"]["size"] == list(frame.depth_m.shape)
    assert main(["segment", str(stem)]) == 0
    assert "object hypotheses" in capsys.readouterr().out
    stem.with_name(stem.name + ".pose.json").unlink()
    assert main(["segment", str(stem)]) == 2
    assert "the frame has no pose" in capsys.readouterr().err
    assert main(["segment", str(stem), "--pose", "0.7", "-8", "0"]) == 0
    assert main(["segment", str(stem), "--pose", "0.7", "-8", "0", "--cell", "0"]) == 2
    assert "cell_m must be at least" in capsys.readouterr().err
    assert main(["segment", str(stem), "--pose", "nan", "-8", "0"]) == 2
    assert "the pose must be finite numbers" in capsys.readouterr().err
