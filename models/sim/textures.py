"""Procedural surface textures for the RGB-D camera's colour image.

Every texture of :class:`models.sim.world.Material` ("plain", "wood", "fabric",
"grain", "checker", "screen") is a tileable square of ``TILE_TEXELS`` x ``TILE_TEXELS``
luminance factors (mean about 1, so a surface keeps its material colour on average).
A tile spans ``TILE_PERIODS`` periods of the pattern, i.e. ``TILE_PERIODS *
texture_scale_m`` metres of surface. Surfaces are mapped by triplanar projection in the
object's own frame (:func:`surface_coordinates`), so a texture sticks to its object
wherever the object stands.

To keep the camera free of aliasing (which would hand SIFT keypoints that no real camera
sees), each tile is stored as a mipmap of ``MIP_LEVELS`` levels, level l being the tile
low-passed (periodic Gaussian, sigma 1 texel of the level above) and decimated to
``TILE_TEXELS / 2^l`` texels a side; each pixel reads the level whose texels match its
footprint on the surface (:func:`sample_texture`).

The patterns:

- ``plain``: paint, 3 % low-frequency unevenness;
- ``wood``: dark latewood rings (one per period) bent by figure noise, with pores and
  streaks along the grain; the grain runs along u (horizontal on vertical faces);
- ``fabric``: a plain weave of two threads per period, each thread shaded across its
  width, with fibre noise and a mottle (uneven dye) that survives at a distance;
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
TILE_TEXELS = 512
TILE_PERIODS = 8
MIP_LEVELS = 7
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
    return 1.0 + 0.03 * _noise(rng, 96)


def _wood(rng) -> np.ndarray:
    rows, _ = _grid()
    period = TILE_TEXELS / TILE_PERIODS
    # Rings (one per period across the grain) bent by figure noise long along the grain.
    figure = _noise(rng, 1.5 * period, 6 * period)
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * (rows + 0.6 * figure))
    pores = _noise(rng, 1.5, period)  # short across the grain, long along it
    streaks = _noise(rng, period / 3, 1.5 * period)
    return 1.08 - 0.5 * rings**3 + 0.07 * pores + 0.1 * streaks


def _fabric(rng) -> np.ndarray:
    rows, cols = _grid()
    period = TILE_TEXELS / TILE_PERIODS
    threads_r, threads_c = np.floor(2 * rows), np.floor(2 * cols)
    across_r, across_c = 2 * rows - threads_r, 2 * cols - threads_c
    warp_on_top = (threads_r + threads_c) % 2 == 0
    # The thread on top runs along the rows (warp) or the columns (weft) and is shaded
    # across its width.
    profile = np.where(warp_on_top, np.sin(np.pi * across_c), np.sin(np.pi * across_r))
    fibres = np.where(warp_on_top, _noise(rng, period / 3, 1.5), _noise(rng, 1.5, period / 3))
    mottle = _noise(rng, 1.5 * period)  # uneven dye and wear, seen from afar
    return 0.62 + 0.45 * profile + 0.06 * fibres + 0.08 * mottle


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
    """Windows of text on a dark desktop; one window per period on average."""
    size = TILE_TEXELS
    tile = np.full((size, size), 0.08)
    period = size // TILE_PERIODS
    steps = np.arange(size)
    for _ in range(TILE_PERIODS**2 // 2):
        r0, c0 = rng.integers(size, size=2)
        height, width = rng.integers(period // 3, 2 * period, size=2)
        window = np.ix_((r0 + steps[:height]) % size, (c0 + steps[:width]) % size)
        # Text: dark lines of random length every 6 texels below a title bar.
        text = np.ones((height, width))
        for line in range(10, height - 4, 6):
            text[line : line + 2, 4 : min(int(rng.integers(width // 4, width)), width - 4)] = 0.25
        text[:8] = 0.6
        tile[window] = rng.uniform(0.35, 1.0) * text
    return tile / tile.mean()


_GENERATORS = {
    "plain": _plain,
    "wood": _wood,
    "fabric": _fabric,
    "grain": _grain,
    "checker": _checker,
    "screen": _screen,
}


def _level_offsets() -> np.ndarray:
    """Start of each (texture, level) in the flat mipmap, int32 (n_textures, MIP_LEVELS)."""
    sizes = (TILE_TEXELS >> np.arange(MIP_LEVELS)) ** 2
    per_texture = int(sizes.sum())
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    return (np.arange(len(TEXTURES))[:, None] * per_texture + starts[None, :]).astype(np.int32)


@lru_cache(maxsize=1)
def texture_mipmaps() -> tuple[np.ndarray, np.ndarray]:
    """All mipmaps in one flat float32 array, and the offset of each (texture, level)
    in it (:func:`_level_offsets`); read-only, built once per process (~0.2 s, 8 MB)."""
    offsets = _level_offsets()
    flat = np.empty(offsets[-1, -1] + (TILE_TEXELS >> (MIP_LEVELS - 1)) ** 2, np.float32)
    for t, name in enumerate(TEXTURES):
        level = _GENERATORS[name](np.random.default_rng([TILE_SEED, t]))
        for index in range(MIP_LEVELS):
            if index:
                level = _periodic_blur(level, 1.0)[::2, ::2]
            flat[offsets[t, index] : offsets[t, index] + level.size] = level.ravel()
    flat.setflags(write=False)
    offsets.setflags(write=False)
    return flat, offsets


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
    footprint_m : (n,) size of the pixel on the surface, metres; picks the mipmap level
    """
    flat, offsets = texture_mipmaps()
    per_texel = np.float32(TILE_TEXELS / TILE_PERIODS) / np.maximum(scale_m, np.float32(1e-6))
    ratio = np.maximum(footprint_m * per_texel, np.float32(1.0))
    # int32 is enough (texel indices of surfaces within 100 m) and halves the traffic.
    level = np.minimum(np.rint(np.log2(ratio)), MIP_LEVELS - 1).astype(np.int32)
    size = np.int32(TILE_TEXELS) >> level  # texels a side at that level
    column = (np.floor(u_m * per_texel).astype(np.int32) >> level) & (size - 1)
    row = (np.floor(v_m * per_texel).astype(np.int32) >> level) & (size - 1)
    start = offsets.reshape(-1).take(texture * np.int32(MIP_LEVELS) + level)
    return flat.take(start + row * size + column)
