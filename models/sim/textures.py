"""Procedural surface textures for the RGB-D camera's colour image.

Every texture of :class:`models.sim.world.Material` ("plain", "wood", "fabric",
"grain", "checker", "screen") is a tileable square of ``TILE_TEXELS`` x ``TILE_TEXELS``
luminance factors (mean about 1, so a surface keeps its material colour on average).
A tile spans ``TILE_PERIODS`` periods of the pattern, i.e. ``TILE_PERIODS *
texture_scale_m`` metres of surface. Surfaces are mapped by triplanar projection in the
object's own frame (:func:`surface_coordinates`), so a texture sticks to its object
wherever the object stands.

To keep the camera free of aliasing (which would hand SIFT keypoints that no real camera
sees), each tile is stored as a pyramid of ``MIP_LEVELS`` progressively blurred copies at
full size (level l: periodic Gaussian of sigma ``0.5 * 2^l`` texels), and each pixel reads
the level matching its footprint on the surface (:func:`sample_texture`).

The patterns:

- ``plain``: paint, 3 % low-frequency unevenness;
- ``wood``: growth rings (one ring per period) warped by low-frequency noise, with fine
  fibres along the grain; the grain runs along the tile's first axis (horizontal on
  vertical faces);
- ``fabric``: a plain weave of two threads per period, each thread shaded across its
  width, with fibre noise;
- ``grain``: multi-octave noise (leather, cardboard, carpet, soil);
- ``checker``: two squares per period, factors 0.35 and 1.0 (calibration boards,
  tiles);
- ``screen``: window-like rectangles and text lines on a dark background; the camera
  also makes it emissive (a monitor that is on).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

TEXTURES = ("plain", "wood", "fabric", "grain", "checker", "screen")
#: Textures the camera renders as light sources (plus their reflected light).
EMISSIVE_TEXTURES = frozenset({"screen"})
TILE_TEXELS = 256
TILE_PERIODS = 4
MIP_LEVELS = 6
#: Fixed seed of the tiles: a texture looks the same in every run and process.
TILE_SEED = 20140423


def texture_index(name: str) -> int:
    """Index of a texture name in :data:`TEXTURES` (ValueError names the unknown one)."""
    try:
        return TEXTURES.index(name)
    except ValueError:
        raise ValueError(f"unknown texture {name!r}; known: {', '.join(TEXTURES)}") from None


def _frequencies(size: int) -> tuple[np.ndarray, np.ndarray]:
    f = np.fft.fftfreq(size)  # cycles per texel
    return np.meshgrid(f, f, indexing="ij")  # (rows, columns)


def _periodic_blur(tile: np.ndarray, sigma_texels: float) -> np.ndarray:
    if sigma_texels <= 0:
        return tile
    fr, fc = _frequencies(tile.shape[0])
    gain = np.exp(-2 * (np.pi * sigma_texels) ** 2 * (fr**2 + fc**2))
    return np.real(np.fft.ifft2(np.fft.fft2(tile) * gain))


def _noise(rng, wavelength_rows: float, wavelength_cols: float | None = None) -> np.ndarray:
    """Tileable Gaussian noise, zero mean, unit std, with features of the given
    wavelengths (texels) along rows and columns."""
    wavelength_cols = wavelength_rows if wavelength_cols is None else wavelength_cols
    fr, fc = _frequencies(TILE_TEXELS)
    spectrum = np.exp(-0.5 * ((fr * wavelength_rows) ** 2 + (fc * wavelength_cols) ** 2) * 4)
    field = np.real(np.fft.ifft2(np.fft.fft2(rng.standard_normal((TILE_TEXELS,) * 2)) * spectrum))
    field -= field.mean()
    return field / field.std()


def _grid() -> tuple[np.ndarray, np.ndarray]:
    """Row and column coordinates of every texel in periods, [0, TILE_PERIODS)."""
    t = np.arange(TILE_TEXELS) * (TILE_PERIODS / TILE_TEXELS)
    return np.meshgrid(t, t, indexing="ij")


def _plain(rng) -> np.ndarray:
    return 1.0 + 0.03 * _noise(rng, 48)


def _wood(rng) -> np.ndarray:
    rows, _ = _grid()
    warp = _noise(rng, 96, 160)
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * (rows + 0.35 * warp))
    fibres = _noise(rng, 2, 40)  # short across the grain, long along it
    return 0.72 + 0.4 * rings**3 + 0.06 * fibres


def _fabric(rng) -> np.ndarray:
    rows, cols = _grid()
    threads_r, threads_c = np.floor(2 * rows), np.floor(2 * cols)
    across_r, across_c = 2 * rows - threads_r, 2 * cols - threads_c
    warp_on_top = (threads_r + threads_c) % 2 == 0
    # A thread running along the rows is shaded across its width (the column direction).
    profile = np.where(warp_on_top, np.sin(np.pi * across_c), np.sin(np.pi * across_r))
    fibres = np.where(warp_on_top, _noise(rng, 12, 1.5), _noise(rng, 1.5, 12))
    return 0.62 + 0.45 * profile + 0.06 * fibres + 0.03 * _noise(rng, 96)


def _grain(rng) -> np.ndarray:
    period = TILE_TEXELS / TILE_PERIODS
    octaves = 0.6 * _noise(rng, period / 2) + 0.35 * _noise(rng, period / 8)
    octaves += 0.2 * _noise(rng, period / 24)
    return np.clip(1.0 + 0.3 * octaves / octaves.std(), 0.3, 1.7)


def _checker(rng) -> np.ndarray:
    rows, cols = _grid()
    odd = (np.floor(2 * rows) + np.floor(2 * cols)) % 2 == 1
    return np.where(odd, 0.35, 1.0) + 0.01 * _noise(rng, 8)


def _screen(rng) -> np.ndarray:
    tile = np.full((TILE_TEXELS, TILE_TEXELS), 0.08)
    rows = np.arange(TILE_TEXELS)
    for _ in range(10):
        r0, c0 = rng.integers(TILE_TEXELS, size=2)
        height, width = rng.integers(24, 110, size=2)
        level = rng.uniform(0.35, 1.0)
        window = np.ix_((r0 + rows[:height]) % TILE_TEXELS, (c0 + rows[:width]) % TILE_TEXELS)
        # Text: dark lines of random length every 6 texels below a title bar.
        text = np.ones((height, width))
        for line in range(10, height - 4, 6):
            length = rng.integers(width // 4, width)
            text[line : line + 2, 4 : min(length, width - 4)] = 0.25
        text[:8] = 0.6
        tile[window] = level * text
    return tile / tile.mean()


_GENERATORS = {
    "plain": _plain,
    "wood": _wood,
    "fabric": _fabric,
    "grain": _grain,
    "checker": _checker,
    "screen": _screen,
}


@lru_cache(maxsize=1)
def texture_pyramid() -> np.ndarray:
    """All tiles with their blurred levels, float32 of shape (len(TEXTURES), MIP_LEVELS,
    TILE_TEXELS, TILE_TEXELS), read-only; built once per process (~0.3 s)."""
    pyramid = np.empty((len(TEXTURES), MIP_LEVELS, TILE_TEXELS, TILE_TEXELS), np.float32)
    for t, name in enumerate(TEXTURES):
        rng = np.random.default_rng([TILE_SEED, t])
        tile = _GENERATORS[name](rng)
        for level in range(MIP_LEVELS):
            pyramid[t, level] = _periodic_blur(tile, 0.5 * 2**level if level else 0.0)
    pyramid.setflags(write=False)
    return pyramid


def surface_coordinates(points, normals) -> tuple[np.ndarray, np.ndarray]:
    """Triplanar texture coordinates (u, v), metres, each of shape (n,).

    ``points``, ``normals``: (x, y, z) component arrays, each (n,), in the object's frame
    (z up). A face is projected on the coordinate plane its normal is closest to: faces
    along x use (y, z), along y (x, z), horizontal faces (x, y); on vertical faces v is
    the height.
    """
    ax, ay, az = (np.abs(n) for n in normals)
    along_x = (ax >= ay) & (ax >= az)
    horizontal = ~along_x & (az >= ay)
    u = np.where(along_x, points[1], points[0])
    v = np.where(horizontal, points[1], points[2])
    return u, v


def sample_texture(
    texture: np.ndarray,
    u_m: np.ndarray,
    v_m: np.ndarray,
    scale_m: np.ndarray,
    footprint_m: np.ndarray,
) -> np.ndarray:
    """Luminance factors of surface points, float32 of shape (n,).

    Parameters
    ----------
    texture : int array (n,), index into :data:`TEXTURES`
    u_m, v_m : (n,) surface coordinates, metres (:func:`surface_coordinates`)
    scale_m : (n,) texture period, metres (``Material.texture_scale_m``)
    footprint_m : (n,) size of the pixel on the surface, metres; picks the blur level
    """
    pyramid = texture_pyramid()
    per_texel = np.float32(TILE_TEXELS / TILE_PERIODS) / np.maximum(scale_m, np.float32(1e-6))
    ratio = np.maximum(footprint_m * per_texel, np.float32(1.0))
    level = np.minimum(np.rint(np.log2(ratio)), MIP_LEVELS - 1).astype(np.int32)
    mask = TILE_TEXELS - 1
    column = np.floor(u_m * per_texel).astype(np.int64) & mask
    row = np.floor(v_m * per_texel).astype(np.int64) & mask
    flat = ((texture * MIP_LEVELS + level) * TILE_TEXELS + row) * TILE_TEXELS + column
    return pyramid.reshape(-1)[flat]
