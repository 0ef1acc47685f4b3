"""The RGB-D camera: a Kinect v1 (structured light) on a mobile robot, as in paper 001.

Frames and pose
---------------
Camera frame (OpenCV): x right, y down, z forward along the optical axis, metres.
:class:`CameraPose` places it in the world (z up): ``yaw`` is the heading of the
optical axis, radians counter-clockwise from world +x; ``pitch`` tips the axis up
(positive) or down (negative) about camera x; ``roll`` turns the camera about its
optical axis (positive: its right side goes down). With the level camera's axes
``right = (sin yaw, -cos yaw, 0)``, ``down = (0, 0, -1)``, ``forward = (cos yaw,
sin yaw, 0)`` as the columns of ``R_level``,
``p_world = R_level R_x(pitch) R_z(roll) p_camera + position`` and
``p_camera = R^T (p_world - position)``. :meth:`CameraPose.pose_json` gives DESIGN.md's
frame pose ``{height_m, pitch_deg, roll_deg}`` (height over the floor z = 0).

Depth model (defaults in :class:`CameraConfig`)
-----------------------------------------------
The depth image is registered to the colour image (both share the pinhole
``fx = fy = 525, cx = 319.5, cy = 239.5`` of 640 x 480, the usual Kinect v1 defaults).
The Kinect triangulates against its IR projector, ``baseline_m`` = 7.5 cm to the
camera's right, and measures disparity ``d = b f / z`` pixels:

- disparity noise ``N(0, sigma_d^2)`` then quantisation to ``disparity_step_px`` = 1/8
  pixel (Khoshelham & Elberink 2012, "Accuracy and resolution of Kinect depth data",
  Sensors 12: 1/8-pixel sub-pixel disparity, random error growing with z^2, ~1.5 mm at
  1 m to ~4 cm at 5 m), back to depth ``z = b f / d``. ``depth_noise_k_per_m`` = 0.0016
  is the total ``sigma_z = k z^2`` of noise and quantisation together, so
  ``sigma_d = sqrt((k b f)^2 - step^2 / 12)``; depths lie on the ladder ``b f / (n step)``;
- valid only within ``min_depth_m``-``max_depth_m`` = 0.5-4.5 m (Kinect operating range);
- projector shadow: a pixel is invalid when a nearer surface hides it from the projector
  (the band left of every foreground object in the image, as wide as the disparity jump);
- depth edges: pixels on either side of a jump of more than ``edge_gap_m`` are invalid
  with ``edge_invalid_probability`` (the correlation window straddles the edge);
- weak pattern: invalid with ``p = 2^(-s / dark_echo_half)``, ``s = R cos i / z^2``
  (R the NIR reflectance; black surfaces beyond a couple of metres lose the speckle),
  grazing ``p = grazing_invalid_max (cos_knee - cos i)_+ / cos_knee`` beyond
  ``grazing_knee_deg``, specular ``p = specular_invalid_max ((S - knee) / (1 - knee))_+^2``
  with knee 0.3 (paper 001 sec. 2.3: a computer "too reflective for the Kinect to perceive
  it"; varnish and laminate keep the pattern). These holes come in blobs: a pixel is lost
  where a unit Gaussian random field of correlation ``invalid_blob_px`` pixels falls
  below the normal quantile of its p. The numbers are modelling choices, not
  measurements.

Colour model
------------
Linear radiance = material colour x texture factor (:mod:`models.sim.textures`, mapped
in the object's frame, filtered to the pixel footprint) x (``ambient`` + a ceiling
light at the room's centre under the ceiling, Lambertian with falloff ``1 / (1 +
(dist / ceiling_light_falloff_m)^2)``, + a ``headlight`` along the viewing rays), plus
``screen_luminance`` x texture for emissive ("screen") surfaces; no cast shadows.
Then ``exposure``, optional misregistration (the colour content moved by
``misregistration_px`` = (columns right, rows down) against the depth) and motion blur
(a line kernel of ``motion_blur_px`` at ``motion_blur_angle_deg``) - paper 001's robot
moved while recording, both off by default - sensor noise
``N(0, read_noise^2 + shot_noise * signal)`` per channel, and 8-bit sRGB encoding.

:meth:`CameraConfig.noiseless` turns off every effect that makes the depth differ from
the true depth (noise, quantisation, all invalidity including the shadow) and the
colour noise.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy.special import ndtri

from models.sim import textures
from models.sim.raycast import Hits, RayCaster
from models.sim.rigid import RigidPose, rotate
from models.sim.world import Scene

#: Projector-shadow tests allow this much disparity (pixels) before a pixel counts as
#: hidden, so that pixel sampling on steep slopes does not shadow a surface itself.
SHADOW_TOLERANCE_PX = 0.5
#: Pixel footprints on the surface grow as 1 / cos(incidence), capped here.
MIN_FOOTPRINT_COS = 0.25
#: Invalidity probabilities below this count as 0 (spares the normal quantile of most
#: pixels of bright, matt surfaces).
NEGLIGIBLE_PROBABILITY = 1e-6
#: Pixels shaded at a time: the block's float32 temporaries (128 kB each) stay in the
#: cache; shading whole frames at once took twice as long.
SHADING_BLOCK = 2**15
#: Colour of emissive screens (a cool white), linear RGB.
SCREEN_TINT = (0.85, 0.92, 1.0)


@dataclass(frozen=True)
class CameraConfig:
    """Intrinsics, depth and colour models; see the module docstring for sources."""

    width: int = 640
    height: int = 480
    fx: float = 525.0
    fy: float = 525.0
    cx: float = 319.5
    cy: float = 239.5
    min_depth_m: float = 0.5
    max_depth_m: float = 4.5
    baseline_m: float = 0.075  # IR projector to IR camera, along camera +x
    disparity_step_px: float = 0.125  # 1/8 pixel; 0 = no quantisation
    depth_noise_k_per_m: float = 0.0016  # sigma_z = k z^2 in total; 0 = no noise
    projector_shadow: bool = True
    edge_gap_m: float = 0.05
    edge_invalid_probability: float = 0.3
    dark_echo_half: float = 0.002  # 0 = no dark holes
    grazing_knee_deg: float = 75.0
    grazing_invalid_max: float = 0.8
    specular_knee: float = 0.3  # specularity below which the pattern survives
    specular_invalid_max: float = 0.9
    invalid_blob_px: float = 1.5
    ambient: float = 0.35
    ceiling_light: float = 0.9
    ceiling_light_falloff_m: float = 3.0
    headlight: float = 0.25
    screen_luminance: float = 0.6
    exposure: float = 1.0
    read_noise: float = 0.003  # linear units, 1 sigma
    shot_noise: float = 0.0004  # variance per unit of linear signal
    misregistration_px: tuple[float, float] = (0.0, 0.0)  # (columns, rows)
    motion_blur_px: float = 0.0
    motion_blur_angle_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0 or self.fx <= 0 or self.fy <= 0:
            raise ValueError("width, height, fx and fy must be positive")
        if not 0 < self.min_depth_m < self.max_depth_m:
            raise ValueError("need 0 < min_depth_m < max_depth_m")
        if self.depth_noise_k_per_m > 0 and np.isnan(self.disparity_sigma_px):
            raise ValueError(
                "depth_noise_k_per_m is below the quantisation noise of disparity_step_px"
            )

    @classmethod
    def noiseless(cls, **overrides) -> CameraConfig:
        """Depth equal to the true depth wherever it is in range; noise-free colour."""
        quiet = dict(
            disparity_step_px=0.0,
            depth_noise_k_per_m=0.0,
            projector_shadow=False,
            edge_invalid_probability=0.0,
            dark_echo_half=0.0,
            grazing_invalid_max=0.0,
            specular_invalid_max=0.0,
            read_noise=0.0,
            shot_noise=0.0,
        )
        return cls(**{**quiet, **overrides})

    def replace(self, **changes) -> CameraConfig:
        return dataclasses.replace(self, **changes)

    @property
    def intrinsics(self) -> dict:
        """DESIGN.md's intrinsics JSON: ``{fx, fy, cx, cy, width, height}``."""
        return {
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "width": self.width,
            "height": self.height,
        }

    @property
    def disparity_sigma_px(self) -> float:
        """Disparity noise (pixels, 1 sigma) that, with the quantisation, gives
        ``sigma_z = k z^2``; NaN when the quantisation alone exceeds it."""
        total = self.depth_noise_k_per_m * self.baseline_m * self.fx
        variance = total**2 - self.disparity_step_px**2 / 12 if total > 0 else 0.0
        return float(np.sqrt(variance)) if variance >= 0 else float("nan")

    def depth_sigma_m(self, depth_m: np.ndarray) -> np.ndarray:
        """Configured depth noise (1 sigma, metres) at ``depth_m``: ``k z^2``."""
        return self.depth_noise_k_per_m * np.asarray(depth_m, float) ** 2


