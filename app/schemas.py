"""Public JSON shapes of the API (what clients receive), separate from the tables."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from app.services.detectors import NAME_PATTERN, REFERENCE_PATTERN, model_kind
from app.tables import (
    DatasetItemRow,
    DetectionRow,
    DetectorRow,
    EvaluationRow,
    FrameRow,
    RecognitionRow,
    ScanRow,
)
from models.detection.detector import DEFAULT_SOURCE_VIEWS, GATES
from workers.detectors import PROTOCOLS, THRESHOLD_LIMIT, DetectionOptions, check_protocol


class AngleSpan(BaseModel):
    """Extent of one scan axis, degrees."""

    min_deg: float
    max_deg: float
    step_deg: float = Field(description="Median step between neighbouring angles, degrees.")


class RangeSpan(BaseModel):
    """Smallest and largest valid range, metres."""

    min: float
    max: float


class ScanMetadata(BaseModel):
    """Summary of a validated scan (`PolarScan.metadata()`)."""

    n_rot: int = Field(description="Platform rotation angles (file rows).")
    n_beam: int = Field(description="Beams per scan line (file columns).")
    image_height: int = Field(description="Rows of every image of the scan (= n_beam).")
    image_width: int = Field(description="Columns of every image of the scan (= n_rot).")
    theta: AngleSpan = Field(description="Beam angles in the scanning plane.")
    phi: AngleSpan = Field(description="Platform rotation angles.")
    c_m: float = Field(description="Optical-centre offset from the rotation axis, metres.")
    epsilon_deg: float = Field(description="Angular offset of the scanning plane, degrees.")
    min_range_m: float | None = Field(description="Returns nearer than this are invalid, m.")
    max_range_m: float | None = Field(description="Returns farther than this are invalid, m.")
    has_reflectance: bool
    valid_fraction: float = Field(description="Fraction of (rotation, beam) cells with a return.")
    range_m: RangeSpan


class ScanPublic(BaseModel):
    """A stored scan."""

    id: str = Field(description="SHA-256 of the uploaded bytes, 64 lowercase hex characters.")
    size_bytes: int = Field(description="Size of the uploaded .npz, bytes.")
    created_at: datetime = Field(description="When the scan was first stored (UTC).")
    metadata: ScanMetadata

    @classmethod
    def from_row(cls, row: ScanRow) -> ScanPublic:
        return cls(
            id=row.id,
            size_bytes=row.size_bytes,
            created_at=row.created_at,
            metadata=ScanMetadata.model_validate(row.metadata_json),
        )


class ScanSummary(BaseModel):
    """A stored scan in a listing."""

    model_config = ConfigDict(from_attributes=True)

    id: str
    n_rot: int
    n_beam: int
    created_at: datetime


class ScansPublic(BaseModel):
    """A page of stored scans, oldest first."""

    data: list[ScanSummary]
    count: int = Field(description="Number of stored scans in total, over all pages.")


class Box3D(BaseModel):
    """An oriented 3-D box in the sensor frame: centre and extent (metres), yaw (rad)."""

    center: list[float] = Field(description="x, y, z of the centre, metres.")
    extent: list[float] = Field(description="Sizes along the box's own x, y, z, metres.")
    yaw: float = Field(description="Rotation about the vertical axis, radians.")


class RLEMask(BaseModel):
    """COCO uncompressed RLE: runs over the column-major mask, starting with zeros."""

    size: list[int] = Field(description="[rows, columns] of the full image.")
    counts: list[int]


class DetectedObject(BaseModel):
    """One detection: DESIGN.md's detection item."""

    label: str = Field(description="Class name (chair, monitor, desk, sofa, ...).")
    view: int | None = Field(description="View group of a multiview detector, else null.")
    score: float = Field(description="What detections are ranked by (calibrated or voting).")
    vote_score: float = Field(description="The Hough voting score F(x, c).")
    box: list[float] = Field(description="[x0, y0, x1, y1] in full-image pixels (x = column).")
    stage: Literal["vote", "reclassified", "rejected"] = Field(
        description="vote: kept by the voting stage; reclassified: accepted by the second "
        "stage; rejected: rejected by it and kept (keep_rejected), scored below every kept box."
    )
    low_confidence: bool = Field(description="Inside the band sent to the reclassifier.")
    points: int = Field(description="3-D points segmented as the object.")
    mask: RLEMask
    centroid: list[float] | None = Field(description="Mean of the object's points, metres.")
    box3d: Box3D | None


