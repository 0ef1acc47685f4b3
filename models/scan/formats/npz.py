"""The native scan archive (.npz), read without pickle and written atomically.

Keys (DESIGN.md): ``range`` (n_rot, n_beam), ``theta`` (n_beam,), ``phi`` (n_rot,),
optional ``reflectance`` (n_rot, n_beam), optional scalars ``c``, ``epsilon`` and the
scandet extensions ``min_range`` / ``max_range`` (metres). Other keys are ignored.
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format

from models.atomic_write import write_bytes_atomic
from models.scan.polar import PolarScan, ScanValidationError

REQUIRED_KEYS = ("range", "theta", "phi")
OPTIONAL_KEYS = ("reflectance", "c", "epsilon", "min_range", "max_range")

#: Decompressed size above which an archive is refused (guards against zip bombs).
DEFAULT_MAX_UNCOMPRESSED_BYTES = 1 << 30


def _member_name(names: list[str], key: str) -> str | None:
    for name in (f"{key}.npy", key):
        if name in names:
            return name
    return None


def read_npy_header(handle) -> tuple[tuple[int, ...], np.dtype]:
    """The shape and dtype a .npy stream's header declares, read without its data.
    Raises ``ValueError`` for a format version other than 1.0 or 2.0 (or a bad header)."""
    version = npy_format.read_magic(handle)
    if version == (1, 0):
        shape, _, dtype = npy_format.read_array_header_1_0(handle)
    elif version == (2, 0):
        shape, _, dtype = npy_format.read_array_header_2_0(handle)
    else:
        raise ValueError(f"uses .npy format version {version}, not 1.0 or 2.0")
    return shape, dtype


def _read_member(archive: zipfile.ZipFile, name: str, key: str) -> np.ndarray:
    """One array of the archive, checked against its own header before it is read."""
    info = archive.getinfo(name)
    with archive.open(info) as handle:
        try:
            shape, dtype = read_npy_header(handle)
        except ValueError as exc:
            raise ScanValidationError(key, str(exc)) from None
        if dtype.hasobject:
            raise ScanValidationError(key, "holds a pickled object array, which is never loaded")
        # A header can claim any shape; the member must actually hold that many bytes.
        claimed = math.prod(shape) * dtype.itemsize
        if claimed > info.file_size:
            raise ScanValidationError(
                key,
                f"header declares shape {shape} ({claimed} bytes) but the member holds "
                f"{info.file_size} bytes",
            )
    with archive.open(info) as handle:
        return npy_format.read_array(handle, allow_pickle=False)


def read_npz_bytes(
    data: bytes, max_uncompressed_bytes: int = DEFAULT_MAX_UNCOMPRESSED_BYTES
) -> PolarScan:
    """Parse and validate a scan archive held in memory.

    Raises :class:`ScanValidationError` naming the problem: not an npz archive, a
    damaged or unsupported one, an archive that expands beyond
    ``max_uncompressed_bytes``, a pickled object array, an array whose header does not
    match its data, a missing key, or arrays that break the contract.
    """
    if not zipfile.is_zipfile(io.BytesIO(data)):
        raise ScanValidationError("file", "is not an .npz archive (no zip structure)")
    arrays = {}
    key = "file"
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            members = archive.infolist()
            expanded = sum(member.file_size for member in members)
            if expanded > max_uncompressed_bytes:
                raise ScanValidationError(
                    "file",
                    f"expands to {expanded} bytes, over the limit of {max_uncompressed_bytes}",
                )
            names = [member.filename for member in members]
            for key in REQUIRED_KEYS + OPTIONAL_KEYS:
                name = _member_name(names, key)
                if name is None:
                    if key in REQUIRED_KEYS:
                        raise ScanValidationError(key, "required key is missing from the archive")
                    continue
                arrays[key] = _read_member(archive, name, key)
    except ScanValidationError:
        raise
    except Exception as exc:  # noqa: BLE001 - untrusted bytes: any failure is a bad upload
        raise ScanValidationError(key, f"cannot be read: {type(exc).__name__}: {exc}") from exc
    return PolarScan(**arrays)


def read_npz(path: str | Path, **kwargs) -> PolarScan:
    """Read a scan archive from disk (see :func:`read_npz_bytes`)."""
    return read_npz_bytes(Path(path).read_bytes(), **kwargs)


def scan_to_npz_bytes(scan: PolarScan) -> bytes:
    """Serialise a scan to the .npz contract (compressed, no pickle)."""
    arrays = {"range": scan.range, "theta": scan.theta, "phi": scan.phi}
    arrays["c"] = np.float64(scan.c)
    arrays["epsilon"] = np.float64(scan.epsilon)
    if scan.reflectance is not None:
        arrays["reflectance"] = scan.reflectance
    if scan.min_range is not None:
        arrays["min_range"] = np.float64(scan.min_range)
    if scan.max_range is not None:
        arrays["max_range"] = np.float64(scan.max_range)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def write_npz(scan: PolarScan, path: str | Path) -> Path:
    """Write a scan archive atomically (temp file + fsync + rename)."""
    return write_bytes_atomic(Path(path), scan_to_npz_bytes(scan))
