"""The rotating 2-D laser: a SICK LMS200 turned about a vertical axis by a platform.

This is the sensor of paper 000 (section II): the LMS200 scans a 180 deg fan at 0.5 deg
steps in a vertical plane, and the platform turns that plane about the vertical axis.

Geometry (Eq. (1), DESIGN.md "Polar scan")
------------------------------------------
In the SENSOR frame (z up along the platform's rotation axis, +y the robot's heading,
+x to its right; phi measured from +y towards +x) the beam of platform angle ``phi`` and
beam angle ``theta`` starts at the optical centre ``o(phi) = c (sin phi, cos phi, 0)``
and runs along the unit vector
``d(theta, phi) = (cos theta sin(phi - eps), cos theta cos(phi - eps), sin theta)``,
so its return at range ``rho`` is exactly Eq. (1)'s point ``o + rho d``
(:func:`models.scan.geometry.polar_to_cartesian`). :class:`LaserPose` places the
sensor frame in the world (z up, metres): sensor +y is the world direction
``(cos heading, sin heading, 0)``, sensor +x is ``(sin heading, -cos heading, 0)``,
sensor z is world up; an optional small ``pitch`` (about sensor +x, positive tips +y
up) and ``roll`` (about sensor +y, positive tips +x down) follow, so
``p_world = R_heading R_x(pitch) R_y(roll) p_sensor + position``.

Measurement model (defaults in :class:`LaserConfig`)
----------------------------------------------------
Every beam is first cast noise-free. The quantities below use the hit's NIR
``reflectance`` R and specularity S (:class:`models.sim.world.Material`), the cosine of
its incidence angle ``cos i`` and its range ``rho``; ``s = R cos i / max(rho, 1 m)^2``
is the echo strength of a Lambertian target (radar equation, relative units).

- Range noise: ``rho + b + N(0, sigma^2)`` with the per-return statistical error
  ``sigma = sigma_m (1 + sigma_per_m (rho - 1 m)_+) (1 + dark_gain (1 - R cos i))``.
  LMS200 datasheet (SICK 8 008 970, "Technical description LMS200/211/221/291"), mm
  mode, 1-8 m: statistical error 5 mm (1 sigma), systematic error +-15 mm. The mild
  growth with range and with a weak echo (dark or grazing) is a modelling choice
  (``sigma_per_m`` 3 %/m, ``dark_gain`` 1: a black grazing target doubles sigma).
  ``b`` is one bias per scan, ``N(0, (systematic/3)^2)`` clipped to +-systematic: the
  datasheet's systematic error read as a 3-sigma bound of a unit's offset.
- Quantisation: ranges are rounded to ``range_resolution_m`` (1 mm in mm mode, 10 mm
  in cm mode; datasheet "measurement resolution") and stored as float32.
- Range limit: no return (range 0, DESIGN.md) when the noise-free or the measured range
  exceeds ``max_range_m`` (8 m in mm mode, 80 m in cm mode; datasheet's mm / cm modes,
  the LMS200 reporting 13-bit values) or nothing is hit.
- Dropouts, independent causes combined as ``1 - prod(1 - p)``:
  weak echo ``p = 2^(-s / dropout_echo_half)`` (dark and far surfaces; the half-point
  ``1e-3`` is the echo of the datasheet's 10 % remission target at 10 m, not a
  measurement); grazing ``p = grazing_max (cos_knee - cos i)_+ / cos_knee`` beyond
  ``grazing_knee_deg`` (80 deg); specular ``p = specular_max g (1 - cos^n i)`` with
  ``g = ((S - knee) / (1 - knee))_+^2``, knee 0.3 (chrome and glass mirror the pulse away
  unless hit head-on, n = 20; varnish and laminate do not).
- Mixed pixels ("veiling"): the LMS200's spot diverges by about 4.4 mrad (0.25 deg,
  datasheet spot size). Beams whose neighbours do not lie on their plane (a depth edge
  or a hit / no-hit border) are cast again with ``mixed_subrays`` sub-rays on a circle
  of ``1/sqrt(2)`` of the beam's half-divergence (the circle halving a uniform disc's
  area). If the sub-rays disagree by more than ``mixed_gap_m``, the beam drops out with
  ``edge_dropout_probability``, else with ``mixed_probability`` it returns the echo of
  its whole footprint: the range between the near and far surfaces weighted by each
  one's echo strength (jittered by half a sub-ray's weight, so that veiling points fill
  the gap), or the near surface alone when the rest of the footprint has no echo.
  Otherwise the centre ray's return stands. A mixed return's ground truth (instance,
  true range) is its nearer surface.
- Reflectance (intensity): ``levels - 1`` times the log compression
  ``log(1 + g s (1 + n)) / log(1 + g)`` of the echo strength, ``g = intensity_gain``
  (100), ``n ~ N(0, intensity_noise^2)`` (5 % speckle), rounded to integer levels
  (256: the LMS200's 8-bit remission values). 0 where there is no return.

:meth:`LaserConfig.noiseless` switches every random effect off (noise, bias,
quantisation, dropouts, mixed pixels), leaving the exact ray-cast ranges.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from models.scan.geometry import polar_to_cartesian
from models.scan.polar import PolarScan
from models.sim.raycast import Hits, RayCaster
from models.sim.rigid import RigidPose, rotate
from models.sim.world import Scene

#: The echo strength uses ranges of at least this much (the receiver's near-field
#: compression keeps close echoes from growing without bound), metres.
ECHO_REFERENCE_RANGE_M = 1.0


@dataclass(frozen=True)
class LaserConfig:
    """Scan pattern, Eq. (1) offsets and the measurement model; see the module docstring.

    Angles in degrees, distances in metres. ``theta``: beam angle in the scanning plane,
    ``phi``: platform angle, both inclusive ranges sampled every ``*_step_deg``.
    """

    theta_min_deg: float = -90.0  # LMS200: 180 deg fan ...
    theta_max_deg: float = 90.0
    theta_step_deg: float = 0.5  # ... at 0.5 deg (361 beams); paper 000 section II
    phi_min_deg: float = -90.0  # platform sweep of 180 deg centred on the heading
    phi_max_deg: float = 90.0
    phi_step_deg: float = 0.5  # 361 scan lines
    c_m: float = 0.010  # optical centre offset from the rotation axis, paper 000 Eq. (1)
    epsilon_deg: float = 4.0  # scan plane offset, paper 000 Eq. (1)
    max_range_m: float = 8.0  # mm mode (80 m in cm mode), LMS200 datasheet
    range_resolution_m: float = 0.001  # mm mode (0.010 in cm mode); 0 = no rounding
    range_sigma_m: float = 0.005  # statistical error, 1 sigma, LMS200 datasheet
    range_sigma_per_m: float = 0.03  # relative growth of sigma per metre beyond 1 m
    range_sigma_dark_gain: float = 1.0  # sigma x (1 + gain (1 - R cos i))
    systematic_error_m: float = 0.015  # +-15 mm (mm mode), LMS200 datasheet
    dropout_echo_half: float = 1.0e-3  # echo strength with 50 % dropouts; 0 = none
    grazing_knee_deg: float = 80.0  # incidence beyond which grazing dropouts start
    grazing_dropout_max: float = 0.5  # dropout probability at 90 deg incidence
    specular_knee: float = 0.3  # specularity below which the pulse is not lost
    specular_dropout_max: float = 0.8  # dropout probability of a mirror (S = 1) off-axis
    specular_lobe_exponent: float = 20.0  # cos^n i: width of the head-on specular lobe
    beam_divergence_mrad: float = 4.4  # full angle, LMS200 spot size
    mixed_subrays: int = 4  # sub-rays per edge beam; 0 = no mixed pixels
    mixed_gap_m: float = 0.05  # sub-ray disagreement that makes a depth edge
    mixed_probability: float = 0.5  # an edge beam returns the footprint's mixed echo
    edge_dropout_probability: float = 0.15  # an edge beam returns nothing
    intensity_levels: int = 256  # LMS200 remission output, 8 bit
    intensity_gain: float = 100.0  # g of the log compression
    intensity_noise: float = 0.05  # relative speckle of the echo strength

    def __post_init__(self) -> None:
        for name in ("theta_step_deg", "phi_step_deg", "max_range_m", "intensity_levels"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive")
        if self.theta_max_deg < self.theta_min_deg or self.phi_max_deg < self.phi_min_deg:
            raise ValueError("angle ranges must have max >= min")
        if abs(self.theta_min_deg) > 90 or abs(self.theta_max_deg) > 90:
            raise ValueError("theta must lie within +-90 deg")
        if self.mixed_subrays < 0:
            raise ValueError("mixed_subrays must be >= 0")
        if self.mixed_probability + self.edge_dropout_probability > 1:
            raise ValueError("mixed_probability + edge_dropout_probability must be <= 1")

    @classmethod
    def noiseless(cls, **overrides) -> LaserConfig:
        """The same scan pattern with every random effect off: exact ray-cast ranges."""
        quiet = dict(
            range_resolution_m=0.0,
            range_sigma_m=0.0,
            systematic_error_m=0.0,
            dropout_echo_half=0.0,
            grazing_dropout_max=0.0,
            specular_dropout_max=0.0,
            mixed_subrays=0,
            mixed_probability=0.0,
            edge_dropout_probability=0.0,
            intensity_noise=0.0,
        )
        return cls(**{**quiet, **overrides})

    @classmethod
    def cm_mode(cls, **overrides) -> LaserConfig:
        """The LMS200's cm mode: 80 m range, 10 mm resolution, +-40 mm systematic error."""
        mode = dict(max_range_m=80.0, range_resolution_m=0.010, systematic_error_m=0.040)
        return cls(**{**mode, **overrides})

    def replace(self, **changes) -> LaserConfig:
        return dataclasses.replace(self, **changes)

    @property
    def theta_rad(self) -> np.ndarray:
        """Beam angles, shape (n_beam,), radians, ascending."""
        return _angles(self.theta_min_deg, self.theta_max_deg, self.theta_step_deg)

    @property
    def phi_rad(self) -> np.ndarray:
        """Platform angles, shape (n_rot,), radians, ascending."""
        return _angles(self.phi_min_deg, self.phi_max_deg, self.phi_step_deg)

    @property
    def epsilon_rad(self) -> float:
        return float(np.deg2rad(self.epsilon_deg))

    @property
    def shape(self) -> tuple[int, int]:
        """``(n_rot, n_beam)``, the file layout of every per-return array."""
        return self.phi_rad.size, self.theta_rad.size

    def range_sigma(self, range_m: np.ndarray, echo: np.ndarray) -> np.ndarray:
        """Statistical range error (1 sigma), metres, of returns at ``range_m`` (m) whose
        ``echo = reflectance * cos(incidence)`` is in [0, 1]; any matching shapes."""
        beyond = np.maximum(np.asarray(range_m, float) - 1.0, 0.0)
        weak = 1.0 - np.clip(echo, 0.0, 1.0)
        return (
            self.range_sigma_m
            * (1.0 + self.range_sigma_per_m * beyond)
            * (1.0 + self.range_sigma_dark_gain * weak)
        )


