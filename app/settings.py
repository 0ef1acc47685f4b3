"""Service configuration, read from ``SCANDET_*`` environment variables and validated.

Every field can be set as ``SCANDET_<FIELD>`` (e.g. ``SCANDET_DATA_DIR=/srv/scandet``)
or passed to ``Settings(...)`` directly. Relative paths are resolved against the
working directory when the settings are built, so a running service never depends on
a later ``chdir``.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from pydantic import Field, NonNegativeInt, PositiveFloat, PositiveInt, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import ArgumentError

from models.detection.detector import mirrors_cleanly
from models.detection.images import IMAGE_CHANNELS
from models.detection.training import TRAINING_DEFAULTS
from workers.tasks import check_training_options

MIB = 1 << 20
GIB = 1 << 30

#: What the service trains its detectors with (the ``default`` one and those of
#: ``POST /v1/datasets/{name}/trainings``) unless their options say otherwise: BA and
#: depth with the height above the floor, read by metric probes beside the fragments,
#: 600 rounds at shrinkage 0.25, scores calibrated per pyramid level, score maps
#: averaged with the mirrored image's and every stage trained on the mirror images of the
#: scans as well: 0.52-0.54 whole-scan mAP as served against 0.50 without the mirrored
#: scans, 0.48 without the mirror, 0.38 without the probes and 0.33 for the paper's 150
#: rounds (docs/DETECTION.md, "The service's default detector"); ``scandet train`` keeps
#: the paper's BA recipe. See :func:`with_service_defaults`.
SERVICE_TRAINING_DEFAULTS: dict[str, Any] = {
    "image_kind": "bearing_angle+depth+height",
    "probes": True,
    "n_rounds": 600,
    "learning_rate": 0.25,
    "calibrate": True,
    "mirror_average": True,
    "mirror_scans": True,
}

#: Service defaults that hold only together: 150 rounds at shrinkage 0.25 seldom reach
#: the peak threshold (a detector that never fires), 600 at full steps generalise worse
#: than 600 at 0.25 (docs/DETECTION.md, "Additions to the paper").
SHRINKAGE_RECIPE = ("n_rounds", "learning_rate")

#: The service's image when a training turns the probes off (the height channel is
#: there for the probes): session 18's default.
IMAGE_WITHOUT_PROBES = "bearing_angle+depth"


def with_service_defaults(options: dict[str, Any]) -> dict[str, Any]:
    """Training ``options`` over :data:`SERVICE_TRAINING_DEFAULTS`. Options that set
    one key of :data:`SHRINKAGE_RECIPE` but not the other get the paper's value of the
    other (``TRAINING_DEFAULTS``), not the service's: ``{"n_rounds": 150}`` is the
    paper's 150 full rounds. The image and the probes go together as well: an
    ``image_kind`` without ``probes`` gets probes only if it has the height channel, and
    ``{"probes": false}`` without an ``image_kind`` gets :data:`IMAGE_WITHOUT_PROBES`.
    A multiview training (``n_views``) is not mirror-averaged unless it asks to be (and
    is then refused)."""
    defaults = dict(SERVICE_TRAINING_DEFAULTS)
    if any(key in options for key in SHRINKAGE_RECIPE):
        defaults.update({key: TRAINING_DEFAULTS[key] for key in SHRINKAGE_RECIPE})
    if "image_kind" in options and "probes" not in options:
        kind = options["image_kind"]  # an unknown one is left for check_training_options
        defaults["probes"] = isinstance(kind, str) and "height" in IMAGE_CHANNELS.get(kind, ())
    if options.get("probes") is False and "image_kind" not in options:
        defaults["image_kind"] = IMAGE_WITHOUT_PROBES
    if not mirrors_cleanly(options.get("n_views")):
        defaults["mirror_average"] = False
    return {**defaults, **options}


def _default_database_url(data: dict) -> str:
    """SQLite file ``<data_dir>/scandet.db``."""
    return URL.create("sqlite", database=str(data["data_dir"] / "scandet.db")).render_as_string()


class Settings(BaseSettings):
    """Validated service settings; see the module docstring for how they are read."""

    model_config = SettingsConfigDict(env_prefix="SCANDET_", frozen=True)

    data_dir: Path = Field(
        default=Path("data"),
        description="Folder holding the default database and blob store; made absolute.",
    )
    database_url: str = Field(
        default_factory=_default_database_url,
        description="SQLAlchemy URL; defaults to the SQLite file <data_dir>/scandet.db.",
    )
    blob_dir: Path = Field(
        default_factory=lambda data: data["data_dir"] / "blobs",
        description="Root of the content-addressed blob store; defaults to <data_dir>/blobs.",
    )
    host: str = Field(default="127.0.0.1", min_length=1, description="Interface to bind.")
    port: int = Field(default=8000, ge=1, le=65535, description="TCP port to bind.")
    max_upload_bytes: PositiveInt = Field(
        default=256 * MIB, description="Largest accepted request body, bytes (else 413)."
    )
    max_json_bytes: PositiveInt = Field(
        default=16 * MIB, description="Largest accepted JSON request body, bytes (else 413)."
    )
    max_uncompressed_bytes: PositiveInt = Field(
        default=GIB, description="Largest decompressed size of an uploaded .npz, bytes."
    )
    max_scan_cells: PositiveInt = Field(
        default=1 << 22,
        description="Largest accepted scan, n_rot x n_beam cells (else 422). Bounds the "
        "work of one image request: hole filling is linear in the cells, ~5 s at the default.",
    )
    max_frame_pixels: PositiveInt = Field(
        default=1 << 22,
        description="Largest accepted RGB-D frame, width x height pixels (else 422); "
        "checked before any image is decoded. A Kinect frame is 640 x 480.",
    )
    sqlite_busy_timeout_ms: NonNegativeInt = Field(
        default=5000, description="How long SQLite waits for a lock before failing, ms."
    )
    dask_scheduler: str | None = Field(
        default=None,
        description="Address of a Dask scheduler (tcp://host:8786) to run tasks on; its "
        "workers must mount the data folder at the same path. Unset: a local pool.",
    )
    pool_workers: PositiveInt = Field(
        default=2, description="Worker processes of the local pool (without dask_scheduler)."
    )
    detect_timeout_s: PositiveFloat = Field(
        default=300.0, description="How long a detection request waits for its task, s (504)."
    )
    detector_dir: Path = Field(
        default_factory=lambda data: data["data_dir"] / "detectors",
        description="Stored detector files; defaults to <data_dir>/detectors.",
    )
    bootstrap_detector: bool = Field(
        default=True,
        description="At start-up, train the 'default' detector on a simulated dut3d dataset "
        "when there is none (a few minutes, in the worker pool).",
    )
    bootstrap_scenes: PositiveInt = Field(
        default=400, description="Scans of the simulated dataset the default detector uses."
    )
    bootstrap_seed: NonNegativeInt = Field(
        default=0, description="Seed of the simulated dataset and of the default's training."
    )
    bootstrap_difficult: float = Field(
        default=0.5,
        ge=0,
        le=1,
        description="The simulated dataset flags an object difficult (not trained on) when "
        "less than this share of it is in view, as `scandet simulate --difficult`; 0 flags "
        "none. Training without them lifts the default's whole-scan mAP (docs/DETECTION.md).",
    )
    bootstrap_training: dict[str, Any] = Field(
        default_factory=dict,
        description="Training options of the default detector (JSON object), over "
        "SERVICE_TRAINING_DEFAULTS and the paper's defaults (with_service_defaults), e.g. "
        '{"n_rounds": 150, "calibrate": false} (the paper\'s rounds), {"mirror_average": '
        'false} (half the work of the voting stage), {"mirror_scans": false} (half the fit), '
        '{"reclassify": {"n_rounds": 300}} or {"image_kind": "bearing_angle"}.',
    )

    @field_validator("data_dir", "blob_dir", "detector_dir", mode="before")
    @classmethod
    def _reject_empty_path(cls, value: object) -> object:
        # Path("") silently means the working directory; an empty variable is a mistake.
        if isinstance(value, str) and not value.strip():
            raise ValueError("must not be empty")
        return value

    @field_validator("data_dir", "blob_dir", "detector_dir")
    @classmethod
    def _resolve_directory(cls, value: Path) -> Path:
        value = value.expanduser().resolve()
        if value.exists() and not value.is_dir():
            raise ValueError(f"{value} exists and is not a directory")
        return value

    @field_validator("dask_scheduler", mode="before")
    @classmethod
    def _empty_scheduler_is_local(cls, value: object) -> object:
        return None if isinstance(value, str) and not value.strip() else value

    @field_validator("bootstrap_training")
    @classmethod
    def _check_training_options(cls, value: dict[str, Any]) -> dict[str, Any]:
        # Checked here, not minutes into the first start's training.
        value = with_service_defaults(value)
        check_training_options(value)
        return value

    @field_validator("database_url")
    @classmethod
    def _check_database_url(cls, value: str) -> str:
        try:
            url = make_url(value)
        except ArgumentError as exc:
            raise ValueError(f"is not a valid SQLAlchemy URL: {value!r}") from exc
        if url.get_backend_name() == "sqlite" and url.database in (None, "", ":memory:"):
            # Each pooled connection would see its own empty in-memory database.
            raise ValueError("must name a SQLite file, not an in-memory database")
        return value


@lru_cache
def get_settings() -> Settings:
    """The settings from the environment, read once per process.

    :func:`app.main.create_app` falls back to this when given no settings; tests build
    their own ``Settings(...)`` and pass it to ``create_app`` instead (call
    ``get_settings.cache_clear()`` after changing the environment).
    """
    return Settings()
