"""Detector versions: registering stored detector files, finding the one a request
names, and training the ``default`` detector when the service first starts.

A detector is named ``NAME:VERSION``; versions are immutable and numbered from 1. A
request naming only ``NAME`` gets its highest version; ``NAME:ALIAS`` (e.g.
``default:production``) gets the version the alias points to, which clients move.
"""

from __future__ import annotations

import io
import json
import logging
import re
import tempfile
import uuid
import zipfile
from collections.abc import Callable
from pathlib import Path

from sqlalchemy.orm import Session, sessionmaker

from app.dispatcher import Dispatcher
from app.errors import ConflictError, NotFoundError, NotReadyError, RejectedError
from app.repositories import detectors as detectors_repo
from app.repositories import jobs as jobs_repo
from app.settings import Settings
from app.tables import DetectorAliasRow, DetectorRow, JobRow
from models.atomic_write import write_bytes_atomic
from models.detection.artifact import FORMAT as DETECTOR_FORMAT
from models.detection.artifact import (
    READABLE_VERSIONS,
    ArtifactError,
    read_artifact,
    sha256_bytes,
    sidecar_path,
)
from models.detection.detector import Detector
from models.rgbd.recognition import FORMAT as RECOGNIZER_FORMAT
from models.rgbd.recognition import FORMAT_VERSION as RECOGNIZER_VERSION
from models.rgbd.recognition import Recognizer
from workers.tasks import (
    BOOTSTRAP_PRESET,
    SCRATCH_PREFIX,
    store_detector_files,
    train_default_detector,
)

logger = logging.getLogger(__name__)

#: The detector a detection request uses unless it names another.
DEFAULT_DETECTOR = "default"
#: ``jobs.kind`` of the start-up training of the default detector.
BOOTSTRAP_JOB = "bootstrap-default-detector"
#: Detector names: lowercase letters, digits, ``.``, ``_`` and ``-``; 1-64 characters.
NAME_PATTERN = r"[a-z0-9][a-z0-9._-]{0,63}"
#: Aliases start with a letter, so that they never read as a version.
ALIAS_PATTERN = r"[a-z][a-z0-9._-]{0,63}"
#: ``NAME``, ``NAME:VERSION`` or ``NAME:ALIAS``.
REFERENCE_PATTERN = rf"^{NAME_PATTERN}(:([1-9][0-9]{{0,8}}|{ALIAS_PATTERN}))?$"
#: What a client is told to wait while the default detector trains, s.
BOOTSTRAP_RETRY_AFTER_S = 60
#: The model files an upload may be: detectors first (errors before the format is known
#: speak of a detector), then RGB-D recognizers.
UPLOADABLE_FORMATS = {DETECTOR_FORMAT: READABLE_VERSIONS, RECOGNIZER_FORMAT: (RECOGNIZER_VERSION,)}


def model_kind(metadata: dict) -> str:
    """``"recognizer"`` for an RGB-D recognizer's sidecar, else ``"detector"``."""
    return "recognizer" if metadata.get("format") == RECOGNIZER_FORMAT else "detector"


def detector_file(settings: Settings, row: DetectorRow) -> Path:
    """The stored .npz of ``row`` (its sidecar is beside it)."""
    return settings.detector_dir / f"{row.npz_sha256}.npz"


def register_detector(
    session: Session, name: str, model: Path, job_id: str | None = None
) -> DetectorRow:
    """Add the stored detector file ``model`` as the next version of ``name``."""
    if not re.fullmatch(NAME_PATTERN, name):
        raise ValueError(f"detector name {name!r} does not match {NAME_PATTERN}")
    metadata = json.loads(sidecar_path(model).read_text())
    kind = model_kind(metadata)
    if name == DEFAULT_DETECTOR and kind != "detector":
        raise RejectedError(f"the name {DEFAULT_DETECTOR} is for laser detectors, not a {kind}")
    row = DetectorRow(
        name=name, npz_sha256=metadata["npz_sha256"], metadata_json=metadata, job_id=job_id
    )
    # Insert first, then look at the other versions: reading before the write would
    # start a read transaction that SQLite cannot upgrade once another upload committed.
    # A conflict raises, and the request's rollback removes the row.
    row = detectors_repo.add_next_version(session, row)
    check_name_kind(session, name, kind, before=row.version)
    return row