@dataclass(frozen=True)
class CameraPose(RigidPose):
    """Camera position (world x, y, z, metres) and orientation (radians); see the module
    docstring for the conventions."""

    position: tuple[float, float, float]
    yaw: float
    pitch: float = 0.0
    roll: float = 0.0

    def rotation(self) -> np.ndarray:
        """3x3 camera-to-world rotation (columns: camera x, y, z in the world)."""
        cy, sy = np.cos(self.yaw), np.sin(self.yaw)
        level = np.array([[sy, 0.0, cy], [-cy, 0.0, sy], [0.0, -1.0, 0.0]])
        cp, sp = np.cos(self.pitch), np.sin(self.pitch)
        pitch = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
        cr, sr = np.cos(self.roll), np.sin(self.roll)
        roll = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
        return level @ pitch @ roll

    to_camera = RigidPose.to_local

    def pose_json(self) -> dict:
        """DESIGN.md's frame pose: camera height over the floor and its tilts, degrees."""
        return {
            "height_m": float(self.position[2]),
            "pitch_deg": float(np.rad2deg(self.pitch)),
            "roll_deg": float(np.rad2deg(self.roll)),
        }


def back_project(depth_m: np.ndarray, intrinsics: dict) -> np.ndarray:
    """A depth image (rows, cols), metres along the optical axis (0 = invalid), to an
    organized cloud (rows, cols, 3) in the camera frame (x right, y down, z forward),
    NaN where invalid; ``intrinsics`` holds fx, fy, cx, cy in pixels."""
    rows, cols = np.indices(depth_m.shape)
    z = np.where(depth_m > 0, depth_m, np.nan).astype(np.float64)
    x = (cols - intrinsics["cx"]) / intrinsics["fx"] * z
    y = (rows - intrinsics["cy"]) / intrinsics["fy"] * z
    return np.stack([x, y, z], axis=-1)