class DetectionRunSettings(BaseModel):
    """What a detection ran with: the detector's defaults and the request's options."""

    threshold: float = Field(description="Peak threshold on the voting score.")
    max_detections: int | None = Field(
        default=None,
        description="At most this many detections (the voting stage's best); null: no "
        "cap, as in results stored before the field existed.",
    )
    score_sigma: float | None = Field(
        default=None,
        description="The Gaussian (px at the normalised scale) that smoothed the score maps "
        "before their peaks were taken, the detector's (0: none); null in results stored "
        "before the field existed.",
    )
    mirror_average: bool | None = Field(
        default=None,
        description="Whether each score map was the mean of the image's and its mirror "
        "image's, the detector's; null in results stored before the field existed.",
    )
    gates: list[str] = Field(description="The gates applied (range, height).")
    reclassify: bool = Field(description="Whether the second stage ran.")
    calibrated: bool = Field(description="Whether scores are calibrated log-odds.")
    keep_rejected: bool = Field(
        default=False,
        description="Whether the boxes the second stage rejected were kept, ranked last "
        "(false in results stored before the field existed).",
    )


class DetectionPublic(BaseModel):
    """A stored detection result of one detector version on one scan."""

    id: int
    scan_id: str
    detector: str = Field(description="NAME:VERSION of the detector that ran.")
    created_at: datetime
    image_size: list[int] = Field(description="[width, height] of the scan's images, pixels.")
    detections: list[DetectedObject]
    settings: DetectionRunSettings | None = Field(
        default=None,
        description="What it ran with; null for results stored by earlier versions of the service.",
    )
    timings_ms: dict[str, float] = Field(description="image, detect and segment times, ms.")

    @classmethod
    def from_row(cls, row: DetectionRow) -> DetectionPublic:
        return cls(id=row.id, scan_id=row.scan_id, created_at=row.created_at, **row.result)


class DetectionsPublic(BaseModel):
    """The detection results stored for a scan, oldest first."""

    data: list[DetectionPublic]
    count: int


class DetectorPublic(BaseModel):
    """A detector version."""

    name: str
    version: int
    kind: str = Field(
        description="'detector' (laser scans, /v1/detect) or 'recognizer' (RGB-D frames, "
        "/v1/frames/recognitions)."
    )
    reference: str = Field(description="NAME:VERSION, as detection requests name it.")
    npz_sha256: str = Field(description="SHA-256 of the detector archive.")
    created_at: datetime
    job_id: str | None = Field(description="The job that trained it, if the service did.")
    classes: list[str]
    n_views: int | None = Field(description="Views per class of a multiview detector.")
    image_kind: str = Field(
        description="The image it works on: bearing_angle, depth, bearing_angle+depth "
        "(two channels) or bearing_angle+depth+height (three, the height for metric "
        "probes) scan images, rgbd frames."
    )
    two_stage: bool = Field(description="Whether it reclassifies low-confidence boxes.")
    calibrated: bool = Field(description="Whether its scores are calibrated log-odds.")
    metadata: dict[str, Any] = Field(description="The whole sidecar JSON of the archive.")

    @classmethod
    def from_row(cls, row: DetectorRow) -> DetectorPublic:
        meta = row.metadata_json
        return cls(
            name=row.name,
            version=row.version,
            kind=model_kind(meta),
            reference=f"{row.name}:{row.version}",
            npz_sha256=row.npz_sha256,
            created_at=row.created_at,
            job_id=row.job_id,
            classes=meta["classes"],
            n_views=meta.get("n_views"),
            image_kind=meta["image_kind"],
            two_stage=meta.get("reclassification") is not None,
            calibrated=meta.get("calibration") is not None,
            metadata=meta,
        )


class DetectorsPublic(BaseModel):
    """Every detector version, by name, then version."""

    data: list[DetectorPublic]
    count: int


class DetectorAliasUpdate(BaseModel):
    version: int = Field(ge=1, description="The version the alias points to.")


class DetectorAliasPublic(BaseModel):
    """``NAME:ALIAS`` and the version it points to."""

    model_config = ConfigDict(from_attributes=True)

    name: str
    alias: str
    version: int
    updated_at: datetime


class DetectorAliasesPublic(BaseModel):
    data: list[DetectorAliasPublic]
    count: int


class JobProgress(BaseModel):
    """A task's latest progress report."""

    stage: str = Field(description="What it is doing, e.g. boosting.")
    done: int = Field(description="Steps of the stage done, 1..total.")
    total: int = Field(description="Steps of the stage.")
    at: datetime = Field(description="When the service received the report.")


class JobPublic(BaseModel):
    """A long task run by the worker pool."""

    model_config = ConfigDict(from_attributes=True)

    id: str
    kind: str = Field(description="What it does, e.g. bootstrap-default-detector.")
    status: Literal["running", "succeeded", "failed"]
    params: dict[str, Any]
    result: dict[str, Any] | None = Field(description="What it returned, once succeeded.")
    error: str | None = Field(description="Why it failed.")
    progress: JobProgress | None = Field(
        description="How far its task was at its latest report (null before the first)."
    )
    created_at: datetime
    finished_at: datetime | None


