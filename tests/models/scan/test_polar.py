import numpy as np
import pytest

from models.scan.polar import PolarScan, ScanValidationError


def make_scan(n_rot=4, n_beam=3, **overrides):
    arrays = dict(
        range=np.arange(1, n_rot * n_beam + 1, dtype=np.float32).reshape(n_rot, n_beam),
        theta=np.linspace(-0.1, 0.1, n_beam),
        phi=np.linspace(0.0, 0.3, n_rot),
    )
    arrays.update(overrides)
    return PolarScan(**arrays)


def test_defaults_follow_the_paper():
    scan = make_scan()
    assert scan.c == pytest.approx(0.010)
    assert scan.epsilon == pytest.approx(np.deg2rad(4.0))
    assert scan.image_shape == (3, 4)


@pytest.mark.parametrize("bad", [0.0, np.nan, np.inf, -np.inf, -1.0])
def test_invalid_returns_become_the_mask(bad):
    rng = np.ones((4, 3), dtype=np.float32)
    rng[1, 2] = bad
    scan = make_scan(range=rng)
    assert not scan.valid[1, 2]
    assert scan.valid.sum() == 11
    assert scan.valid_fraction == pytest.approx(11 / 12)


def test_absurd_ranges_are_no_return():
    rng = np.array([[1.0, 3e38, 2e4]] * 4, dtype=np.float32)
    assert make_scan(range=rng).valid.tolist() == [[True, False, False]] * 4


def test_min_and_max_range_invalidate():
    rng = np.array([[0.2, 1.0, 50.0]] * 4, dtype=np.float32)
    scan = make_scan(range=rng, min_range=0.5, max_range=40.0)
    assert scan.valid.tolist() == [[False, True, False]] * 4


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.float64, np.uint16, np.int32])
def test_range_dtypes_are_accepted_as_float32(dtype):
    scan = make_scan(range=np.full((4, 3), 3, dtype=dtype))
    assert scan.range.dtype == np.float32
    assert scan.valid.all()


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"range": np.ones(12)}, "range"),
        ({"range": np.ones((0, 3))}, "range"),
        ({"range": np.zeros((4, 3))}, "range"),
        ({"theta": np.linspace(0, 1, 5)}, "theta"),
        ({"phi": np.linspace(0, 1, 3)}, "phi"),
        ({"phi": np.array([0.0, 0.2, 0.1, 0.3])}, "phi"),
        ({"theta": np.array([0.0, np.nan, 0.2])}, "theta"),
        ({"reflectance": np.ones((3, 4))}, "reflectance"),
        ({"c": np.ones(2)}, "c"),
        ({"epsilon": np.nan}, "epsilon"),
        ({"range": np.array([["a"] * 3] * 4)}, "range"),
        ({"range": np.ones((4, 3), dtype=np.complex64)}, "range"),
        ({"range": np.ones((4, 3), dtype="timedelta64[s]")}, "range"),
        ({"range": np.ones((4, 3), dtype=bool)}, "range"),
        ({"theta": np.array([-45.0, 0.0, 45.0])}, "theta"),  # degrees, not radians
        ({"phi": np.arange(4) * 1j}, "phi"),
        ({"c": np.complex128(1 + 1j)}, "c"),
        ({"c": 1e308}, "c"),
        ({"epsilon": np.timedelta64(1, "s")}, "epsilon"),
        ({"min_range": True}, "min_range"),
        ({"reflectance": np.ones((4, 3), dtype=np.complex64)}, "reflectance"),
        ({"min_range": 5.0, "max_range": 1.0}, "max_range"),
    ],
)
def test_contract_violations_name_the_key(overrides, key):
    with pytest.raises(ScanValidationError) as info:
        make_scan(**overrides)
    assert info.value.key == key
    assert str(info.value).startswith(key)


def test_arrays_are_read_only():
    scan = make_scan()
    with pytest.raises(ValueError):
        scan.range[0, 0] = 5


@pytest.mark.parametrize("ascending", [True, False])
def test_image_layout_puts_highest_theta_at_the_top(ascending):
    theta = np.array([-0.2, 0.0, 0.2]) if ascending else np.array([0.2, 0.0, -0.2])
    scan = make_scan(theta=theta)
    values = np.arange(12).reshape(4, 3)  # file layout (n_rot, n_beam)
    image = scan.to_image(values)
    assert image.shape == (3, 4)
    top_beam = int(np.argmax(theta))
    assert image[0].tolist() == values[:, top_beam].tolist()  # row 0 = highest theta
    assert image[:, 0].tolist() == values[0, np.argsort(-theta)].tolist()  # column 0 = phi[0]
    np.testing.assert_array_equal(scan.from_image(image), values)
    assert scan.image_theta.tolist() == sorted(theta.tolist(), reverse=True)


def test_metadata_reports_angles_in_degrees():
    meta = make_scan().metadata()
    assert meta["n_rot"] == 4 and meta["n_beam"] == 3
    assert meta["theta"]["max_deg"] == pytest.approx(np.rad2deg(0.1))
    assert meta["phi"]["step_deg"] == pytest.approx(np.rad2deg(0.1))
    assert meta["valid_fraction"] == 1.0