def depth_to_millimetres(depth_m: np.ndarray) -> np.ndarray:
    """DESIGN.md's 16-bit PNG depth: uint16 millimetres (rounded), 0 = invalid."""
    depth = np.asarray(depth_m, np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    millimetres = np.rint(np.where(valid, depth, 0.0) * 1000.0)
    return np.clip(millimetres, 0, np.iinfo(np.uint16).max).astype(np.uint16)


@dataclass(frozen=True, eq=False)
class RGBDCapture:
    """One simulated frame, images of shape (height, width).

    ``color``: uint8 (H, W, 3) sRGB. ``depth_m``: float32 (H, W), metres along the
    optical axis, 0 = invalid. ``intrinsics``: ``{fx, fy, cx, cy, width, height}``.
    ``instance``: int32 (H, W), index into ``scene.objects`` of the noise-free first
    hit, -1 for none. ``true_depth``: float32 (H, W), its noise-free depth (also where the
    measurement is invalid), 0 for none.
    """

    color: np.ndarray
    depth_m: np.ndarray
    intrinsics: dict
    instance: np.ndarray
    true_depth: np.ndarray
    pose: CameraPose
    config: CameraConfig

    def depth_mm(self) -> np.ndarray:
        """The depth as DESIGN.md's 16-bit PNG millimetres (write with cv2.imwrite)."""
        return depth_to_millimetres(self.depth_m)

    def points_camera(self, depth_m: np.ndarray | None = None) -> np.ndarray:
        """Back-projected depth (default the measured one), (H, W, 3) camera frame,
        metres, NaN where invalid."""
        return back_project(self.depth_m if depth_m is None else depth_m, self.intrinsics)

    def points_world(self, depth_m: np.ndarray | None = None) -> np.ndarray:
        """:meth:`points_camera` in the world frame, (H, W, 3), metres."""
        return self.pose.to_world(self.points_camera(depth_m))


@lru_cache(maxsize=4)
def _camera_rays(config: CameraConfig) -> np.ndarray:
    """Unit camera-frame directions through every pixel centre, float32 of shape
    (3, H * W) (components first, pixels row-major), read-only."""
    rows, cols = np.mgrid[0 : config.height, 0 : config.width]
    rays = np.stack(
        [(cols - config.cx) / config.fx, (rows - config.cy) / config.fy, np.ones(rows.shape)]
    ).reshape(3, -1)
    rays = (rays / np.linalg.norm(rays, axis=0)).astype(np.float32)
    rays.setflags(write=False)
    return rays


def camera_rays(pose: CameraPose, config: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """World-frame rays through every pixel centre, row-major over (height, width):
    origins (n, 3) (the camera position) and unit directions (n, 3), metres, ready for
    :meth:`RayCaster.cast`."""
    directions = rotate(_camera_rays(config).T, pose.rotation())
    origins = np.tile(np.asarray(pose.position, float), (directions.shape[0], 1))
    return origins, directions


@lru_cache(maxsize=1)
def _normal_quantiles() -> np.ndarray:
    """Standard normal quantiles of the 2^16 midpoints of [0, 1], float32."""
    table = ndtri((np.arange(2**16) + 0.5) / 2**16).astype(np.float32)
    table.setflags(write=False)
    return table


def _standard_normal(rng: np.random.Generator, shape) -> np.ndarray:
    """Standard normal float32 samples by inverse-CDF lookup of 16-bit uniforms: three
    times faster than ``rng.standard_normal`` on frames; tails end at 4.4 sigma."""
    return _normal_quantiles().take(rng.integers(0, 2**16, size=shape, dtype=np.uint16))


class _SceneTables:
    """Per-material and per-instance lookups, float32, each with a trailing entry for
    misses (index -1)."""

    def __init__(self, scene: Scene, caster: RayCaster):
        f32 = np.float32
        materials = caster.materials
        self.reflectance = np.array([m.reflectance for m in materials] + [0.0], f32)
        self.specular = np.array([m.specular for m in materials] + [0.0], f32)
        self.color = np.array([m.color for m in materials] + [(0.0, 0.0, 0.0)], f32)
        self.texture = np.array(
            [textures.texture_index(m.texture) for m in materials] + [0], np.int32
        )
        self.scale = np.array([m.texture_scale_m for m in materials] + [1.0], f32)
        emissive = [m.texture in textures.EMISSIVE_TEXTURES for m in materials]
        self.emissive = np.array(emissive + [False])
        # Object frames, one row per instance: cos yaw, sin yaw and the origin x, y, z
        # (world.py's SimObject.transform is a turn about z and a translation).
        frames = [(np.cos(o.yaw), np.sin(o.yaw), *o.position) for o in scene.objects]
        self.frame = np.array(frames + [(1.0, 0.0, 0.0, 0.0, 0.0)], f32)
        x0, y0, x1, y1 = scene.bounds
        self.ceiling_light = np.array([(x0 + x1) / 2, (y0 + y1) / 2, scene.height - 0.05], f32)


@dataclass
class _Surface:
    """What a block of pixels' rays hit: float32, components first (3, n) or flat (n,)."""

    hit: np.ndarray
    instance_row: np.ndarray  # row of the per-instance tables (the last for a miss)
    material_row: np.ndarray  # row of the per-material tables (the last for a miss)
    depth: np.ndarray  # metres along the optical axis, 0 for a miss
    points: np.ndarray  # (3, n) world
    normals: np.ndarray  # (3, n) world, facing the camera
    cos_incidence: np.ndarray


def _surface(hits: Hits, hit, directions, ray_z, position, tables: _SceneTables, pixels):
    """The :class:`_Surface` of a block of pixels from the ray-cast hits and hit mask
    (flat, all pixels) and the world ray directions (3, H * W)."""
    hit = hit[pixels]
    distance = np.where(hit, hits.distance[pixels], 0.0).astype(np.float32)
    direction = directions[:, pixels]
    normals = hits.normal[pixels].T.astype(np.float32)
    cos_incidence = -(normals * direction).sum(axis=0)
    return _Surface(
        hit=hit,
        instance_row=np.where(hit, hits.instance[pixels], tables.frame.shape[0] - 1),
        material_row=np.where(hit, hits.material[pixels], tables.color.shape[0] - 1),
        depth=distance * ray_z[pixels],
        points=position[:, None] + direction * distance,
        normals=normals,
        cos_incidence=np.clip(cos_incidence, 0.0, 1.0),
    )


def simulate_rgbd(
    scene: Scene,
    pose: CameraPose,
    config: CameraConfig | None = None,
    rng: np.random.Generator | int | None = None,
    caster: RayCaster | None = None,
) -> RGBDCapture:
    """Simulate one Kinect frame of ``scene`` from ``pose``.

    Parameters
    ----------
    scene : Scene
    pose : CameraPose
    config : CameraConfig, default ``CameraConfig()``
    rng : numpy Generator or seed; the same seed gives the same arrays. Depth and colour
        noise come from two independent child streams of it.
    caster : RayCaster of ``scene``, optional; pass one to reuse it across poses

    Returns
    -------
    RGBDCapture with images of shape (config.height, config.width).
    """
    config = config or CameraConfig()
    depth_rng, color_rng = np.random.default_rng(rng).spawn(2)
    caster = caster or RayCaster(scene)
    tables = _SceneTables(scene, caster)
    shape = (config.height, config.width)
    rays = _camera_rays(config)
    directions = np.einsum("ij,jn->in", pose.rotation().astype(np.float32), rays)
    position = np.asarray(pose.position, np.float32)
    hits = caster.cast(position, directions.T)
    hit = hits.hit

    # Shade block by block (cache-sized temporaries); keep what the depth model needs.
    n = rays.shape[1]
    radiance = np.empty((n, 3), np.float32)
    true_depth, cos_incidence = np.empty(n, np.float32), np.empty(n, np.float32)
    reflectance, specular = np.empty(n, np.float32), np.empty(n, np.float32)
    for start in range(0, n, SHADING_BLOCK):
        block = slice(start, start + SHADING_BLOCK)
        surface = _surface(hits, hit, directions, rays[2], position, tables, block)
        radiance[block] = _shade(surface, tables, config)
        true_depth[block], cos_incidence[block] = surface.depth, surface.cos_incidence
        reflectance[block] = tables.reflectance.take(surface.material_row)
        specular[block] = tables.specular.take(surface.material_row)

    depth = _measure_depth(
        *(a.reshape(shape) for a in (true_depth, reflectance, specular, cos_incidence)),
        hit.reshape(shape),
        config,
        depth_rng,
    )
    color = _expose(radiance.reshape(*shape, 3), config, color_rng)
    return RGBDCapture(
        color=color,
        depth_m=depth,
        intrinsics=config.intrinsics,
        instance=hits.instance.reshape(shape).astype(np.int32),
        true_depth=true_depth.reshape(shape),
        pose=pose,
        config=config,
    )


def _projector_shadow(true_depth: np.ndarray, hit: np.ndarray, config: CameraConfig):
    """Pixels the projector (at +baseline along camera x) cannot see, (H, W) bool.

    A point at column u with disparity d lies on projector column u - d; it is hidden
    when a pixel further right maps to a smaller projector column (it is nearer).
    """
    disparity = np.zeros(true_depth.shape, np.float32)
    np.divide(np.float32(config.baseline_m * config.fx), true_depth, out=disparity, where=hit)
    projector_column = np.arange(true_depth.shape[1], dtype=np.float32)[None, :] - disparity
    right_min = np.minimum.accumulate(projector_column[:, ::-1], axis=1)[:, ::-1]
    hidden = np.zeros(hit.shape, bool)
    hidden[:, :-1] = right_min[:, 1:] < projector_column[:, :-1] - SHADOW_TOLERANCE_PX
    return hit & hidden


def _depth_edges(true_depth: np.ndarray, hit: np.ndarray, gap_m: float) -> np.ndarray:
    """Pixels beside a depth jump of more than ``gap_m`` (or a hit / miss border)."""
    edge = np.zeros(hit.shape, bool)
    for axis in (0, 1):
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis], b[axis] = slice(0, -1), slice(1, None)
        a, b = tuple(a), tuple(b)
        jump = (hit[a] != hit[b]) | (np.abs(true_depth[a] - true_depth[b]) > gap_m)
        edge[a] |= jump
        edge[b] |= jump
    return edge & hit


def _blob_field(shape, sigma_px: float, rng: np.random.Generator) -> np.ndarray:
    """A unit-variance Gaussian random field, float32 (H, W), correlated over
    ``sigma_px`` pixels. ``field < ndtri(p)`` happens with probability p, in blobs."""
    field = _standard_normal(rng, shape)
    if sigma_px > 0:
        kernel = cv2.getGaussianKernel(int(2 * np.ceil(3 * sigma_px) + 1), sigma_px)
        field = cv2.sepFilter2D(field, -1, kernel, kernel, borderType=cv2.BORDER_REFLECT)
        # The separable kernel k k^T has sum of squares sum(k^2)^2: the field's variance.
        field /= np.float32(np.sum(kernel**2))
    return field


def _invalid_probability(reflectance, specular, cos_i, depth, config) -> np.ndarray:
    """Probability that the pattern is lost on a pixel's surface (weak, grazing,
    specular causes combined), float32 (H, W); each cause is evaluated only on the
    pixels it can touch."""
    keep = np.ones(depth.shape, np.float32)
    if config.dark_echo_half > 0:
        z = np.maximum(depth, np.float32(1e-3))
        weak = reflectance * cos_i / (z * z) / np.float32(config.dark_echo_half)
        some = weak < 60  # beyond, 2^-weak is 0 here (and denormals are slow)
        keep[some] = 1 - np.exp2(-weak[some])
    if config.grazing_invalid_max > 0:
        knee = np.float32(np.cos(np.deg2rad(config.grazing_knee_deg)))
        some = cos_i < knee
        keep[some] *= 1 - np.float32(config.grazing_invalid_max) * (knee - cos_i[some]) / knee
    if config.specular_invalid_max > 0:
        knee = np.float32(config.specular_knee)
        some = specular > knee
        glossy = ((specular[some] - knee) / (1 - knee)) ** 2
        keep[some] *= 1 - np.float32(config.specular_invalid_max) * glossy
    return 1 - keep


def _measure_depth(true_depth, reflectance, specular, cos_i, hit, config, rng) -> np.ndarray:
    """Measured depth, float32 (H, W), metres, 0 = invalid. Inputs (H, W)."""
    disparity_noise = _standard_normal(rng, true_depth.shape)
    edge_draw = rng.random(true_depth.shape, dtype=np.float32)
    blobs = _blob_field(true_depth.shape, config.invalid_blob_px, rng)

    sigma, step = config.disparity_sigma_px, config.disparity_step_px
    if sigma > 0 or step > 0:
        focal_baseline = np.float32(config.baseline_m * config.fx)
        disparity = np.zeros(true_depth.shape, np.float32)
        np.divide(focal_baseline, true_depth, out=disparity, where=hit)
        if sigma > 0:
            disparity += np.float32(sigma) * disparity_noise
        if step > 0:
            disparity = np.rint(disparity / np.float32(step)) * np.float32(step)
        valid = hit & (disparity > 0)
        depth = np.zeros(true_depth.shape, np.float32)
        np.divide(focal_baseline, disparity, out=depth, where=valid)
    else:  # exact: b f / (b f / z) would lose an ulp
        valid, depth = hit.copy(), true_depth
    valid &= (depth >= config.min_depth_m) & (depth <= config.max_depth_m)

    if config.projector_shadow:
        valid &= ~_projector_shadow(true_depth, hit, config)
    if config.edge_invalid_probability > 0:
        edges = _depth_edges(true_depth, hit, config.edge_gap_m)
        valid &= ~(edges & (edge_draw < config.edge_invalid_probability))
    probability = _invalid_probability(reflectance, specular, cos_i, true_depth, config)
    risky = valid & (probability > NEGLIGIBLE_PROBABILITY)
    valid[risky] = blobs[risky] >= ndtri(probability[risky])
    return np.where(valid, depth, np.float32(0.0))


def _shade(surface: _Surface, tables: _SceneTables, config: CameraConfig) -> np.ndarray:
    """Linear radiance (n, 3), float32, of a block of pixels, before exposure and noise.
    Table lookups use ``take`` with non-negative rows: much faster than fancy indexing."""
    instance, material = surface.instance_row, surface.material_row
    px, py, pz = surface.points
    nx, ny, nz = surface.normals
    # Hit points and normals in their object's frame (yaw about z, then translation).
    c, s, ox, oy, oz = tables.frame.take(instance, axis=0).T
    lx, ly = px - ox, py - oy
    local_points = (c * lx + s * ly, c * ly - s * lx, pz - oz)
    local_normals = (c * nx + s * ny, c * ny - s * nx, nz)
    u, v = textures.surface_coordinates(local_points, local_normals)
    footprint = surface.depth / np.float32(config.fx)
    footprint /= np.maximum(surface.cos_incidence, np.float32(MIN_FOOTPRINT_COS))
    pattern = textures.sample_texture(
        tables.texture.take(material), u, v, tables.scale.take(material), footprint
    )

    light = tables.ceiling_light
    tx, ty, tz = light[0] - px, light[1] - py, light[2] - pz
    light_distance = np.maximum(np.sqrt(tx * tx + ty * ty + tz * tz), np.float32(1e-6))
    lambert = np.clip((nx * tx + ny * ty + nz * tz) / light_distance, 0.0, 1.0)
    falloff_m = np.float32(config.ceiling_light_falloff_m)
    falloff = 1 / (1 + (light_distance / falloff_m) ** 2)
    shade = np.float32(config.ambient) + np.float32(config.ceiling_light) * lambert * falloff
    shade += np.float32(config.headlight) * surface.cos_incidence
    shade *= pattern
    radiance = tables.color.take(material, axis=0)  # misses have colour 0
    radiance *= shade[:, None]
    emissive = tables.emissive.take(material)
    if emissive.any():
        glow = np.float32(config.screen_luminance) * pattern[emissive]
        radiance[emissive] += glow[:, None] * np.asarray(SCREEN_TINT, np.float32)
    return radiance


@lru_cache(maxsize=1)
def _srgb_table(levels: int = 4096) -> np.ndarray:
    """uint8 sRGB code of linear values ``i / (levels - 1)``, shape (levels,)."""
    linear = np.linspace(0.0, 1.0, levels)
    srgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)
    table = np.rint(srgb * 255).astype(np.uint8)
    table.setflags(write=False)
    return table


