import numpy as np
import pytest

from models.scan.formats import read_scan
from models.scan.formats.threedtk import read_threedtk
from models.scan.geometry import polar_to_cartesian


def write_threedtk(path, yaw_deg, pitch_deg, rho):
    """A .3d file of a pitching scanner, built from 3DTK's frame directly:
    x right = rho sin(yaw), y up = rho cos(yaw) sin(pitch), z forward = rho cos(yaw) cos(pitch).
    """
    yaw, pitch = np.deg2rad(yaw_deg)[None, :], np.deg2rad(pitch_deg)[:, None]
    x = rho * np.sin(yaw)
    y = rho * np.cos(yaw) * np.sin(pitch)
    z = rho * np.cos(yaw) * np.cos(pitch)
    np.savetxt(path, np.stack([x, y, z], -1).reshape(-1, 3) * 100, fmt="%.6f")


def test_synthetic_pitching_scan_round_trips(tmp_path, rng):
    yaw = np.arange(90, -90, -0.5)  # 360 beams, +90 (right) first, as the real files
    pitch = np.linspace(-40, 60, 25)
    rho = rng.uniform(1, 20, (25, 360))
    rho[3, 7] = 32.76  # the LMS no-return reading
    write_threedtk(tmp_path / "scan000.3d", yaw, pitch, rho)
    scan = read_threedtk(tmp_path / "scan000.3d")
    assert scan.range.shape == (25, 360)
    np.testing.assert_allclose(np.rad2deg(scan.theta), -yaw, atol=1e-6)
    np.testing.assert_allclose(np.rad2deg(scan.phi), pitch, atol=1e-6)
    np.testing.assert_allclose(scan.range, rho.astype(np.float32), rtol=1e-6)
    assert not scan.valid[3, 7] and scan.valid.sum() == 25 * 360 - 1
    # scandet frame: x up, y forward, z left.
    points = polar_to_cartesian(scan.range, scan.theta, scan.phi, 0, 0, np.float64)
    np.testing.assert_allclose(points[10, 0], [0, 0, -rho[10, 0]], atol=1e-4)  # yaw +90: right


def test_explicit_beam_count_must_divide(tmp_path):
    write_threedtk(
        tmp_path / "s.3d", np.arange(90, -90, -10.0), np.array([0.0, 1.0]), np.ones((2, 18))
    )
    with pytest.raises(ValueError, match="do not split"):
        read_threedtk(tmp_path / "s.3d", n_beam=7)


def test_not_a_3d_file(tmp_path):
    (tmp_path / "bad.3d").write_text("hello world\n")
    with pytest.raises(ValueError, match="not a 3DTK"):
        read_scan(tmp_path / "bad.3d")


@pytest.mark.realdata
@pytest.mark.parametrize("name", ["scan000", "scan001", "scan002"])
def test_real_3dtk_scans_convert(real_data, name):
    path = real_data / "3dtk" / f"{name}.3d"
    scan = read_scan(path)
    assert scan.range.shape == (226, 360)  # 226 pitch steps x 360 beams (README)
    raw = np.loadtxt(path) / 100.0
    distance = np.linalg.norm(raw, axis=1).reshape(226, 360)
    expected_valid = (distance >= 0.48) & (distance <= 32.0)
    np.testing.assert_array_equal(scan.valid, expected_valid)
    assert 0.85 < scan.valid_fraction < 0.99
    np.testing.assert_allclose(np.rad2deg(scan.phi[[0, -1]]), [-48.7, 67.6], atol=0.01)
    np.testing.assert_allclose(np.rad2deg(scan.theta[[0, -1]]), [-90.0, 89.5], atol=0.01)
    # Eq. (1) on the recovered grid reproduces the measured points to well under 1 mm.
    ours = np.stack([raw[:, 1], raw[:, 2], -raw[:, 0]], 1).reshape(226, 360, 3)
    back = polar_to_cartesian(scan.range, scan.theta, scan.phi, scan.c, scan.epsilon, np.float64)
    assert np.linalg.norm(back - ours, axis=-1)[scan.valid].max() < 1e-3