class JobsPublic(BaseModel):
    """A page of jobs, newest first."""

    data: list[JobPublic]
    count: int = Field(description="Number of jobs in total, over all pages.")


class DatasetCreate(BaseModel):
    n_views: int = Field(
        default=DEFAULT_SOURCE_VIEWS,
        ge=1,
        le=360,
        description="Views per class the annotations count (view=K, K in 0..n_views-1).",
    )


class DatasetPublic(BaseModel):
    """A dataset and what it holds."""

    name: str
    n_views: int = Field(description="Views per class its annotations count.")
    created_at: datetime
    items: int
    splits: dict[str, int] = Field(description="Items per split; 'none' for unmarked ones.")
    labels: dict[str, int] = Field(description="Shapes per label, over all items.")


class DatasetsPublic(BaseModel):
    data: list[DatasetPublic]
    count: int


class DatasetItemCreate(BaseModel):
    """An annotated scan: a stored scan's id and its LabelMe document."""

    scan_id: str = Field(pattern="^[0-9a-f]{64}$", description="Id of a stored scan.")
    annotation: dict[str, Any] = Field(
        description="LabelMe 5 JSON: imageHeight = n_beam, imageWidth = n_rot, shapes[] with "
        "label, points, shape_type rectangle or polygon, description ('view=K')."
    )
    split: Literal["train", "test"] | None = Field(
        default=None, description="The split the item belongs to, if any."
    )


class DatasetItemPublic(BaseModel):
    """A dataset item; ``annotation`` only when one item is asked for."""

    name: str
    scan_id: str
    split: str | None
    labels: dict[str, int] = Field(description="Shapes per label.")
    created_at: datetime
    annotation: dict[str, Any] | None = None

    @classmethod
    def from_row(cls, row: DatasetItemRow, labels: dict, annotation: bool) -> DatasetItemPublic:
        return cls(
            name=row.name,
            scan_id=row.scan_id,
            split=row.split,
            labels=labels,
            created_at=row.created_at,
            annotation=row.annotation if annotation else None,
        )


class DatasetItemsPublic(BaseModel):
    data: list[DatasetItemPublic]
    count: int


class TrainingCreate(BaseModel):
    """Train the next version of ``detector`` on a dataset."""

    detector: str = Field(pattern=f"^{NAME_PATTERN}$", description="Detector name.")
    seed: int = Field(default=0, ge=0)
    options: dict[str, Any] = Field(
        default_factory=dict,
        description="Training options, as SCANDET_BOOTSTRAP_TRAINING (docs/API.md).",
    )


class EvaluationCreate(BaseModel):
    """Evaluate a detector on a dataset's split, by the paper's matching rule."""

    detector: str = Field(
        pattern=REFERENCE_PATTERN, description="NAME, NAME:VERSION or NAME:ALIAS."
    )
    dataset: str
    split: Literal["train", "test"] | None = Field(
        default=None, description="Default: test when the dataset marks one, else all items."
    )
    protocol: Literal[PROTOCOLS] = Field(
        default="full",
        description="Whole scans; the paper's cropped and scaled objects; or those crops "
        "with the detector's range and height gates applied in the scan.",
    )
    threshold: float | None = Field(
        default=None,
        ge=-THRESHOLD_LIMIT,
        le=THRESHOLD_LIMIT,
        allow_inf_nan=False,
        description="Peak threshold on the voting score (a finite number): instead of the "
        "detector's (full), instead of none (cropped protocols, where every peak counts).",
    )
    reclassify: bool = Field(default=True, description="Run the second stage, if any.")
    calibrated: bool = Field(
        default=True,
        description="Rank a calibrated detector's detections by log-odds (full; the cropped "
        "protocols never calibrate).",
    )
    skip_gates: list[Literal[GATES]] = Field(
        default_factory=list,
        description="Gates of the detector not to apply (full, cropped_gated).",
    )
    keep_rejected: bool = Field(
        default=False,
        description="Keep the boxes the second stage rejects, scored below every kept box "
        "(needs a threshold for the cropped protocols, which otherwise score every peak).",
    )
    max_detections: int | None = Field(
        default=None,
        ge=1,
        description="Pass at most this many of the voting stage's best boxes on: instead "
        "of the detector's (full), instead of all (cropped protocols).",
    )

    def options(self) -> DetectionOptions:
        """The run's options, as ``scandet evaluate``'s flags give them."""
        return DetectionOptions.of(self)

    @field_validator("keep_rejected")
    @classmethod
    def _runnable(cls, keep_rejected: bool, info: ValidationInfo) -> bool:
        """Refuse what the protocol cannot run, naming the field (fields above it are
        validated first)."""
        given = info.data
        options = DetectionOptions(
            threshold=given.get("threshold"),
            reclassify=given.get("reclassify", True),
            keep_rejected=keep_rejected,
        )
        check_protocol(given.get("protocol", "full"), options)
        return keep_rejected


