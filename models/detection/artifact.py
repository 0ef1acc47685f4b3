"""A trained detector on disk: ``MODEL.npz`` (every array) + ``MODEL.json`` (metadata).
RGB-D recognizers use the same container with their own format name.

The archive holds the fragment dictionary (``fragments/*``), the JointBoost stumps
(``jointboost/*``), the per-label box sizes, class and view maps, the pyramid scales and
a ``metadata`` JSON document (classes, views, detection defaults, training
configuration, the training dataset's SHA-256). The sidecar ``MODEL.json`` repeats the
metadata for people and services that should not open the archive, plus the archive's
own SHA-256, which :func:`load_detector` checks. Nothing is pickled: arrays are plain
numeric/boolean/unicode ``.npy`` members read with ``allow_pickle=False``.

The archive is written deterministically (fixed member order and timestamps), so the
same detector always gives the same bytes and the same SHA-256.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from models.atomic_write import write_bytes_atomic

#: ``metadata["format"]`` of a detector archive, and the version this code writes.
#: Version 2 added ``fragments/mask_radius`` (features depend on it, so a reader that
#: ignored it would compute other features); version 1 files read as radius 0. Version 3
#: added the optional ``calibration/*`` members (they change what ``score`` means and
#: how detections rank, so an older reader must refuse them, not ignore them); a
#: detector without them is still written as version 2. Version 4 added the optional
#: ``height_gates`` (they remove detections; an older reader would keep them), and a
#: detector without them is written as version 2 or 3. Version 5 added
#: ``fragments/n_channels``, fragments of a multi-channel image (an older reader would
#: refuse their filter indices, or misread a two-channel image); a one-channel detector
#: is written as version 2, 3 or 4. Version 6 added ``fragments/kind``, metric probes
#: among the fragments (an older reader would correlate them as 1 x 1 fragments); a
#: detector without probes is written as version 5 or older.
FORMAT = "scandet.detector"
FORMAT_VERSION = 6
READABLE_VERSIONS = (1, 2, 3, 4, 5, 6)

#: Zip timestamps are fixed so that equal detectors give equal bytes.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


class ArtifactError(ValueError):
    """A detector file that cannot be loaded, with the reason."""


def sidecar_path(path) -> Path:
    """``MODEL.json`` beside ``MODEL.npz``."""
    return Path(path).with_suffix(".json")


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """A deflated ``.npz`` of ``arrays`` (sorted names, fixed timestamps, no pickle)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name in sorted(arrays):
            array = np.asarray(arrays[name])
            if array.dtype.hasobject:
                raise TypeError(f"array {name!r} has dtype object; it would need pickle")
            member = io.BytesIO()
            np.lib.format.write_array(member, array, allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, member.getvalue())
    return buffer.getvalue()


def _noun(format: str) -> str:
    """What a format's files hold, for messages: ``scandet.detector`` -> ``detector``."""
    return format.rsplit(".", 1)[-1]


def write_artifact(
    path,
    arrays: dict[str, np.ndarray],
    metadata: dict,
    version: int = FORMAT_VERSION,
    format: str = FORMAT,
) -> str:
    """Write ``path`` (.npz: ``arrays`` + ``metadata`` as JSON, ``format`` version
    ``version``) and its sidecar JSON (``metadata`` + ``npz_sha256``), each atomically;
    returns the archive's SHA-256. The same container holds detectors and (with
    ``format="scandet.recognizer"``) RGB-D recognizers."""
    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"a {_noun(format)} file must end in .npz, got {path.name!r}")
    if format == FORMAT and version not in READABLE_VERSIONS:
        raise ValueError(f"unknown detector format version {version}")
    # The arguments name the format, whatever a re-written file's metadata said.
    header = {"format": format, "format_version": version}
    metadata = {**header, **{k: v for k, v in metadata.items() if k not in header}}
    document = json.dumps(metadata, sort_keys=True)
    data = npz_bytes({**arrays, "metadata": np.array(document)})
    digest = sha256_bytes(data)
    write_bytes_atomic(path, data)
    sidecar = {**metadata, "npz_sha256": digest}
    write_bytes_atomic(sidecar_path(path), (json.dumps(sidecar, indent=1) + "\n").encode())
    return digest


def read_artifact(
    path, formats: dict[str, tuple[int, ...]] | None = None
) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays and metadata of an archive written by :func:`write_artifact` whose
    format is one of ``formats`` (format -> readable versions; default: detectors), in
    one read. Errors before the format is known name the first format's kind.

    When the sidecar JSON exists its ``npz_sha256`` must match the archive's bytes (a
    model file replaced or damaged after training is refused). Raises
    :class:`ArtifactError` naming the file and the problem.
    """
    formats = {FORMAT: READABLE_VERSIONS} if formats is None else formats
    path, noun = Path(path), _noun(next(iter(formats)))
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ArtifactError(f"{path}: cannot read {noun}: {error.strerror or error}") from None
    sidecar = sidecar_path(path)
    if sidecar.exists():
        try:
            document = json.loads(sidecar.read_text())
            if not isinstance(document, dict):
                raise ValueError("not a JSON object")
            expected = document.get("npz_sha256")
        except (OSError, ValueError) as error:
            raise ArtifactError(f"{sidecar}: not a {noun} sidecar JSON ({error})") from None
        if expected != sha256_bytes(data):
            raise ArtifactError(
                f"{path}: SHA-256 {sha256_bytes(data)[:12]}... does not match "
                f"{sidecar.name} ({str(expected)[:12]}...): the archive was changed"
            )
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as error:
        raise ArtifactError(f"{path}: not a {noun} archive ({error})") from None
    if "metadata" not in arrays:
        raise ArtifactError(f"{path}: not a {noun} archive (no metadata)")
    try:
        metadata = json.loads(str(arrays.pop("metadata")))
    except ValueError as error:
        raise ArtifactError(f"{path}: metadata is not JSON ({error})") from None
    if not isinstance(metadata, dict):
        raise ArtifactError(f"{path}: metadata is not a JSON object")
    found = metadata.get("format")
    if found not in formats:
        expected = " or ".join(map(repr, formats))
        raise ArtifactError(f"{path}: format {found!r}, expected {expected}")
    if metadata.get("format_version") not in formats[found]:
        raise ArtifactError(
            f"{path}: {_noun(found)} format version {metadata.get('format_version')!r}; "
            f"this scandet reads versions {', '.join(map(str, formats[found]))}"
        )
    return arrays, metadata


def prefixed(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """``{prefix/name: array}``."""
    return {f"{prefix}/{name}": value for name, value in arrays.items()}


def unprefixed(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The members ``prefix/name`` as ``{name: array}``."""
    start = f"{prefix}/"
    return {name[len(start) :]: value for name, value in arrays.items() if name.startswith(start)}


def dataset_digest(files) -> str:
    """SHA-256 over the training files' names and contents, in the given order: the
    ``dataset.sha256`` of a detector, which changes when any image or annotation does."""
    digest = hashlib.sha256()
    for file in files:
        file = Path(file)
        digest.update(file.name.encode() + b"\0")
        digest.update(hashlib.sha256(file.read_bytes()).digest())
    return digest.hexdigest()