def _angles(low_deg: float, high_deg: float, step_deg: float) -> np.ndarray:
    count = int(np.floor((high_deg - low_deg) / step_deg + 1e-6)) + 1
    return np.deg2rad(low_deg + step_deg * np.arange(count))


@dataclass(frozen=True)
class LaserPose(RigidPose):
    """Where the sensor frame sits in the world (see the module docstring).

    ``position``: the sensor frame's origin (on the rotation axis, at the height of the
    optical centre), world (x, y, z), metres. ``heading``: direction of sensor +y,
    radians counter-clockwise from world +x. ``pitch``, ``roll``: small tilts of the
    platform, radians.
    """

    position: tuple[float, float, float]
    heading: float
    pitch: float = 0.0
    roll: float = 0.0

    def rotation(self) -> np.ndarray:
        """3x3 sensor-to-world rotation (columns: sensor x, y, z in the world)."""
        ch, sh = np.cos(self.heading), np.sin(self.heading)
        level = np.array([[sh, ch, 0.0], [-ch, sh, 0.0], [0.0, 0.0, 1.0]])
        cp, sp = np.cos(self.pitch), np.sin(self.pitch)
        pitch = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
        cr, sr = np.cos(self.roll), np.sin(self.roll)
        roll = np.array([[cr, 0.0, sr], [0.0, 1.0, 0.0], [-sr, 0.0, cr]])
        return level @ pitch @ roll

    to_sensor = RigidPose.to_local


