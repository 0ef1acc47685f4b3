"""The polar laser scan: raw ranges on a (rotation, beam) grid, validated.

A scan is what a 2-D line scanner on a rotating platform returns (DESIGN.md, "Polar
scan"): for every platform angle ``phi[i]`` one scan line of ranges at beam angles
``theta[j]``. Arrays keep the file layout ``(n_rot, n_beam)``; images made from a scan
use the image layout ``(n_beam, n_rot)`` (rows = theta, highest elevation at row 0,
columns = phi in file order), obtained with :meth:`PolarScan.to_image`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DEFAULT_C_M = 0.010
DEFAULT_EPSILON_RAD = float(np.deg2rad(4.0))
#: Returns beyond this are invalid whatever the scan says: no laser measures them, and
#: the bound keeps float32 arithmetic on ranges far from overflow.
PHYSICAL_MAX_RANGE_M = 1.0e4
#: Angles are radians; a larger magnitude almost surely means degrees were stored.
MAX_ANGLE_RAD = 2 * np.pi + 1e-6
#: Bound on the offsets of Eq. (1): a centre offset of metres is not a line scanner.
MAX_C_M = 10.0


class ScanValidationError(ValueError):
    """A scan's arrays do not satisfy the contract. ``key`` names the offending field."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key


def _is_real(dtype: np.dtype) -> bool:
    """Integers and floats; not bool, complex, datetime/timedelta, strings or objects."""
    return dtype.kind in "iuf"  # numpy counts timedelta64 as an integer: go by kind


def _real_array(key: str, value, ndim: int) -> np.ndarray:
    arr = np.asarray(value)
    if not _is_real(arr.dtype):
        raise ScanValidationError(key, f"must hold real numbers, got dtype {arr.dtype}")
    if arr.ndim != ndim:
        raise ScanValidationError(key, f"must have {ndim} dimension(s), got shape {arr.shape}")
    return arr


def _finite_scalar(
    key: str, value, default: float | None, bound: float | None = None
) -> float | None:
    """A real, finite scalar with ``|value| <= bound``; ``default`` when absent."""
    if value is None:
        return default
    arr = np.asarray(value)
    if arr.size != 1:
        raise ScanValidationError(key, f"must be a scalar, got shape {arr.shape}")
    if not _is_real(arr.dtype):
        raise ScanValidationError(key, f"must be a real number, got dtype {arr.dtype}")
    out = float(arr.reshape(()))
    if not np.isfinite(out):
        raise ScanValidationError(key, "must be finite")
    if bound is not None and abs(out) > bound:
        raise ScanValidationError(key, f"must be within +-{bound:g}, got {out:g}")
    return out


def _strictly_monotonic(values: np.ndarray) -> bool:
    steps = np.diff(values)
    return bool(np.all(steps > 0) or np.all(steps < 0))