class EvaluationPublic(BaseModel):
    """A stored evaluation; ``report`` only when one evaluation is asked for."""

    id: int
    detector: str
    dataset: str
    split: str
    protocol: str
    map: float = Field(description="Mean average precision over the classes.")
    plots: list[str] = Field(description="PNG names, under .../plots/NAME.")
    job_id: str
    created_at: datetime
    report: dict[str, Any] | None = None

    @classmethod
    def from_row(
        cls, row: EvaluationRow, detector: str, dataset: str, report: bool
    ) -> EvaluationPublic:
        return cls(
            id=row.id,
            detector=detector,
            dataset=dataset,
            split=row.split,
            protocol=row.protocol,
            map=row.report["map"],
            plots=sorted(row.plots),
            job_id=row.job_id,
            created_at=row.created_at,
            report=row.report if report else None,
        )


class EvaluationsPublic(BaseModel):
    data: list[EvaluationPublic]
    count: int


class HealthStatus(BaseModel):
    status: Literal["ok"] = "ok"


class FrameHypothesis(BaseModel):
    """An object hypothesis of the depth segmentation (paper 001, Sec. 2.1)."""

    mask: dict[str, list[int]] = Field(
        description="COCO uncompressed RLE over the image: {size: [H, W], counts}."
    )
    box3d: dict[str, Any] = Field(
        description="Gravity-aligned box in the floor frame (x right, y forward, z up; "
        "metres): {center, extent, yaw}."
    )
    n_points: int


class FrameSegmentation(BaseModel):
    """``scandet segment --json``'s result."""

    hypotheses: list[FrameHypothesis]
    floor_plane: list[float] = Field(
        description="(a, b, c, d) of the fitted floor in the camera frame: unit up normal, "
        "a x + b y + c z + d is a point's height, metres."
    )
    timings_ms: dict[str, float]


class RecognizedHypothesis(FrameHypothesis):
    """A hypothesis with its class (paper 001, Sec. 2.2)."""

    box: list[int] = Field(description="[x0, y0, x1, y1] of the mask, pixel edges.")
    label: str | None = Field(
        description="The most probable class, or null when its probability does not exceed "
        "the rejection threshold (no decision)."
    )
    score: float = Field(description="The most probable class's probability.")
    probabilities: dict[str, float]


class FramePublic(BaseModel):
    """A stored RGB-D frame."""

    id: str = Field(
        description="SHA-256 over, for each part in name order, its name, a NUL byte and "
        "the 32-byte SHA-256 of its bytes: the same files give the same id."
    )
    width: int
    height: int
    parts: list[str] = Field(description="The parts stored: depth, intrinsics, pose, color.")
    size_bytes: int = Field(description="The parts' total size, bytes.")
    created_at: datetime

    @classmethod
    def from_row(cls, row: FrameRow) -> FramePublic:
        return cls(
            id=row.id,
            width=row.width,
            height=row.height,
            parts=sorted(row.parts),
            size_bytes=row.size_bytes,
            created_at=row.created_at,
        )


class RecognitionPublic(BaseModel):
    """A stored recognition: ``scandet recognize --json``'s result on a stored frame."""

    id: int
    frame_id: str
    recognizer: str = Field(description="NAME:VERSION of the recognizer that ran.")
    created_at: datetime
    rejection_threshold: float = Field(
        description="The threshold used: the request's, else the recognizer's."
    )
    hypotheses: list[RecognizedHypothesis]
    floor_plane: list[float]
    timings_ms: dict[str, float]

    @classmethod
    def from_row(cls, row: RecognitionRow) -> RecognitionPublic:
        return cls(id=row.id, frame_id=row.frame_id, created_at=row.created_at, **row.result)


class RecognitionsPublic(BaseModel):
    """The recognitions stored for a frame, oldest first."""

    data: list[RecognitionPublic]
    count: int


class ErrorMessage(BaseModel):
    """Every error but a rejected scan: `{"detail": "<what went wrong>"}`."""

    detail: str


class FieldProblem(BaseModel):
    field: str = Field(
        description="The offending .npz key (range, theta, phi, reflectance, c, epsilon, "
        "min_range, max_range) or 'file' for the upload as a whole."
    )
    message: str = Field(description="What is wrong, starting with the field name.")


class ScanRejected(BaseModel):
    """422 for an upload that is not a valid scan: `{"detail": {"field", "message"}}`."""

    detail: FieldProblem