def check_name_kind(session: Session, name: str, kind: str, before: int | None = None) -> None:
    """A name holds models of one kind (and ``default`` detectors, :func:`register_detector`):
    the versions a request naming ``NAME`` may get are all of the kind it expects. Looks
    at the versions below ``before`` (default: all). Raises :class:`ConflictError`."""
    if before is not None:
        previous = detectors_repo.get(session, name, before - 1) if before > 1 else None
    else:
        previous = detectors_repo.latest(session, name)
    if previous is not None and model_kind(previous.metadata_json) != kind:
        raise ConflictError(
            f"{name} holds {model_kind(previous.metadata_json)}s; a {kind} needs another name"
        )


def registering(name: str) -> Callable[[Session, JobRow, dict], dict]:
    """The ``on_success`` of a training job (:meth:`Dispatcher.start_job`): register the
    detector its summary names as the next version of ``name``, and return the summary
    with ``detector: "NAME:VERSION"`` as the job's result."""

    def register(session: Session, job: JobRow, summary: dict) -> dict:
        row = register_detector(session, name, Path(summary["model"]), job.id)
        return {**summary, "detector": f"{row.name}:{row.version}"}

    return register


def upload_detector(session: Session, settings: Settings, name: str, data: bytes) -> DetectorRow:
    """Validate an uploaded detector archive (``MODEL.npz`` as ``scandet train`` writes
    it) or RGB-D recognizer (as ``scandet train-recognizer`` writes it), store it with a
    sidecar rebuilt from its embedded metadata, and register it as the next version of
    ``name``. Raises :class:`RejectedError` (nothing registered) when the bytes are not a
    whole detector or recognizer this scandet can load."""
    _check_expanded_size(data, settings.max_uncompressed_bytes)
    with tempfile.TemporaryDirectory(dir=settings.detector_dir, prefix=SCRATCH_PREFIX) as scratch:
        path = Path(scratch) / "upload.npz"
        write_bytes_atomic(path, data)
        try:
            _, metadata = read_artifact(path, UPLOADABLE_FORMATS)
            recognizer = metadata["format"] == RECOGNIZER_FORMAT
            sidecar = {**metadata, "npz_sha256": sha256_bytes(data)}
            write_bytes_atomic(sidecar_path(path), (json.dumps(sidecar, indent=1) + "\n").encode())
            # Every member present and well-formed:
            (Recognizer.load if recognizer else Detector.load)(path)
        except Exception as exc:  # noqa: BLE001 - untrusted bytes: any failure is a bad upload
            reason = str(exc) if isinstance(exc, ArtifactError) else f"{type(exc).__name__}: {exc}"
            raise RejectedError(reason.replace(str(path), "the upload")) from None
        stored = store_detector_files(path, settings.detector_dir)
    return register_detector(session, name, stored)


def _check_expanded_size(data: bytes, max_uncompressed_bytes: int) -> None:
    # Before anything is decompressed: a small archive can expand without bound.
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            expanded = sum(member.file_size for member in archive.infolist())
    except (zipfile.BadZipFile, ValueError) as exc:
        raise RejectedError(f"the upload is not a detector archive (.npz): {exc}") from None
    if expanded > max_uncompressed_bytes:
        raise RejectedError(
            f"the upload expands to {expanded} bytes, over the limit of {max_uncompressed_bytes} "
            "(SCANDET_MAX_UNCOMPRESSED_BYTES)"
        )


