import io
import zipfile

import numpy as np
import pytest

from models.scan.formats.npz import read_npz, read_npz_bytes, scan_to_npz_bytes, write_npz
from models.scan.polar import PolarScan, ScanValidationError


def npz_bytes(**arrays) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def good_arrays():
    return dict(
        range=np.full((6, 4), 2.0, dtype=np.float32),
        theta=np.linspace(-0.5, 0.5, 4),
        phi=np.linspace(0, 1, 6),
    )


def test_round_trip_keeps_every_field(tmp_path, rng):
    scan = PolarScan(
        range=rng.uniform(0.5, 20, (6, 4)).astype(np.float32),
        theta=np.linspace(-0.5, 0.5, 4),
        phi=np.linspace(0, 1, 6),
        reflectance=rng.integers(0, 4000, (6, 4)).astype(np.uint16),
        c=0.02,
        epsilon=0.05,
        min_range=0.3,
        max_range=30.0,
    )
    back = read_npz(write_npz(scan, tmp_path / "scan.npz"))
    for key in ("range", "theta", "phi", "reflectance", "valid"):
        np.testing.assert_array_equal(getattr(back, key), getattr(scan, key))
    for key in ("c", "epsilon", "min_range", "max_range"):
        assert getattr(back, key) == getattr(scan, key)
    assert not list(tmp_path.glob(".*tmp"))  # the atomic write left no temp file


def test_defaults_and_extra_keys_are_ignored():
    scan = read_npz_bytes(npz_bytes(**good_arrays(), comment=np.array([1, 2])))
    assert scan.c == pytest.approx(0.01) and scan.epsilon == pytest.approx(np.deg2rad(4))


def test_serialisation_is_deterministic():
    """Two scans built separately from equal arrays give identical bytes (no
    timestamps in the archive), so re-uploading a re-written scan keeps its id."""
    first = PolarScan(**good_arrays())
    second = PolarScan(**{key: value.copy() for key, value in good_arrays().items()})
    assert scan_to_npz_bytes(first) == scan_to_npz_bytes(second)


@pytest.mark.parametrize(
    ("data", "key", "message"),
    [
        (b"definitely not a zip", "file", "not an .npz"),
        (b"", "file", "not an .npz"),
        (npz_bytes(theta=np.zeros(4), phi=np.zeros(6)), "range", "missing"),
        (npz_bytes(**{**good_arrays(), "phi": np.linspace(0, 1, 5)}), "phi", "does not match"),
        (npz_bytes(**{**good_arrays(), "range": np.zeros((0, 4))}), "range", "empty"),
        (
            npz_bytes(**{**good_arrays(), "range": np.array([{"a": 1}] * 4, dtype=object)}),
            "range",
            "pickled object array",
        ),
    ],
)
def test_bad_archives_name_the_problem(data, key, message):
    with pytest.raises(ScanValidationError, match=message) as info:
        read_npz_bytes(data)
    assert info.value.key == key


def test_zip_bomb_is_refused_before_decompression():
    buffer = io.BytesIO()
    arrays = {**good_arrays(), "range": np.ones((2000, 2000), dtype=np.float32)}
    np.savez_compressed(buffer, **arrays)
    data = buffer.getvalue()
    assert len(data) < 100_000
    with pytest.raises(ScanValidationError, match="over the limit"):
        read_npz_bytes(data, max_uncompressed_bytes=1_000_000)


def test_truncated_archive_is_refused():
    data = npz_bytes(**good_arrays())
    with pytest.raises(ScanValidationError):
        read_npz_bytes(data[: len(data) // 2])


def _with_member(name: str, payload: bytes, compression=zipfile.ZIP_STORED) -> bytes:
    """An archive of the good arrays with member ``name`` replaced by ``payload``."""
    good = zipfile.ZipFile(io.BytesIO(npz_bytes(**good_arrays())))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression) as archive:
        for member in good.namelist():
            archive.writestr(member, payload if member == name else good.read(member))
    return buffer.getvalue()


def test_header_that_claims_a_huge_shape_is_refused_before_allocation():
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f4", "fortran_order": False, "shape": (200000, 200000)}
    )
    data = _with_member("range.npy", header.getvalue() + b"\0" * 64)
    with pytest.raises(ScanValidationError, match="header declares shape") as info:
        read_npz_bytes(data)
    assert info.value.key == "range"


def test_truncated_member_is_not_called_a_pickle():
    payload = io.BytesIO()
    np.save(payload, np.ones((6, 4), dtype=np.float32))
    data = _with_member("range.npy", payload.getvalue()[:-10])
    with pytest.raises(ScanValidationError) as info:
        read_npz_bytes(data)
    assert info.value.key == "range" and "pickle" not in str(info.value)


def test_unsupported_compression_method_is_a_validation_error():
    data = bytearray(npz_bytes(**good_arrays()))
    central = data.rfind(b"PK\x01\x02")  # last central-directory entry
    data[central + 10 : central + 12] = (99).to_bytes(2, "little")  # AES, unsupported
    with pytest.raises(ScanValidationError):
        read_npz_bytes(bytes(data))


def test_random_corruption_never_escapes_as_another_error():
    """Seeded byte mutations of a valid archive: each either loads or is refused with a
    ScanValidationError, never another exception."""
    rng = np.random.default_rng(3)
    data = npz_bytes(**good_arrays())
    refused = 0
    for _ in range(400):
        mutated = bytearray(data)
        for position in rng.integers(0, len(data), size=rng.integers(1, 4)):
            mutated[position] = rng.integers(0, 256)
        try:
            read_npz_bytes(bytes(mutated))
        except ScanValidationError:
            refused += 1
    assert refused > 50