@lru_cache(maxsize=8)
def _sensor_beams(config: LaserConfig) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (1) in the sensor frame: origins (n_rot, 3) and unit directions
    (n_rot, n_beam, 3) of every beam, read-only."""
    theta, phi, eps = config.theta_rad, config.phi_rad, config.epsilon_rad
    origins = config.c_m * np.stack([np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=1)
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    directions = np.empty((phi.size, theta.size, 3))
    directions[..., 0] = np.sin(phi - eps)[:, None] * cos_t[None, :]
    directions[..., 1] = np.cos(phi - eps)[:, None] * cos_t[None, :]
    directions[..., 2] = sin_t[None, :]
    origins.setflags(write=False)
    directions.setflags(write=False)
    return origins, directions


def laser_rays(pose: LaserPose, config: LaserConfig) -> tuple[np.ndarray, np.ndarray]:
    """World-frame rays of every beam, flattened in file order (row-major over
    ``(n_rot, n_beam)``): origins (n, 3) and unit directions (n, 3), metres, ready for
    :meth:`RayCaster.cast`."""
    origins, directions = _sensor_beams(config)
    rotation = pose.rotation()
    n_beam = directions.shape[1]
    world_origins = np.repeat(pose.to_world(origins), n_beam, axis=0)
    world_directions = rotate(directions.reshape(-1, 3), rotation)
    return world_origins, world_directions


@dataclass(frozen=True, eq=False)
class LaserCapture:
    """One simulated scan and its ground truth, per-return arrays in file layout.

    ``scan``: the measurement (range 0 = no return, reflectance in intensity levels).
    ``instance``: int32 (n_rot, n_beam), index into ``scene.objects`` of the surface the
    return belongs to (the noise-free first hit; a mixed return's nearer surface), -1
    when the beam hits nothing. ``true_range``: float32 (n_rot, n_beam), noise-free
    range to that surface from the optical centre, metres, also where the measurement
    has no return (dropout, beyond range); 0 when nothing is hit. ``mixed``: bool
    (n_rot, n_beam), returns formed from a footprint straddling a depth edge.
    """

    scan: PolarScan
    instance: np.ndarray
    true_range: np.ndarray
    mixed: np.ndarray
    pose: LaserPose
    config: LaserConfig

    def points_world(self) -> np.ndarray:
        """The measured returns in the world frame, (n_rot, n_beam, 3), metres, NaN
        where there is no return."""
        scan = self.scan
        rho = np.where(scan.valid, scan.range, np.nan)
        local = polar_to_cartesian(rho, scan.theta, scan.phi, scan.c, scan.epsilon, np.float64)
        return self.pose.to_world(local)


@dataclass
class _Returns:
    """Noise-free per-beam quantities the measurement is made from, flat (n,)."""

    range: np.ndarray  # metres, inf = no surface within max range
    true_range: np.ndarray  # metres, the surface ``instance`` names; 0 = nothing hit
    instance: np.ndarray
    reflectance: np.ndarray
    specular: np.ndarray
    cos_incidence: np.ndarray
    normal: np.ndarray  # (n, 3), world frame, facing the beam
    echo: np.ndarray  # R cos i / max(rho, 1 m)^2
    mixed: np.ndarray
    edge_dropout: np.ndarray


class _Materials:
    """Reflectance and specularity per material index, with a trailing 0 for misses."""

    def __init__(self, caster: RayCaster):
        self.reflectance = np.array([m.reflectance for m in caster.materials] + [0.0])
        self.specular = np.array([m.specular for m in caster.materials] + [0.0])


def _echo(reflectance, cos_incidence, rho) -> np.ndarray:
    return reflectance * cos_incidence / np.maximum(rho, ECHO_REFERENCE_RANGE_M) ** 2


def _cos_incidence(hits: Hits, directions: np.ndarray) -> np.ndarray:
    normal = hits.normal
    dot = sum(normal[:, c] * directions[:, c] for c in range(3))
    return np.clip(-dot, 0.0, 1.0)


def _usable(hits: Hits, max_range_m: float) -> np.ndarray:
    """Hits close enough to return an echo."""
    return hits.hit & (hits.distance <= max_range_m)


def _noise_free_returns(hits, directions, materials: _Materials, config) -> _Returns:
    usable = _usable(hits, config.max_range_m)
    cos_incidence = _cos_incidence(hits, directions)
    reflectance = materials.reflectance[hits.material]
    rho = np.where(usable, hits.distance, np.inf)
    return _Returns(
        range=rho,
        true_range=np.where(hits.hit, hits.distance, 0.0),
        instance=hits.instance.copy(),
        reflectance=reflectance,
        specular=materials.specular[hits.material],
        cos_incidence=cos_incidence,
        normal=hits.normal,
        echo=_echo(reflectance, cos_incidence, np.where(usable, rho, 1.0)),
        mixed=np.zeros(rho.size, bool),
        edge_dropout=np.zeros(rho.size, bool),
    )


def _edge_candidates(points, normals, usable, gap_m) -> np.ndarray:
    """Beams with a grid neighbour more than ``gap_m`` off their plane (or theirs off
    the neighbour's), or on a usable / unusable border.

    ``points``, ``normals``: (3, n_rot, n_beam) world frame, one plane per coordinate;
    ``usable``: (n_rot, n_beam).
    """
    candidate = np.zeros(usable.shape, bool)
    for axis in (0, 1):
        n = usable.shape[axis]
        first, second = [slice(None)] * 2, [slice(None)] * 2
        first[axis], second[axis] = slice(0, n - 1), slice(1, n)
        first, second = tuple(first), tuple(second)
        step = [points[c][second] - points[c][first] for c in range(3)]
        off_first = np.abs(sum(normals[c][first] * step[c] for c in range(3))) > gap_m
        off_second = np.abs(sum(normals[c][second] * step[c] for c in range(3))) > gap_m
        both = usable[first] & usable[second]
        edge = (usable[first] != usable[second]) | (both & (off_first | off_second))
        candidate[first] |= edge
        candidate[second] |= edge
    return candidate


def _subray_directions(index: np.ndarray, config: LaserConfig) -> np.ndarray:
    """Sensor-frame unit directions (n_c, k, 3) of the sub-rays of beams ``index``
    (flat file order): a circle of 1/sqrt(2) of the half-divergence about each beam."""
    _, directions = _sensor_beams(config)
    rot_index, beam_index = np.divmod(index, directions.shape[1])
    theta = config.theta_rad[beam_index]
    shifted = config.phi_rad[rot_index] - config.epsilon_rad
    centre = directions.reshape(-1, 3)[index]
    # Unit vectors across the beam: along increasing theta and along increasing phi.
    along_theta = np.stack(
        [-np.sin(theta) * np.sin(shifted), -np.sin(theta) * np.cos(shifted), np.cos(theta)], 1
    )
    along_phi = np.stack([np.cos(shifted), -np.sin(shifted), np.zeros_like(shifted)], 1)
    angle = 2 * np.pi * np.arange(config.mixed_subrays) / config.mixed_subrays
    spread = np.tan(0.5e-3 * config.beam_divergence_mrad / np.sqrt(2))
    sub = centre[:, None] + spread * (
        np.cos(angle)[None, :, None] * along_theta[:, None]
        + np.sin(angle)[None, :, None] * along_phi[:, None]
    )
    return sub / np.linalg.norm(sub, axis=2, keepdims=True)


def _mix_edges(
    returns: _Returns,
    centre_points: np.ndarray,
    candidates: np.ndarray,
    pose: LaserPose,
    config: LaserConfig,
    caster: RayCaster,
    materials: _Materials,
    rng: np.random.Generator,
) -> None:
    """Cast sub-rays for the candidate beams (flat bool (n,)) and replace the returns of
    those on a depth edge in place: mixed echo, dropout, or the centre ray's return.
    ``centre_points``: (n, 3) world hit points of the centre rays (0 where unusable)."""
    index = np.flatnonzero(candidates)
    decision = rng.random((2, index.size))
    if index.size == 0:
        return
    k = config.mixed_subrays
    origins, directions = _sensor_beams(config)
    sub_directions = rotate(_subray_directions(index, config).reshape(-1, 3), pose.rotation())
    sub_origins = np.repeat(pose.to_world(origins[index // directions.shape[1]]), k, axis=0)
    sub = caster.cast(sub_origins, sub_directions)
    sub_usable = _usable(sub, config.max_range_m)
    sub_rho = np.where(sub_usable, sub.distance, 0.0)
    sub_points = (sub_origins + sub_directions * sub_rho[:, None]).reshape(-1, k, 3)

    def samples(centre: np.ndarray, subs: np.ndarray) -> np.ndarray:
        """(n_c, k + 1): the centre ray first, then its sub-rays."""
        return np.concatenate([centre[index][:, None], subs.reshape(-1, k)], axis=1)

    usable = samples(np.isfinite(returns.range), sub_usable)
    rho = samples(returns.range, np.where(sub_usable, sub.distance, np.inf))
    cos_i = samples(returns.cos_incidence, _cos_incidence(sub, sub_directions))
    reflectance = samples(returns.reflectance, materials.reflectance[sub.material])
    specular = samples(returns.specular, materials.specular[sub.material])
    instance = samples(returns.instance, sub.instance)

    # A depth edge: a sub-ray off the centre's plane (or the centre off the sub-ray's),
    # or a usable / unusable mix within the footprint.
    step = sub_points - centre_points[index][:, None]
    gap = config.mixed_gap_m
    off = (np.abs(np.einsum("ij,ikj->ik", returns.normal[index], step)) > gap) | (
        np.abs(np.einsum("ikj,ikj->ik", sub.normal.reshape(-1, k, 3), step)) > gap
    )
    centre_usable = usable[:, :1]
    edge = ((centre_usable != usable[:, 1:]) | (centre_usable & usable[:, 1:] & off)).any(1)
    drop = edge & (decision[0] < config.edge_dropout_probability)
    mix = edge & ~drop & (decision[0] < config.edge_dropout_probability + config.mixed_probability)

    # Echo-weighted ranges of the near surface (within the gap of the nearest sample)
    # and of everything behind it.
    finite_rho = np.where(usable, rho, 1.0)
    weight = np.where(usable, np.maximum(_echo(reflectance, cos_i, finite_rho), 1e-12), 0.0)
    nearest = np.argmin(rho, axis=1)
    near_rho = np.take_along_axis(rho, nearest[:, None], 1)[:, 0]
    near = usable & (rho < near_rho[:, None] + gap)
    far = usable & ~near
    w_near = np.where(near, weight, 0.0).sum(1)
    w_far = np.where(far, weight, 0.0).sum(1)
    rho_near = np.where(near, weight * finite_rho, 0.0).sum(1) / np.maximum(w_near, 1e-30)
    rho_far = np.where(far, weight * finite_rho, 0.0).sum(1) / np.maximum(w_far, 1e-30)
    jitter = (decision[1] - 0.5) / (k + 1)
    fraction = np.clip(w_near / np.maximum(w_near + w_far, 1e-30) + jitter, 0.0, 1.0)
    mixed_rho = np.where(w_far > 0, fraction * rho_near + (1 - fraction) * rho_far, rho_near)

    rows = np.flatnonzero(mix)
    chosen, pick = index[rows], nearest[rows]
    returns.range[chosen] = mixed_rho[rows]
    returns.true_range[chosen] = near_rho[rows]
    returns.instance[chosen] = instance[rows, pick]
    returns.reflectance[chosen] = reflectance[rows, pick]
    returns.specular[chosen] = specular[rows, pick]
    returns.cos_incidence[chosen] = cos_i[rows, pick]
    returns.echo[chosen] = weight[rows].mean(axis=1)
    returns.mixed[chosen] = True
    returns.edge_dropout[index[drop]] = True


def simulate_laser(
    scene: Scene,
    pose: LaserPose,
    config: LaserConfig | None = None,
    rng: np.random.Generator | int | None = None,
    caster: RayCaster | None = None,
) -> LaserCapture:
    """Simulate one scan of ``scene`` from ``pose``.

    Parameters
    ----------
    scene : Scene
    pose : LaserPose
    config : LaserConfig, default ``LaserConfig()``
    rng : numpy Generator or seed; the same seed gives the same arrays
    caster : RayCaster of ``scene``, optional; pass one to reuse it across poses

    Returns
    -------
    LaserCapture with arrays of shape ``config.shape`` = (n_rot, n_beam).

    Raises
    ------
    models.scan.polar.ScanValidationError when no beam returns (a scan needs one).
    """
    config = config or LaserConfig()
    rng = np.random.default_rng(rng)
    caster = caster or RayCaster(scene)
    materials = _Materials(caster)
    shape = config.shape
    origins, directions = laser_rays(pose, config)
    hits = caster.cast(origins, directions)
    returns = _noise_free_returns(hits, directions, materials, config)
    if config.mixed_subrays > 0 and (config.mixed_probability + config.edge_dropout_probability):
        usable = np.isfinite(returns.range)
        points = origins + directions * np.where(usable, returns.range, 0.0)[:, None]
        candidates = _edge_candidates(
            points.astype(np.float32).T.reshape(3, *shape),
            hits.normal.astype(np.float32).T.reshape(3, *shape),
            usable.reshape(shape),
            config.mixed_gap_m,
        )
        _mix_edges(returns, points, candidates.ravel(), pose, config, caster, materials, rng)
    measured = _measure(returns, config, rng)
    intensity = _intensity(returns.echo, measured > 0, config, rng)
    scan = PolarScan(
        range=measured.reshape(shape),
        theta=config.theta_rad,
        phi=config.phi_rad,
        reflectance=intensity.reshape(shape),
        c=config.c_m,
        epsilon=config.epsilon_rad,
        max_range=config.max_range_m,
    )
    return LaserCapture(
        scan=scan,
        instance=returns.instance.reshape(shape).astype(np.int32),
        true_range=returns.true_range.reshape(shape).astype(np.float32),
        mixed=returns.mixed.reshape(shape),
        pose=pose,
        config=config,
    )


def _specular_excess(specular: np.ndarray, knee: float) -> np.ndarray:
    """``((S - knee) / (1 - knee))_+^2``: 0 for matt to satin surfaces, 1 for a mirror."""
    return np.clip((specular - knee) / (1.0 - knee), 0.0, 1.0) ** 2


def _dropout_probability(returns: _Returns, config: LaserConfig) -> np.ndarray:
    """Probability (n,) that a return is lost, its causes independent; each is evaluated
    only on the returns it can touch."""
    keep = np.ones(returns.range.size)
    if config.dropout_echo_half > 0:
        weak = returns.echo / config.dropout_echo_half
        some = weak < 60.0  # beyond, 2^-weak is 0 in float64 terms (and denormals slow)
        keep[some] = 1.0 - np.exp2(-weak[some])
    cos_i = returns.cos_incidence
    if config.grazing_dropout_max > 0:
        knee = np.cos(np.deg2rad(config.grazing_knee_deg))
        some = cos_i < knee
        keep[some] *= 1.0 - config.grazing_dropout_max * (knee - cos_i[some]) / knee
    if config.specular_dropout_max > 0:
        some = returns.specular > config.specular_knee
        glossy = _specular_excess(returns.specular[some], config.specular_knee)
        lobe = cos_i[some] ** config.specular_lobe_exponent
        keep[some] *= 1.0 - config.specular_dropout_max * glossy * (1.0 - lobe)
    return 1.0 - keep


def _measure(returns: _Returns, config: LaserConfig, rng: np.random.Generator) -> np.ndarray:
    """Measured ranges, float32 (n,), metres, 0 = no return."""
    noise = rng.standard_normal(returns.range.size, dtype=np.float32)
    dropout_draw = rng.random(returns.range.size, dtype=np.float32)
    bound = config.systematic_error_m
    bias = float(np.clip(rng.normal(0.0, bound / 3), -bound, bound)) if bound > 0 else 0.0
    present = np.isfinite(returns.range) & ~returns.edge_dropout
    rho = np.where(present, returns.range, 0.0)
    sigma = config.range_sigma(rho, returns.reflectance * returns.cos_incidence)
    measured = rho + bias + sigma * noise
    present &= dropout_draw >= _dropout_probability(returns, config)
    if config.range_resolution_m > 0:
        measured = np.round(measured / config.range_resolution_m) * config.range_resolution_m
    measured = measured.astype(np.float32)
    present &= (measured > 0) & (measured.astype(np.float64) <= config.max_range_m)
    return np.where(present, measured, np.float32(0.0))


def _intensity(echo, present, config: LaserConfig, rng: np.random.Generator) -> np.ndarray:
    """Reflectance values in intensity levels, float32 (n,), 0 where nothing returns."""
    speckle = 1.0 + config.intensity_noise * rng.standard_normal(echo.size, dtype=np.float32)
    gain = config.intensity_gain
    level = np.log1p(gain * np.clip(echo * speckle, 0.0, None)) / np.log1p(gain)
    top = config.intensity_levels - 1
    values = np.clip(np.round(top * level), 0, top).astype(np.float32)
    return np.where(present, values, np.float32(0.0))
