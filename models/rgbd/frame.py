"""An RGB-D frame (DESIGN.md): colour, depth, intrinsics and the camera's pose over the
floor, read from files or decoded from uploaded bytes, and back-projected to an
organized point cloud.

Files of a frame ``NAME``: ``NAME.color.png`` (or .jpg), ``NAME.depth.png`` (16-bit
millimetres, 0 = invalid) or ``NAME.depth.npy`` (float metres), ``NAME.intrinsics.json``
``{fx, fy, cx, cy, width, height}`` and, optionally, ``NAME.pose.json`` ``{height_m,
pitch_deg, roll_deg}``. Camera frame: x right, y down, z forward (metres); the pose
angles follow :class:`models.sim.rgbd.CameraPose` (the simulator writes the same files).
"""

from __future__ import annotations

import io
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from models.scan.formats.npz import read_npy_header
from models.sim.rgbd import CameraPose, back_project

NPY_MAGIC = np.lib.format.MAGIC_PREFIX
#: A frame's parts and the file suffixes each may come from, in order of preference.
_PART_FILES = {
    "intrinsics": (".intrinsics.json",),
    "depth": (".depth.png", ".depth.npy"),
    "color": (".color.png", ".color.jpg"),
    "pose": (".pose.json",),
}
#: Every file a frame may have.
FRAME_SUFFIXES = tuple(suffix for suffixes in _PART_FILES.values() for suffix in suffixes)


class FrameError(ValueError):
    """A frame whose files are missing or do not fit together; the message names which."""


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """``color``: uint8 (H, W, 3) RGB or None; ``depth_m``: float32 (H, W) metres along
    the optical axis, 0 = invalid; ``intrinsics``: fx, fy, cx, cy (pixels), width,
    height; ``pose``: ``{height_m, pitch_deg, roll_deg}`` or None."""

    depth_m: np.ndarray
    intrinsics: dict
    color: np.ndarray | None = None
    pose: dict | None = None

    def points(self) -> np.ndarray:
        """The organized cloud, (H, W, 3) metres in the camera frame, NaN where invalid."""
        return back_project(self.depth_m, self.intrinsics)

    def floor_plane(self) -> np.ndarray:
        """The floor the pose implies, ``(a, b, c, d)`` with ``(a, b, c)`` the unit up
        direction in the camera frame and ``a x + b y + c z + d`` a point's height over
        the floor, metres. Raises :class:`FrameError` without a pose."""
        if self.pose is None:
            raise FrameError("the frame has no pose (NAME.pose.json): the floor is unknown")
        return floor_plane_from_pose(self.pose)


def floor_plane_from_pose(pose: dict) -> np.ndarray:
    """``(a, b, c, d)`` of :meth:`RGBDFrame.floor_plane` for ``{height_m, pitch_deg,
    roll_deg}``: the world's up axis seen from the camera, and the camera's height."""
    values = [float(pose["height_m"]), float(pose["pitch_deg"]), float(pose.get("roll_deg", 0.0))]
    if not all(np.isfinite(values)):
        raise ValueError(f"the pose must be finite numbers, got {values}")
    camera = CameraPose(
        position=(0.0, 0.0, float(pose["height_m"])),
        yaw=0.0,
        pitch=np.deg2rad(float(pose["pitch_deg"])),
        roll=np.deg2rad(float(pose.get("roll_deg", 0.0))),
    )
    up = camera.rotation().T @ np.array([0.0, 0.0, 1.0])
    return np.array([*up, float(pose["height_m"])])


def _stem(path: Path) -> Path:
    name = path.name
    for suffix in FRAME_SUFFIXES:
        if name.endswith(suffix):
            return path.with_name(name[: -len(suffix)])
    return path


def read_frame(path) -> RGBDFrame:
    """The frame whose files start with ``path`` (``NAME`` or any of its files)."""
    stem = _stem(Path(path))
    parts, names = {}, {}
    for part, suffixes in _PART_FILES.items():
        for suffix in suffixes:
            file = stem.with_name(stem.name + suffix)
            names.setdefault(part, str(file))
            if file.exists():
                try:
                    parts[part] = file.read_bytes()
                except OSError as exc:
                    raise FrameError(f"{file}: cannot read ({exc.strerror or exc})") from None
                names[part] = str(file)
                break
    if "intrinsics" not in parts:
        raise FrameError(
            f"{names['intrinsics']}: no such file (the intrinsics: needs fx, fy, cx, cy, "
            "width, height)"
        )
    if "depth" not in parts:
        raise FrameError(f"{stem.name}: no depth ({stem.name}.depth.png or .depth.npy)")
    return decode_frame(parts, names, stem.name)


def _json(data: bytes):
    """JSON without NaN / Infinity (Python's parser accepts them)."""

    def refuse(constant):
        raise ValueError(f"{constant} is not a number")

    return json.loads(data, parse_constant=refuse)