def find_detector(session: Session, reference: str, kind: str = "detector") -> DetectorRow:
    """The detector ``NAME:VERSION``, the version ``NAME:ALIAS`` points to, or the
    highest version of ``NAME``; it must be of ``kind`` (``"detector"`` or
    ``"recognizer"``, :func:`model_kind`).

    Raises :class:`NotReadyError` while the default detector is being trained, or when
    its training failed, :class:`NotFoundError` for an unknown name, version or alias,
    and :class:`RejectedError` for a model of the other kind.
    """
    name, _, suffix = reference.partition(":")
    if suffix and not suffix.isdigit():
        alias = detectors_repo.get_alias(session, name, suffix)
        if alias is None:
            raise NotFoundError(f"no alias {suffix} of detector {name}")
        suffix = str(alias.version)
    row = (
        detectors_repo.get(session, name, int(suffix))
        if suffix
        else detectors_repo.latest(session, name)
    )
    if row is not None:
        found = model_kind(row.metadata_json)
        if found != kind:
            use = "/v1/frames/recognitions" if found == "recognizer" else "/v1/detect"
            raise RejectedError(
                f"{row.name}:{row.version} is a {found}, not a {kind}; it runs on {use}"
            )
        return row
    if name == DEFAULT_DETECTOR and not suffix:
        job = jobs_repo.latest(session, BOOTSTRAP_JOB)
        if job is not None and job.status == jobs_repo.RUNNING:
            raise NotReadyError(
                f"the default detector is being trained (job {job.id}, started "
                f"{job.created_at:%Y-%m-%d %H:%M:%S} UTC); try again in a few minutes",
                retry_after_s=BOOTSTRAP_RETRY_AFTER_S,
            )
        if job is not None and job.status == jobs_repo.FAILED:
            raise NotReadyError(
                f"training the default detector failed (job {job.id}): {job.error}; "
                "restart the service to try again"
            )
    raise NotFoundError(f"no {kind} {reference}")


def set_alias(
    session: Session, name: str, alias: str, version: int
) -> tuple[DetectorAliasRow, bool]:
    """Point ``NAME:ALIAS`` at ``version`` of ``name`` (which must exist); returns the
    alias and whether it is new."""
    if detectors_repo.get(session, name, version) is None:
        raise NotFoundError(f"no detector {name}:{version}")
    row = detectors_repo.get_alias(session, name, alias)
    created = row is None
    if created:
        row = DetectorAliasRow(name=name, alias=alias)
        session.add(row)
    row.version = version
    session.flush()
    return row, created


#: The name of a stored model file: its archive's SHA-256 (:func:`detector_file`).
_STORED_FILE = re.compile(r"(?P<digest>[0-9a-f]{64})\.(npz|json)")


def remove_unregistered_files(session: Session, detector_dir: Path) -> list[Path]:
    """Remove the stored model files (``<SHA-256>.npz`` / ``.json``) of ``detector_dir``
    that no detector version refers to, and return them. A training task cancelled, or
    cut off by a restart, while it ran still stores its file (Dask cannot stop a running
    task), and nothing registers it; call this when no job of this service runs."""
    kept = detectors_repo.stored_digests(session)
    removed = []
    for path in sorted(Path(detector_dir).iterdir()):
        match = _STORED_FILE.fullmatch(path.name)
        if match and path.is_file() and match["digest"] not in kept:
            try:
                path.unlink(missing_ok=True)
            except OSError as error:  # e.g. a shared folder owned by another user
                logger.warning("cannot remove the unregistered %s: %s", path, error)
                continue
            removed.append(path)
    if removed:
        logger.info("removed %d stored files no detector version refers to", len(removed))
    return removed


def start_service_jobs(
    session_factory: sessionmaker[Session], dispatcher: Dispatcher, settings: Settings
) -> JobRow | None:
    """At start-up: mark the jobs a previous run left running as failed, remove the
    stored files no version refers to (:func:`remove_unregistered_files`), then start
    training the default detector if there is none and ``settings`` asks for it.
    Returns the training job, or None."""
    with session_factory() as session:
        jobs_repo.fail_running(session, "interrupted: the service stopped while it ran")
        remove_unregistered_files(session, settings.detector_dir)
        if not settings.bootstrap_detector or detectors_repo.latest(session, DEFAULT_DETECTOR):
            session.commit()
            return None
        params = {
            "preset": BOOTSTRAP_PRESET,
            "scenes": settings.bootstrap_scenes,
            "seed": settings.bootstrap_seed,
            "difficult": settings.bootstrap_difficult,
            "training": settings.bootstrap_training,
        }
        job = JobRow(
            id=uuid.uuid4().hex, kind=BOOTSTRAP_JOB, status=jobs_repo.RUNNING, params=params
        )
        session.add(job)
        session.commit()
    args = (
        str(settings.data_dir / "datasets"),
        str(settings.detector_dir),
        settings.bootstrap_scenes,
        settings.bootstrap_seed,
        settings.bootstrap_training,
        settings.bootstrap_difficult,
    )
    dispatcher.start_job(job.id, train_default_detector, args, registering(DEFAULT_DETECTOR))
    return job