@dataclass(frozen=True, eq=False)
class PolarScan:
    """A validated polar scan.

    Parameters
    ----------
    range : ndarray of shape (n_rot, n_beam)
        Measured distance from the optical centre, metres (stored as float32).
        0, NaN, inf, values below ``min_range`` or above ``max_range`` (and above
        ``PHYSICAL_MAX_RANGE_M``) mean "no return". Integer or float dtypes only.
    theta : ndarray of shape (n_beam,)
        Beam angles in the scanning plane, radians (|theta| <= 2 pi), strictly monotonic.
    phi : ndarray of shape (n_rot,)
        Platform rotation angles, radians (|phi| <= 2 pi), strictly monotonic.
    reflectance : ndarray of shape (n_rot, n_beam), optional
        Return intensity in sensor units (integer or float, stored as float32);
        non-finite values count as missing.
    c : float
        Offset of the optical centre from the rotation axis, metres (Eq. 1).
    epsilon : float
        Angular offset of the scanning plane, radians (Eq. 1).
    min_range, max_range : float, optional
        Metres; returns outside ``[min_range, max_range]`` are invalid.
    """

    range: np.ndarray
    theta: np.ndarray
    phi: np.ndarray
    reflectance: np.ndarray | None = None
    c: float = DEFAULT_C_M
    epsilon: float = DEFAULT_EPSILON_RAD
    min_range: float | None = None
    max_range: float | None = None
    valid: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        rng = _real_array("range", self.range, ndim=2)
        if rng.size == 0:
            raise ScanValidationError("range", "is empty")
        n_rot, n_beam = rng.shape
        theta = _real_array("theta", self.theta, ndim=1).astype(np.float64)
        phi = _real_array("phi", self.phi, ndim=1).astype(np.float64)
        if theta.shape != (n_beam,):
            raise ScanValidationError(
                "theta", f"shape {theta.shape} does not match range's n_beam={n_beam}"
            )
        if phi.shape != (n_rot,):
            raise ScanValidationError(
                "phi", f"shape {phi.shape} does not match range's n_rot={n_rot}"
            )
        for key, angles in (("theta", theta), ("phi", phi)):
            if not np.all(np.isfinite(angles)):
                raise ScanValidationError(key, "contains NaN or inf")
            if np.abs(angles).max(initial=0.0) > MAX_ANGLE_RAD:
                raise ScanValidationError(
                    key, f"must be radians within +-2 pi, got up to {np.abs(angles).max():g}"
                )
            if angles.size > 1 and not _strictly_monotonic(angles):
                raise ScanValidationError(key, "must be strictly increasing or decreasing")
        refl = None
        if self.reflectance is not None:
            refl = _real_array("reflectance", self.reflectance, ndim=2)
            if refl.shape != rng.shape:
                raise ScanValidationError(
                    "reflectance", f"shape {refl.shape} does not match range {rng.shape}"
                )
            refl = refl.astype(np.float32)
        c = _finite_scalar("c", self.c, DEFAULT_C_M, bound=MAX_C_M)
        epsilon = _finite_scalar("epsilon", self.epsilon, DEFAULT_EPSILON_RAD, MAX_ANGLE_RAD)
        min_range = _finite_scalar("min_range", self.min_range, None, PHYSICAL_MAX_RANGE_M)
        max_range = _finite_scalar("max_range", self.max_range, None, PHYSICAL_MAX_RANGE_M)
        if min_range is not None and max_range is not None and min_range >= max_range:
            raise ScanValidationError("max_range", "must be greater than min_range")

        rng = rng.astype(np.float32)
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(rng) & (rng > 0) & (rng <= PHYSICAL_MAX_RANGE_M)
            if min_range is not None:
                valid &= rng >= min_range
            if max_range is not None:
                valid &= rng <= max_range
        if not valid.any():
            raise ScanValidationError("range", "has no valid return")
        for name, value in (
            ("range", rng),
            ("theta", theta),
            ("phi", phi),
            ("reflectance", refl),
            ("c", c),
            ("epsilon", epsilon),
            ("min_range", min_range),
            ("max_range", max_range),
            ("valid", valid),
        ):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_rot(self) -> int:
        return self.range.shape[0]

    @property
    def n_beam(self) -> int:
        return self.range.shape[1]

    @property
    def image_shape(self) -> tuple[int, int]:
        """``(n_beam, n_rot)``: rows, columns of every image made from this scan."""
        return self.n_beam, self.n_rot

    @property
    def valid_fraction(self) -> float:
        return float(self.valid.mean())

    @property
    def theta_descending(self) -> bool:
        """True when the file's beams already run from the highest theta down."""
        return self.n_beam == 1 or bool(self.theta[0] > self.theta[-1])

    @property
    def image_theta(self) -> np.ndarray:
        """Beam angle of each image row, shape (n_beam,), radians, descending."""
        return self.theta if self.theta_descending else self.theta[::-1]

    def to_image(self, values: np.ndarray) -> np.ndarray:
        """Map a per-return array from file layout to image layout.

        ``values`` has shape ``(n_rot, n_beam, ...)``; the result has shape
        ``(n_beam, n_rot, ...)`` with row 0 at the highest theta. A view, not a copy.
        """
        if values.shape[:2] != self.range.shape:
            raise ValueError(f"expected leading shape {self.range.shape}, got {values.shape}")
        image = np.swapaxes(values, 0, 1)
        return image if self.theta_descending else image[::-1]

    def from_image(self, image: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_image`: ``(n_beam, n_rot, ...)`` back to file layout."""
        if image.shape[:2] != self.image_shape:
            raise ValueError(f"expected leading shape {self.image_shape}, got {image.shape}")
        rows = image if self.theta_descending else image[::-1]
        return np.swapaxes(rows, 0, 1)

    def mirrored(self) -> PolarScan:
        """The scan of the mirror-image scene (``x -> -x``, Eq. 1), as if the platform had
        turned the other way: ``phi -> -phi`` and ``epsilon -> -epsilon``, the platform
        angles (and so the image columns) in reverse order. Every image made from it is
        the image of this scan with its columns reversed: the reference the tests hold
        :meth:`models.detection.training.LabelledImage.mirrored` to, which flips the
        images instead of making them again."""
        reflectance = None if self.reflectance is None else self.reflectance[::-1]
        return PolarScan(
            np.where(self.valid, self.range, np.nan)[::-1],
            self.theta,
            -self.phi[::-1],
            reflectance,
            c=self.c,
            epsilon=-self.epsilon,
            min_range=self.min_range,
            max_range=self.max_range,
        )

    def metadata(self) -> dict:
        """JSON-ready summary: shape, angle ranges (degrees), offsets, valid fraction."""

        def span(angles: np.ndarray) -> dict:
            steps = np.abs(np.diff(angles))
            return {
                "min_deg": float(np.rad2deg(angles.min())),
                "max_deg": float(np.rad2deg(angles.max())),
                "step_deg": float(np.rad2deg(np.median(steps))) if steps.size else 0.0,
            }

        return {
            "n_rot": self.n_rot,
            "n_beam": self.n_beam,
            "image_height": self.n_beam,
            "image_width": self.n_rot,
            "theta": span(self.theta),
            "phi": span(self.phi),
            "c_m": self.c,
            "epsilon_deg": float(np.rad2deg(self.epsilon)),
            "min_range_m": self.min_range,
            "max_range_m": self.max_range,
            "has_reflectance": self.reflectance is not None,
            "valid_fraction": self.valid_fraction,
            "range_m": {
                "min": float(self.range[self.valid].min()),
                "max": float(self.range[self.valid].max()),
            },
        }
