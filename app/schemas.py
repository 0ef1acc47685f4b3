"""Public JSON shapes of the API (what clients receive), separate from the tables."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from app.tables import ScanRow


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


class HealthStatus(BaseModel):
    status: Literal["ok"] = "ok"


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