def _motion_kernel(length_px: float, angle_deg: float) -> np.ndarray:
    """A normalised line kernel of ``length_px`` along ``angle_deg`` (image x, y down)."""
    size = int(np.ceil(length_px)) | 1
    kernel = np.zeros((size, size), np.float32)
    centre = size // 2
    angle = np.deg2rad(angle_deg)
    for t in np.linspace(-length_px / 2, length_px / 2, 4 * size):
        col = int(round(centre + t * np.cos(angle)))
        row = int(round(centre + t * np.sin(angle)))
        kernel[row, col] += 1.0
    return kernel / kernel.sum()


def _expose(radiance: np.ndarray, config: CameraConfig, rng: np.random.Generator) -> np.ndarray:
    """Linear radiance (H, W, 3) to a noisy 8-bit sRGB image (H, W, 3) uint8."""
    noise = _standard_normal(rng, radiance.shape)
    signal = radiance * np.float32(config.exposure)
    dx, dy = config.misregistration_px
    if dx or dy:
        shift = np.float32([[1, 0, dx], [0, 1, dy]])
        size = (signal.shape[1], signal.shape[0])
        signal = cv2.warpAffine(signal, shift, size, borderMode=cv2.BORDER_REPLICATE)
    if config.motion_blur_px > 1:
        kernel = _motion_kernel(config.motion_blur_px, config.motion_blur_angle_deg)
        signal = cv2.filter2D(signal, -1, kernel, borderType=cv2.BORDER_REFLECT)
    table = _srgb_table()
    flat_signal, flat_noise = signal.reshape(-1), noise.reshape(-1)
    image = np.empty(flat_signal.shape, np.uint8)
    for start in range(0, flat_signal.size, SHADING_BLOCK):
        block = slice(start, start + SHADING_BLOCK)
        values = flat_signal[block].copy()
        if config.read_noise > 0 or config.shot_noise > 0:
            variance = np.float32(config.read_noise**2) + np.float32(config.shot_noise) * values
            values += np.sqrt(variance) * flat_noise[block]  # radiance >= 0: variance too
        values *= np.float32(table.size - 1)
        values += np.float32(0.5)
        np.clip(values, 0, table.size - 1, out=values)
        image[block] = table.take(values.astype(np.uint16))
    return image.reshape(signal.shape)