def decode_frame(
    parts: dict[str, bytes],
    names: dict[str, str],
    frame_name: str,
    max_pixels: int | None = None,
) -> RGBDFrame:
    """A frame from the bytes of its parts: ``depth`` (16-bit PNG, millimetres, or .npy
    float metres) and ``intrinsics`` (JSON) required, ``color`` (PNG / JPEG) and ``pose``
    (JSON) optional. ``names`` says what to call each part in errors (a file, a form
    field); ``frame_name`` the frame. With ``max_pixels``, a frame larger than that is
    refused before any image is decoded, and every image's declared size must be the
    intrinsics' (an image that expands without bound is never decoded). Raises
    :class:`FrameError`."""
    intrinsics_name = names.get("intrinsics", "intrinsics")
    try:
        intrinsics = _json(parts["intrinsics"])
        fx, fy, cx, cy = (float(intrinsics[k]) for k in ("fx", "fy", "cx", "cy"))
        width, height = int(intrinsics["width"]), int(intrinsics["height"])
    except (ValueError, KeyError, TypeError, OverflowError, RecursionError) as exc:
        raise FrameError(
            f"{intrinsics_name}: needs fx, fy, cx, cy, width, height ({exc})"
        ) from None
    if not all(np.isfinite([fx, fy, cx, cy])) or min(fx, fy) <= 0 or width < 1 or height < 1:
        raise FrameError(f"{intrinsics_name}: focal lengths and size must be positive numbers")
    if max_pixels is not None:
        if width * height > max_pixels:
            raise FrameError(
                f"{intrinsics_name}: {width}x{height} is over the limit of {max_pixels} pixels"
            )
        for part in ("depth", "color"):
            if parts.get(part) is not None:
                _check_declared_size(parts[part], names.get(part, part), width, height)
    depth = _decode_depth(parts["depth"], names.get("depth", "depth"))
    if depth.shape != (height, width):
        raise FrameError(
            f"{frame_name}: depth is {depth.shape[1]}x{depth.shape[0]}, "
            f"intrinsics say {width}x{height}"
        )
    color = None
    if parts.get("color") is not None:
        bgr = _imdecode(parts["color"], cv2.IMREAD_COLOR)
        if bgr is None or bgr.shape[:2] != depth.shape:
            raise FrameError(f"{names.get('color', 'color')}: not a {width}x{height} colour image")
        color = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    pose = None
    if parts.get("pose") is not None:
        try:
            pose = _json(parts["pose"])
            floor_plane_from_pose(pose)
        except (ValueError, KeyError, TypeError, OverflowError, RecursionError) as exc:
            raise FrameError(
                f"{names.get('pose', 'pose')}: needs height_m, pitch_deg, roll_deg ({exc})"
            ) from None
    intrinsics = {"fx": fx, "fy": fy, "cx": cx, "cy": cy, "width": width, "height": height}
    return RGBDFrame(depth, intrinsics, color, pose)


def _check_declared_size(data: bytes, name: str, width: int, height: int) -> None:
    """The size an image's header declares must be ``width`` x ``height``; read from the
    .npy header, or by Pillow from the PNG / JPEG header, without decoding."""
    if data.startswith(NPY_MAGIC):
        try:
            shape, _ = read_npy_header(io.BytesIO(data))
        except (ValueError, OSError, EOFError) as exc:
            raise FrameError(f"{name}: not a .npy array ({exc})") from None
    else:
        from PIL import Image, UnidentifiedImageError

        try:
            with warnings.catch_warnings():
                # The size is checked here; Pillow's warning for large images is noise.
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                with Image.open(io.BytesIO(data), formats=("PNG", "JPEG")) as image:
                    shape = (image.height, image.width)
        except UnidentifiedImageError:
            raise FrameError(f"{name}: not a PNG or JPEG image") from None
        except Image.DecompressionBombError:
            raise FrameError(
                f"{name}: the header declares more pixels than is safe to decode"
            ) from None
        except (OSError, ValueError) as exc:
            raise FrameError(f"{name}: not a PNG or JPEG image ({exc})") from None
    if tuple(shape)[:2] != (height, width):
        declared = f"{shape[1]}x{shape[0]}" if len(shape) >= 2 else f"shape {tuple(shape)}"
        raise FrameError(f"{name}: the header says {declared}, intrinsics say {width}x{height}")


def _imdecode(data: bytes, flags: int) -> np.ndarray | None:
    try:
        return cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    except cv2.error:  # e.g. a declared size over OpenCV's own limit
        return None


def _decode_depth(data: bytes, name: str) -> np.ndarray:
    if data.startswith(NPY_MAGIC):
        try:
            depth = np.load(io.BytesIO(data), allow_pickle=False)
        except (ValueError, OSError, EOFError, MemoryError) as exc:
            raise FrameError(f"{name}: not a .npy array ({exc})") from None
        if depth.ndim != 2 or not np.issubdtype(depth.dtype, np.floating):
            raise FrameError(f"{name}: not a 2-D float array (metres)")
        depth = np.nan_to_num(depth.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)
        return np.where(depth > 0, depth, 0.0).astype(np.float32)
    depth = _imdecode(data, cv2.IMREAD_UNCHANGED)
    if depth is None or depth.dtype != np.uint16 or depth.ndim != 2:
        raise FrameError(f"{name}: not a 16-bit single-channel PNG (millimetres)")
    return depth.astype(np.float32) / 1000.0
