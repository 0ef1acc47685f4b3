"""The native scan archive (.npz), read without pickle and written atomically.

Keys (DESIGN.md): ``range`` (n_rot, n_beam), ``theta`` (n_beam,), ``phi`` (n_rot,),
optional ``reflectance`` (n_rot, n_beam), optional scalars ``c``, ``epsilon`` and the
scandet extensions ``min_range`` / ``max_range`` (metres). Other keys are ignored.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from models.atomic_write import write_bytes_atomic
from models.scan.polar import PolarScan, ScanValidationError

REQUIRED_KEYS = ("range", "theta", "phi")
OPTIONAL_KEYS = ("reflectance", "c", "epsilon", "min_range", "max_range")

#: Decompressed size above which an archive is refused (guards against zip bombs).
DEFAULT_MAX_UNCOMPRESSED_BYTES = 1 << 30


def read_npz_bytes(
    data: bytes, max_uncompressed_bytes: int = DEFAULT_MAX_UNCOMPRESSED_BYTES
) -> PolarScan:
    """Parse and validate a scan archive held in memory.

    Raises :class:`ScanValidationError` naming the problem: not an npz archive, an
    archive that expands beyond ``max_uncompressed_bytes``, a pickled object array,
    a missing key, or arrays that break the contract.
    """
    if not zipfile.is_zipfile(io.BytesIO(data)):
        raise ScanValidationError("file", "is not an .npz archive (no zip structure)")
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            members = archive.infolist()
    except zipfile.BadZipFile as exc:
        raise ScanValidationError("file", f"is a damaged .npz archive: {exc}") from exc
    expanded = sum(member.file_size for member in members)
    if expanded > max_uncompressed_bytes:
        raise ScanValidationError(
            "file", f"expands to {expanded} bytes, over the limit of {max_uncompressed_bytes}"
        )
    try:
        archive = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, zipfile.BadZipFile) as exc:
        raise ScanValidationError("file", f"is not a readable .npz archive: {exc}") from exc
    with archive:
        missing = [key for key in REQUIRED_KEYS if key not in archive.files]
        if missing:
            raise ScanValidationError(missing[0], "required key is missing from the archive")
        arrays = {}
        for key in REQUIRED_KEYS + OPTIONAL_KEYS:
            if key not in archive.files:
                continue
            try:
                arrays[key] = archive[key]
            except ValueError as exc:
                # numpy refuses object arrays when allow_pickle=False.
                raise ScanValidationError(
                    key, "holds a pickled object array, which is never loaded"
                ) from exc
            except (OSError, zipfile.BadZipFile, EOFError) as exc:
                raise ScanValidationError(key, f"cannot be read: {exc}") from exc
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
