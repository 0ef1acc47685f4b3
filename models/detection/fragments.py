"""Fragment features of paper 000, Section III-C, Eq. (6) (after Torralba, Murphy and
Freeman, PAMI 2007):

    v_j(I, r, c) = [ |I * s_j| (x) f_j ]^e * w_j

``s_j`` is one of :data:`SPATIAL_FILTERS`, ``(x)`` the normalised cross-correlation with
the fragment ``f_j``, ``e = 3`` an element-wise exponent and ``w_j`` the spatial mask at
the fragment's offset from the object centre, so a fragment found at ``(r, c)`` votes at
``(r - offset_r, c - offset_c)``, the centre of the object it was cut from. ``w_j`` is a
``(2 m + 1)`` square box around the offset with weights summing to 1 - each vote is the
mean of the delta votes in the box (``m`` = the dictionary's ``mask_radius``; 0 is a
delta, the narrowest mask): an object whose parts sit a pixel or two from where the
training object had them still gets the vote. The mask must sit inside the feature,
before the boosted stumps threshold it; blurring the summed votes afterwards is not
the same.

Conventions (all inside images are row/column, never x/y):

* Images are 2-D float arrays, e.g. BA images in radians ([0, pi]) or any float image in
  [0, 1], or ``(H, W, C)`` stacks of such channels (``models.detection.images``' BA and
  depth), whose fragments each belong to one channel (:func:`apply_filter`); they are
  converted to float32. NaN pixels (no return) must be filled first
  (``models.scan.hole_filling``); any NaN left is treated as 0 after filtering.
* Fragments are stored *already filtered*: they are cut from ``|window * s_j|``, so the
  filter never sees the fragment's own border.
* The *centre pixel* of a window of ``h`` x ``w`` pixels is ``(h // 2, w // 2)``, and of a
  box ``[x0, y0, x1, y1]`` (pixel edges) it is ``(floor((y0 + y1) / 2),
  floor((x0 + x1) / 2))`` - the pixel containing the geometric centre. Offsets are whole
  pixels so that ``w_j`` is an exact shift.
* Border handling: the NCC is defined only where the whole fragment lies inside the
  image; elsewhere the response is 0 (no padding is invented). Flat windows (standard
  deviation below :data:`FLAT_WINDOW_STD`, where float32 correlation is noise) and flat
  fragments also give 0, never NaN. The shift by the offset fills
  with 0. So every map is NaN-free and 0 where the fragment cannot be evaluated.
* Sign: the exponent is odd, ``np.power`` keeps the sign of the NCC (anti-correlation is
  a strong negative feature value), as in the paper. The NCC is clipped to [-1, 1]
  before the exponent only against float error.
* ``w_j`` averages the shifted map over its box with 0 beyond the image (the same
  zero convention), so maps and point features agree everywhere.

Metric probes (not in the paper; docs/DETECTION.md, "Metric probes") are a second kind
of dictionary entry, for images with metric channels (``models.detection.images``'
depth and height above the floor): the value a channel has at a fixed offset from the
candidate centre, in the normalised window - the height above the floor there
(``"height"``), or how much farther the surface there is than the centre's
(``"depth_step"``, metres, clipped to +-:data:`DEPTH_STEP_LIMIT_M`; a pixel without a
return is "farther", +limit). A fragment asks "does this part look like it should?", a
probe "is there something at the seat's height, half a window left of the centre, and
in front of the wall behind?": NCC is blind to both (it removes a window's mean and
scale). Beyond the image a probe reads what it reads where there is no return (an unknown
height, :data:`~models.detection.images.HEIGHT_UNKNOWN_M`; a step of +limit), not 0
(:func:`outside_values`); probes take no vote mask.

Two computations give the same numbers (to ~1e-6): :func:`feature_maps` /
:func:`iter_feature_maps` evaluate whole images with OpenCV correlations (detection, only
for the boosted fragments; the iterator streams one map at a time), and
:func:`features_at` evaluates only the requested points with a vectorised NCC on the
patches that matter (training, all 2400 fragments at ~31 points per object).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from models.detection.images import HEIGHT_UNKNOWN_M, image_channels
from models.progress import Progress, tracked
from models.scan.resample import PixelTransform, crop_and_scale

#: The kinds of dictionary entries: an Eq. (6) fragment, or a metric probe.
FEATURE_KINDS = ("fragment", "height", "depth_step")
FRAGMENT, HEIGHT_PROBE, DEPTH_STEP_PROBE = range(len(FEATURE_KINDS))

#: A depth step probe reads the step clipped to +- this (m): beyond it, "much farther /
#: nearer" is all it needs to say, and a stump's thresholds (drawn uniformly between
#: the feature's extremes) stay dense where steps are informative.
DEPTH_STEP_LIMIT_M = 2.0

#: The probes' offsets (rows, cols) from the centre in the normalised 28 x 56 window:
#: a 7 x 7 grid out to the window's edges.
PROBE_ROWS = (-14, -9, -4, 0, 4, 9, 14)
PROBE_COLS = (-28, -19, -9, 0, 9, 19, 28)

#: Paper 000's exponent ``e`` of Eq. (6).
EXPONENT = 3

#: Height and width every training object is scaled to fit (paper 000, Section III-C).
OBJECT_WINDOW = (28, 56)

#: Fragment side lengths (odd, inclusive) of paper 000: 7x7 to 21x21.
FRAGMENT_SIZES = (7, 21)

#: A window whose standard deviation is below this (image units) counts as flat: its NCC
#: is 0. It only catches float noise in constant regions (OpenCV's own relative test,
#: 10 * FLT_EPSILON of the window's energy, is applied as well).
FLAT_WINDOW_STD = 1e-3

#: Up to this fragment size ``cv2.filter2D`` (direct sums) beats ``cv2.matchTemplate``
#: (DFT); both give the same correlation (measured on 361 x 400: 0.3 vs 0.9 ms at 7x7).
_DIRECT_CORRELATION_MAX_SIZE = 9

_FLT_EPSILON = float(np.finfo(np.float32).eps)


def _kernel(rows) -> np.ndarray:
    return np.array(rows, dtype=np.float32)


#: The spatial filters ``s_j`` (3x3 kernels, applied by correlation; the absolute value
#: taken afterwards makes the flip of a true convolution irrelevant for these kernels):
#:
#: 0. ``delta``: identity, the image itself;
#: 1. ``sobel_col``: Sobel derivative along columns (x), responds to vertical edges;
#: 2. ``sobel_row``: Sobel derivative along rows (y), responds to horizontal edges;
#: 3. ``laplacian``: 4-neighbour Laplacian, responds to blobs and corners;
#: 4. ``box``: 3x3 mean, a smoothed image robust to speckle.
#:
#: Torralba et al. use {delta, dx, dy, Laplacian, ...}; the box blur is our addition for
#: the noisy BA images. Borders are replicated, so a constant image filters to 0 (and the
#: delta to itself) everywhere, including the border.
SPATIAL_FILTERS: tuple[tuple[str, np.ndarray], ...] = (
    ("delta", _kernel([[0, 0, 0], [0, 1, 0], [0, 0, 0]])),
    ("sobel_col", _kernel([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]])),
    ("sobel_row", _kernel([[-1, -2, -1], [0, 0, 0], [1, 2, 1]])),
    ("laplacian", _kernel([[0, 1, 0], [1, -4, 1], [0, 1, 0]])),
    ("box", np.full((3, 3), 1.0 / 9.0, dtype=np.float32)),
)


def _as_image(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim not in (2, 3):
        raise ValueError(f"expected an (H, W) or (H, W, C) image, got shape {image.shape}")
    return np.ascontiguousarray(image, dtype=np.float32)


def _check_channels(image: np.ndarray, dictionary: FragmentDictionary) -> None:
    """A dictionary's fragments are correlated with images of its own channel count
    only: another image would be read channel by channel as if it were that one."""
    if image_channels(image) != dictionary.n_channels:
        raise ValueError(
            f"the fragments are cut from {dictionary.n_channels}-channel images; got an "
            f"image of shape {np.shape(image)}"
        )


def apply_filter(image: np.ndarray, index: int) -> np.ndarray:
    """``|image * s_index|``: channel ``index // len(SPATIAL_FILTERS)`` of the image
    filtered by spatial filter ``index % len(SPATIAL_FILTERS)`` of :data:`SPATIAL_FILTERS`,
    absolute value, float32 ``(H, W)`` (an ``(H, W)`` image has channel 0 only).

    Borders are replicated; NaN pixels in the result are set to 0.
    """
    image = _as_image(image)
    if int(index) < 0:
        raise ValueError(f"filter index {index} is negative")
    channel, index = divmod(int(index), len(SPATIAL_FILTERS))
    if channel >= image_channels(image):
        raise ValueError(
            f"filter index {channel * len(SPATIAL_FILTERS) + index} needs channel {channel}; "
            f"the image has {image_channels(image)}"
        )
    if image.ndim == 3:
        image = np.ascontiguousarray(image[..., channel])
    if index == 0:
        out = np.abs(image)
    else:
        kernel = SPATIAL_FILTERS[index][1]
        out = np.abs(cv2.filter2D(image, cv2.CV_32F, kernel, borderType=cv2.BORDER_REPLICATE))
    return np.nan_to_num(out, copy=False, nan=0.0, posinf=0.0, neginf=0.0)


@dataclass(frozen=True, eq=False)
class FragmentDictionary:
    """A dictionary of ``n`` fragments (and, optionally, metric probes: ``kind``).

    patches : ndarray of shape (n, S, S), float32
        Filtered fragments, fragment ``j`` in ``patches[j, :sizes[j], :sizes[j]]``, zero
        padding elsewhere (``S`` = the largest size).
    sizes : ndarray of shape (n,), int
        Odd side lengths.
    filter_index : ndarray of shape (n,), int
        Channel and filter (:func:`apply_filter`): the fragment is cut from, and
        correlated with, channel ``filter_index // len(SPATIAL_FILTERS)`` of the image
        filtered by ``SPATIAL_FILTERS[filter_index % len(SPATIAL_FILTERS)]``; with one
        channel, an index into :data:`SPATIAL_FILTERS`.
    offset : ndarray of shape (n, 2), int
        (row, col) of the fragment's centre pixel minus the window's centre pixel, in the
        normalised (28 x 56) window.
    source_class : ndarray of shape (n,), int
        Class of the object the fragment was cut from.
    mask_radius : int
        ``m`` of the ``(2 m + 1)`` square vote mask ``w_j`` (0: a delta at the offset).
    n_channels : int
        Channels of the images the fragments are cut from and detect on (1: ``(H, W)``
        images; 2: ``models.detection.images``' ``bearing_angle+depth``).
    kind : ndarray of shape (n,), int, or None (all fragments)
        Index into :data:`FEATURE_KINDS` per entry. A probe (:func:`metric_probes`) reads
        channel ``filter_index // len(SPATIAL_FILTERS)`` unfiltered at ``offset``; its
        patch is a 1 x 1 zero, its source class 0.
    """

    patches: np.ndarray
    sizes: np.ndarray
    filter_index: np.ndarray
    offset: np.ndarray
    source_class: np.ndarray
    mask_radius: int = 0
    n_channels: int = 1
    kind: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.sizes)
        kind = np.zeros(n, np.int64) if self.kind is None else np.asarray(self.kind, np.int64)
        object.__setattr__(self, "kind", kind.reshape(-1))
        if self.kind.shape != (n,) or not np.all((0 <= kind) & (kind < len(FEATURE_KINDS))):
            raise ValueError(f"kind must give one of 0..{len(FEATURE_KINDS) - 1} per entry")
        if np.any(self.sizes[self.kind != FRAGMENT] != 1):
            raise ValueError("a probe's size must be 1")
        if int(self.mask_radius) != self.mask_radius or self.mask_radius < 0:
            raise ValueError(f"mask_radius must be a whole number >= 0, got {self.mask_radius}")
        if int(self.n_channels) != self.n_channels or self.n_channels < 1:
            raise ValueError(f"n_channels must be a whole number >= 1, got {self.n_channels}")
        if self.patches.ndim != 3 or self.patches.shape[0] != n:
            raise ValueError(f"patches must be (n, S, S) with n = {n}, got {self.patches.shape}")
        if self.offset.shape != (n, 2):
            raise ValueError(f"offset must be ({n}, 2), got {self.offset.shape}")
        if self.filter_index.shape != (n,) or self.source_class.shape != (n,):
            raise ValueError("filter_index and source_class must have one entry per fragment")
        if n and (
            np.any(self.sizes % 2 == 0)
            or np.any(self.sizes < 1)
            or np.any(self.sizes > min(self.patches.shape[1:]))
        ):
            raise ValueError("fragment sizes must be odd and fit the patch array")
        n_filters = len(SPATIAL_FILTERS) * int(self.n_channels)
        if n and not np.all((0 <= self.filter_index) & (self.filter_index < n_filters)):
            raise ValueError(f"filter_index out of range 0..{n_filters - 1}")

    def __len__(self) -> int:
        return len(self.sizes)

    @property
    def n_probes(self) -> int:
        """How many entries are metric probes."""
        return int(np.sum(self.kind != FRAGMENT))

    def check_probes(self, channel_names: Sequence[str]) -> None:
        """Raise ``ValueError`` unless every probe reads, unfiltered, the channel its
        kind is for (``"height"`` or ``"depth"``) among the image's ``channel_names``."""
        wanted = {HEIGHT_PROBE: "height", DEPTH_STEP_PROBE: "depth"}
        for j in np.flatnonzero(self.kind != FRAGMENT):
            channel, spatial = divmod(int(self.filter_index[j]), len(SPATIAL_FILTERS))
            name = wanted[int(self.kind[j])]
            if spatial != 0 or channel >= len(channel_names) or channel_names[channel] != name:
                raise ValueError(
                    f"{FEATURE_KINDS[self.kind[j]]} probe {j} must read the {name} channel "
                    f"unfiltered; it reads filter index {self.filter_index[j]} of channels "
                    f"{list(channel_names)}"
                )

    def patch(self, j: int) -> np.ndarray:
        """Fragment ``j`` as a ``(size, size)`` float32 array."""
        size = int(self.sizes[j])
        return self.patches[j, :size, :size]

    @cached_property
    def unit_templates(self) -> tuple[np.ndarray | None, ...]:
        """Each fragment zero-mean and unit-norm (float32 ``(size, size)``, normalised in
        float64), None for a flat one: what the correlations of every image share."""
        out = []
        for j in range(len(self)):
            if self.kind[j] != FRAGMENT:
                out.append(None)
                continue
            template = self.patch(j).astype(np.float64)
            template -= template.mean()
            flat = template.std() < FLAT_WINDOW_STD
            out.append(None if flat else (template / np.linalg.norm(template)).astype(np.float32))
        return tuple(out)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays for ``np.savez`` (no pickle needed to load them back);
        ``n_channels`` only when above 1 and ``kind`` only with probes, so archives
        without them keep their members."""
        arrays = {
            "patches": self.patches,
            "sizes": self.sizes,
            "filter_index": self.filter_index,
            "offset": self.offset,
            "source_class": self.source_class,
            "mask_radius": np.array(self.mask_radius, dtype=np.int64),
        }
        if self.n_channels > 1:
            arrays["n_channels"] = np.array(self.n_channels, dtype=np.int64)
        if self.n_probes:
            arrays["kind"] = self.kind
        return arrays

    @classmethod
    def from_arrays(cls, arrays) -> FragmentDictionary:
        """Inverse of :meth:`to_arrays`; ``arrays`` is any mapping (e.g. an ``NpzFile``).
        Arrays written before the mask radius existed have a delta mask (0); arrays
        without ``n_channels`` have one channel, without ``kind`` fragments only."""
        optional = ("mask_radius", "n_channels", "kind")
        required = [k for k in cls.__dataclass_fields__ if k not in optional]
        missing = [key for key in required if key not in arrays]
        if missing:
            raise ValueError(f"fragment dictionary arrays lack {missing}")
        return cls(
            patches=np.asarray(arrays["patches"], dtype=np.float32),
            sizes=np.asarray(arrays["sizes"], dtype=np.int64),
            filter_index=np.asarray(arrays["filter_index"], dtype=np.int64),
            offset=np.asarray(arrays["offset"], dtype=np.int64).reshape(-1, 2),
            source_class=np.asarray(arrays["source_class"], dtype=np.int64),
            mask_radius=int(arrays["mask_radius"]) if "mask_radius" in arrays else 0,
            n_channels=_stored_channels(arrays),
            kind=np.asarray(arrays["kind"], dtype=np.int64) if "kind" in arrays else None,
        )

    @classmethod
    def concatenated(cls, dictionaries: Sequence[FragmentDictionary]) -> FragmentDictionary:
        """The fragments of ``dictionaries`` (same vote mask and channels) in order, the
        patches zero-padded to the largest side."""
        if not dictionaries:
            raise ValueError("concatenating needs at least one dictionary")
        layouts = {(d.mask_radius, d.n_channels) for d in dictionaries}
        if len(layouts) > 1:
            raise ValueError(f"dictionaries differ in (mask_radius, n_channels): {sorted(layouts)}")
        side = max(d.patches.shape[1] for d in dictionaries)

        def padded(patches: np.ndarray) -> np.ndarray:
            extra = side - patches.shape[1]
            return np.pad(patches, ((0, 0), (0, extra), (0, extra)))

        return cls(
            np.concatenate([padded(d.patches) for d in dictionaries]),
            np.concatenate([d.sizes for d in dictionaries]),
            np.concatenate([d.filter_index for d in dictionaries]),
            np.concatenate([d.offset for d in dictionaries]),
            np.concatenate([d.source_class for d in dictionaries]),
            dictionaries[0].mask_radius,
            dictionaries[0].n_channels,
            np.concatenate([d.kind for d in dictionaries]),
        )

    def subset(self, indices) -> FragmentDictionary:
        """The fragments ``indices`` (in that order) as a new dictionary."""
        indices = np.asarray(indices, dtype=np.int64)
        return FragmentDictionary(
            self.patches[indices],
            self.sizes[indices],
            self.filter_index[indices],
            self.offset[indices],
            self.source_class[indices],
            self.mask_radius,
            self.n_channels,
            self.kind[indices],
        )


def _stored_channels(arrays) -> int:
    """``n_channels`` of :meth:`FragmentDictionary.to_arrays`' output: absent means 1;
    stored, it is a whole number above 1 (``to_arrays`` writes no other)."""
    if "n_channels" not in arrays:
        return 1
    stored = np.asarray(arrays["n_channels"])
    if stored.shape != () or stored.dtype.kind not in "iu" or int(stored) < 2:
        raise ValueError(f"n_channels must be a whole number above 1, got {stored!r}")
    return int(stored)


def centre_pixel(box) -> tuple[int, int]:
    """(row, col) of the pixel containing the centre of box ``[x0, y0, x1, y1]``."""
    x0, y0, x1, y1 = (float(v) for v in box)
    return int(np.floor((y0 + y1) / 2.0)), int(np.floor((x0 + x1) / 2.0))


def sample_fragments(
    object_windows,
    classes,
    n_fragments: int,
    rng: np.random.Generator,
    sizes: tuple[int, int] = FRAGMENT_SIZES,
    max_tries: int = 50,
    mask_radius: int = 0,
    channels: Sequence[int] | None = None,
) -> FragmentDictionary:
    """Cut ``n_fragments`` random square fragments from normalised object windows.

    object_windows : sequence of float arrays, ``(h, w)`` or all ``(h, w, C)``
        Object crops already scaled with ``scale_to_fit(crop, 28, 56)`` (BA radians or
        [0, 1] floats, holes filled).
    classes : sequence of int, one per window
        Recorded as ``source_class``.
    sizes : (smallest, largest) odd side length, inclusive.
    mask_radius : the vote mask of every fragment (:class:`FragmentDictionary`).
    channels : the channels fragments may be cut from (default all)

    Each fragment: a random odd size, a window drawn uniformly among those at least that
    large (sizes no window can hold are never drawn), a random position fully inside
    it and off its 1-pixel rim, a random channel (of ``channels``) and filter. The
    fragment is cut from the *filtered* window. Flat fragments
    (standard deviation below :data:`FLAT_WINDOW_STD`, e.g. a derivative of a constant
    region) carry no information and are redrawn up to ``max_tries`` times.
    """
    windows = [_as_image(window) for window in object_windows]
    classes = np.asarray(classes, dtype=np.int64)
    if len(windows) != len(classes):
        raise ValueError(f"{len(windows)} windows but {len(classes)} classes")
    counts = {image_channels(window) for window in windows}
    if len(counts) > 1:
        raise ValueError(f"object windows have different channel counts {sorted(counts)}")
    n_channels = counts.pop() if counts else 1
    if channels is None:
        channels = range(n_channels)
    channels = np.asarray(channels, dtype=np.int64).reshape(-1)
    if len(channels) == 0 or channels.min() < 0 or channels.max() >= n_channels:
        raise ValueError(f"fragment channels {channels.tolist()} not in 0..{n_channels - 1}")
    n_filters = len(SPATIAL_FILTERS)
    filter_choices = (channels[:, None] * n_filters + np.arange(n_filters)).reshape(-1)
    smallest, largest = int(sizes[0]), int(sizes[1])
    if smallest % 2 == 0 or largest % 2 == 0 or not 1 <= smallest <= largest:
        raise ValueError(f"sizes must be odd (smallest, largest), got {sizes}")
    # A fragment stays off the window's 1-pixel rim (see below), so it is at most the
    # window's smaller side minus 2.
    fits = np.array([min(w.shape[:2]) - 2 for w in windows], dtype=np.int64)
    candidate_sizes = np.arange(smallest, largest + 1, 2)
    candidate_sizes = candidate_sizes[candidate_sizes <= (fits.max() if len(fits) else 0)]
    if len(candidate_sizes) == 0:
        raise ValueError(f"no object window is at least {smallest} x {smallest} pixels")

    filtered_cache: dict[tuple[int, int], np.ndarray] = {}
    patches = np.zeros((n_fragments, largest, largest), dtype=np.float32)
    out_sizes = np.zeros(n_fragments, dtype=np.int64)
    filters = np.zeros(n_fragments, dtype=np.int64)
    offsets = np.zeros((n_fragments, 2), dtype=np.int64)
    sources = np.zeros(n_fragments, dtype=np.int64)
    for j in range(n_fragments):
        for _ in range(max_tries):
            size = int(rng.choice(candidate_sizes))
            w = int(rng.choice(np.flatnonzero(fits >= size)))
            f = int(filter_choices[rng.integers(len(filter_choices))])
            if (w, f) not in filtered_cache:
                filtered_cache[(w, f)] = apply_filter(windows[w], f)
            filtered = filtered_cache[(w, f)]
            n_rows, n_cols = filtered.shape
            # Off the window's 1-pixel rim: there the 3x3 filter saw the same
            # neighbours as in the whole image, so the fragment matches itself.
            r0 = int(rng.integers(1, n_rows - size))
            c0 = int(rng.integers(1, n_cols - size))
            patch = filtered[r0 : r0 + size, c0 : c0 + size]
            if patch.std() >= FLAT_WINDOW_STD:
                break
        else:
            raise ValueError(f"could not cut a non-flat fragment in {max_tries} tries")
        half = size // 2
        patches[j, :size, :size] = patch
        out_sizes[j], filters[j], sources[j] = size, f, classes[w]
        offsets[j] = (r0 + half - n_rows // 2, c0 + half - n_cols // 2)
    return FragmentDictionary(
        patches, out_sizes, filters, offsets, sources, mask_radius, n_channels
    )


def metric_probes(
    n_channels: int,
    height_channel: int | None = None,
    depth_channel: int | None = None,
    mask_radius: int = 0,
) -> FragmentDictionary:
    """The probes of the :data:`PROBE_ROWS` x :data:`PROBE_COLS` grid: a height probe on
    ``height_channel`` at every offset, a depth step probe on ``depth_channel`` at every
    offset but the centre (its step is 0 there); either channel None gives none of its
    kind. ``n_channels`` and ``mask_radius`` are those of the fragments they join
    (:meth:`FragmentDictionary.concatenated`)."""
    grid = np.stack(np.meshgrid(PROBE_ROWS, PROBE_COLS, indexing="ij"), -1).reshape(-1, 2)
    offsets, kinds, channels = [], [], []
    for kind, channel in ((HEIGHT_PROBE, height_channel), (DEPTH_STEP_PROBE, depth_channel)):
        if channel is None:
            continue
        if not 0 <= channel < n_channels:
            raise ValueError(f"probe channel {channel} not in 0..{n_channels - 1}")
        at = grid if kind == HEIGHT_PROBE else grid[np.any(grid != 0, axis=1)]
        offsets.append(at)
        kinds.append(np.full(len(at), kind))
        channels.append(np.full(len(at), channel))
    if not offsets:
        raise ValueError("metric probes need a height or a depth channel")
    n = sum(len(o) for o in offsets)
    return FragmentDictionary(
        patches=np.zeros((n, 1, 1), dtype=np.float32),
        sizes=np.ones(n, dtype=np.int64),
        filter_index=np.concatenate(channels) * len(SPATIAL_FILTERS),
        offset=np.concatenate(offsets).astype(np.int64),
        source_class=np.zeros(n, dtype=np.int64),
        mask_radius=mask_radius,
        n_channels=n_channels,
        kind=np.concatenate(kinds),
    )


def outside_values(dictionary: FragmentDictionary, indices) -> np.ndarray:
    """float64 ``(len(indices),)``: what entries ``indices`` read where they cannot reach
    (beyond the image): 0 for a fragment (no match), :data:`HEIGHT_UNKNOWN_M` for a height
    probe and +:data:`DEPTH_STEP_LIMIT_M` for a depth step probe (as where there is no
    return)."""
    by_kind = np.array([0.0, HEIGHT_UNKNOWN_M, DEPTH_STEP_LIMIT_M])
    return by_kind[dictionary.kind[np.asarray(indices, dtype=np.int64)]]


def _depth_step(there: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """float32 depth step probe values: ``there - centre`` (metres) clipped to
    +-:data:`DEPTH_STEP_LIMIT_M`; +limit where ``there`` has no return (0 in a
    hole-filled depth channel: nothing nearer than the limit), 0 where only the centre
    has none (nothing known)."""
    limit = np.float32(DEPTH_STEP_LIMIT_M)
    step = np.clip(there - centre, -limit, limit)
    step = np.where(centre > 0, step, np.float32(0.0))
    return np.where(there > 0, step, limit).astype(np.float32)


def _probe_plane(image: np.ndarray, dictionary: FragmentDictionary, j: int) -> np.ndarray:
    """The channel probe ``j`` reads, float32 ``(H, W)`` (a view of ``image``)."""
    channel = int(dictionary.filter_index[j]) // len(SPATIAL_FILTERS)
    return image[..., channel] if image.ndim == 3 else image


def _probe_votes(plane: np.ndarray, dictionary: FragmentDictionary, j: int):
    """Probe ``j``'s map on its channel ``plane`` (C-contiguous: OpenCV reads a strided
    channel view as a multi-channel image) unplaced, as :func:`_votes` gives a
    fragment's: ``(source, row_shift, col_shift)`` with ``map[r, c] = source[r +
    row_shift, c + col_shift]`` where that index exists, :func:`outside_values`
    elsewhere."""
    dr, dc = (int(v) for v in dictionary.offset[j])
    if dictionary.kind[j] == HEIGHT_PROBE:
        return plane, dr, dc
    overlap = shifted_overlap(plane.shape, plane.shape, dr, dc)
    if overlap is None:
        return np.zeros((0, 0), dtype=np.float32), 0, 0
    target, there = overlap
    return _depth_step(plane[there], plane[target]), -target[0].start, -target[1].start


def _probes_at(image: np.ndarray, dictionary: FragmentDictionary, points, selected):
    """float32 ``(n_points, len(selected))``: probes ``selected`` at ``points`` (inside
    the image), equal to their maps (:func:`_probe_votes`) there."""
    n_rows, n_cols = image.shape[:2]
    out = np.empty((len(points), len(selected)), dtype=np.float32)
    out[:] = outside_values(dictionary, selected)
    for k, j in enumerate(selected):
        plane = _probe_plane(image, dictionary, j)
        there = points + dictionary.offset[j]
        inside = (
            (there[:, 0] >= 0)
            & (there[:, 0] < n_rows)
            & (there[:, 1] >= 0)
            & (there[:, 1] < n_cols)
        )
        values = plane[there[inside, 0], there[inside, 1]]
        if dictionary.kind[j] == DEPTH_STEP_PROBE:
            values = _depth_step(values, plane[points[inside, 0], points[inside, 1]])
        out[inside, k] = values
    return out


def _power(ncc: np.ndarray) -> np.ndarray:
    """``ncc ** EXPONENT``; an odd exponent keeps the sign (anti-correlation stays
    negative). Three multiplications are ~5x faster than ``np.power`` here."""
    if EXPONENT != 3:
        return np.power(ncc, EXPONENT)
    out = ncc * ncc
    out *= ncc
    return out


def vote_thresholds(thresholds, raw: bool = False) -> np.ndarray:
    """Float32 values ``w`` (float64 array of ``thresholds``' shape) such that for every
    float32 ``x``, ``x > w[i]`` exactly when ``vote(x) > thresholds[i]`` compared in
    float64, as a stump compares a float32 map value with its float64 threshold; so a
    map can be compared in float32 (``cv2.threshold`` casts to float32).

    raw=False: ``x`` is a vote (``vote(x) = x``): ``w`` is the largest float32 <= t.
    raw=True: ``x`` is an NCC before clipping to [-1, 1] and the exponent,
    ``vote(x) = clip(x) ** 3`` computed in float32 as :func:`_power` does. That is
    monotone (the exponent is odd), so the votes above ``t`` are the NCCs above one
    float32 value, found by bisection over the float32 values in [-1, 1], all
    thresholds at once (a search near ``cbrt(t)`` would crawl through the millions of
    tiny NCCs whose cube underflows to 0). Thresholds must be finite.
    """
    t = np.asarray(thresholds, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise ValueError("stump thresholds must be finite")
    if not raw:
        w = t.astype(np.float32)
        rounded_up = w.astype(np.float64) > t
        w[rounded_up] = np.nextafter(w[rounded_up], np.float32(-np.inf))
        return w.astype(np.float64)
    if EXPONENT % 2 != 1:
        raise ValueError(f"raw thresholds need an odd exponent, not {EXPONENT}")
    low = np.full(t.shape, _float32_key(np.float32(-1.0)))  # vote(low) <= t
    high = np.full(t.shape, _float32_key(np.float32(1.0)))  # vote(high) > t, t < 1
    while np.any(high - low > 1):
        middle = (low + high) // 2
        above = _power(_float32_of(middle)).astype(np.float64) > t
        high = np.where(above, middle, high)
        low = np.where(above, low, middle)
    w = _float32_of(low).astype(np.float64)
    w[t >= 1.0] = np.inf  # no vote exceeds 1
    w[t < -1.0] = -np.inf  # every vote does
    return w


def _float32_key(values) -> np.ndarray:
    """int64 keys that order float32 values as they compare (-0 and 0 share one)."""
    bits = np.asarray(values, dtype=np.float32).view(np.int32).astype(np.int64)
    return np.where(bits >= 0, bits, -(bits & 0x7FFFFFFF))


def _float32_of(keys) -> np.ndarray:
    """Inverse of :func:`_float32_key`: float32 values of ``keys``."""
    keys = np.asarray(keys, dtype=np.int64)
    bits = np.where(keys >= 0, keys, (-keys) | 0x80000000)
    return bits.astype(np.uint32).view(np.float32)


def shifted_overlap(shape, source_shape, row_shift: int, col_shift: int):
    """``(target, source)`` slice pairs such that ``out[target] = source[source_slices]``
    is ``out[r, c] = source[r + row_shift, c + col_shift]`` wherever that index exists
    (an ``out`` of ``shape``); None when nothing overlaps."""
    rows = (max(0, -row_shift), min(shape[0], source_shape[0] - row_shift))
    cols = (max(0, -col_shift), min(shape[1], source_shape[1] - col_shift))
    if rows[0] >= rows[1] or cols[0] >= cols[1]:
        return None
    target = (slice(*rows), slice(*cols))
    source = (
        slice(rows[0] + row_shift, rows[1] + row_shift),
        slice(cols[0] + col_shift, cols[1] + col_shift),
    )
    return target, source


def _place_shifted(
    source: np.ndarray, row_shift: int, col_shift: int, shape, fill: float = 0.0
) -> np.ndarray:
    """An array of ``shape`` with ``out[r, c] = source[r + row_shift, c + col_shift]``
    where that index exists, ``fill`` elsewhere."""
    out = np.full(shape, fill, dtype=np.float32)
    overlap = shifted_overlap(shape, source.shape, row_shift, col_shift)
    if overlap is not None:
        out[overlap[0]] = source[overlap[1]]
    return out


def _flat_limit(sum2: np.ndarray, n: int, out=None) -> np.ndarray:
    """Windows of ``n`` pixels whose squares sum to ``sum2`` are flat when their squared
    deviations sum to at most this: std below :data:`FLAT_WINDOW_STD`, or OpenCV's
    relative test. (Float error can make a computed sum of squared deviations negative;
    the limit is positive, so such windows count as flat.)"""
    limit = np.multiply(sum2, 10 * _FLT_EPSILON, out=out)
    return np.maximum(limit, n * FLAT_WINDOW_STD**2, out=limit)


class _FilteredImage:
    """One filtered image with what every fragment correlated against it shares: a
    mean-removed float32 copy (better float32 precision in the correlation, NCC does not
    change) and per-size reciprocal window norms from float64 integral images."""

    def __init__(self, filtered: np.ndarray) -> None:
        self.shape = filtered.shape
        self.centred = filtered - np.float32(filtered.mean(dtype=np.float64))
        self._sum, self._sum2 = cv2.integral2(filtered.astype(np.float64), sdepth=cv2.CV_64F)
        self._inverse_norm: dict[int, np.ndarray] = {}

    def inverse_norm(self, size: int) -> np.ndarray:
        """``1 / ||window - mean(window)||`` for every valid window (0 if flat), float32
        ``(H - size + 1, W - size + 1)``, top-left indexed."""
        if size not in self._inverse_norm:
            k = size

            def window(table):
                # Two differences (rows, then columns) instead of the textbook four
                # corners: the time is memory traffic.
                rows = table[k:] - table[:-k]
                return rows[:, k:] - rows[:, :-k]

            n = k * k
            window_sum, window_sum2 = window(self._sum), window(self._sum2)
            deviation2 = np.multiply(window_sum, window_sum, out=window_sum)
            deviation2 /= -n  # rounds as sum2 - sum * sum / n does in features_at
            deviation2 += window_sum2
            flat = deviation2 <= _flat_limit(window_sum2, n, out=window_sum2)
            np.copyto(deviation2, np.inf, where=flat)  # 1 / sqrt(inf) = 0
            inverse = np.sqrt(deviation2, dtype=np.float32)
            self._inverse_norm[size] = np.divide(np.float32(1.0), inverse, out=inverse)
        return self._inverse_norm[size]


def _ncc_valid(image: _FilteredImage, template: np.ndarray | None) -> np.ndarray | None:
    """NCC of a fragment (its :attr:`FragmentDictionary.unit_templates` entry) at every
    position where it fits, float32 ``(H - size + 1, W - size + 1)`` indexed by the
    fragment's top-left pixel; 0 on flat windows; None for a flat fragment or an image
    smaller than the fragment. Not clipped: float error can take it just past +-1.

    Equal to ``cv2.matchTemplate(..., TM_CCOEFF_NORMED)``: the zero-mean, unit-norm
    fragment is correlated (``TM_CCORR``) and divided by the window norms, which are
    shared by all fragments of one size.
    """
    n_rows, n_cols = image.shape
    if template is None or n_rows < template.shape[0] or n_cols < template.shape[0]:
        return None
    size = template.shape[0]
    half = size // 2
    if size <= _DIRECT_CORRELATION_MAX_SIZE:
        # filter2D correlates centred on each pixel; its valid region is matchTemplate's.
        same = cv2.filter2D(image.centred, cv2.CV_32F, template, borderType=cv2.BORDER_CONSTANT)
        valid = same[half : n_rows - half, half : n_cols - half]
    else:
        valid = cv2.matchTemplate(image.centred, template, cv2.TM_CCORR)
    return cv2.multiply(valid, image.inverse_norm(size), dst=valid)


def _votes(image: _FilteredImage, dictionary: FragmentDictionary, j: int, raw: bool = False):
    """Eq. (6) map of fragment ``j`` unplaced: ``(source, row_shift, col_shift)`` with
    ``map[r, c] = source[r + row_shift, c + col_shift]`` where that index exists, 0
    elsewhere (:func:`shifted_overlap`).

    With a delta mask ``source`` is the cubed valid NCC: ``map[r, c] =
    ncc_same[r + dr, c + dc] ** 3``, where ``ncc_same[r', c'] = valid[r' - half, c' - half]``
    is the NCC of the fragment centred at ``(r', c')``, so the 'same'-size map and the
    offset are one shift; ``raw`` leaves the NCC unclipped and uncubed (see
    :func:`vote_thresholds`). With a box mask ``source`` is the placed map, blurred
    (``raw`` is not possible there).
    """
    valid = _ncc_valid(image, dictionary.unit_templates[j])
    if valid is None:
        return np.zeros((0, 0), dtype=np.float32), 0, 0
    half = int(dictionary.sizes[j]) // 2
    dr, dc = (int(v) for v in dictionary.offset[j])
    side = 2 * dictionary.mask_radius + 1
    if side == 1 and raw:
        return valid, dr - half, dc - half
    cubed = _power(np.clip(valid, -1.0, 1.0, out=valid))
    if side == 1:
        return cubed, dr - half, dc - half
    placed = _place_shifted(cubed, dr - half, dc - half, image.shape)
    return cv2.blur(placed, (side, side), borderType=cv2.BORDER_CONSTANT), 0, 0


def fragment_response(image: np.ndarray, dictionary: FragmentDictionary, j: int) -> np.ndarray:
    """Eq. (6) for fragment ``j`` over the whole image: float32 ``(H, W)``.

    ``out[r, c]`` is the cubed NCC of fragment ``j`` centred at ``(r + offset_r,
    c + offset_c)``, i.e. the vote of that match for an object centred at ``(r, c)``;
    for a probe, its value for an object centred there.
    """
    image = _as_image(image)
    _check_channels(image, dictionary)
    if dictionary.kind[j] != FRAGMENT:
        plane = np.ascontiguousarray(_probe_plane(image, dictionary, j))
        fill = outside_values(dictionary, [j])[0]
        return _place_shifted(*_probe_votes(plane, dictionary, j), image.shape[:2], fill)
    filtered = _FilteredImage(apply_filter(image, int(dictionary.filter_index[j])))
    return _place_shifted(*_votes(filtered, dictionary, j), shape=filtered.shape)


def _selection(dictionary: FragmentDictionary, indices) -> np.ndarray:
    if indices is None:
        return np.arange(len(dictionary))
    indices = np.asarray(indices, dtype=np.int64).reshape(-1)
    if len(indices) and (indices.min() < -len(dictionary) or indices.max() >= len(dictionary)):
        raise IndexError(f"fragment indices out of range for {len(dictionary)} fragments")
    return indices % max(len(dictionary), 1)


def iter_shifted_votes(
    image: np.ndarray, dictionary: FragmentDictionary, indices=None, raw: bool = False
):
    """Yield ``(k, source, row_shift, col_shift)`` for the fragments ``indices`` (default
    all), in filter order (not ``k`` order): the Eq. (6) map of fragment ``indices[k]`` is
    ``map[r, c] = source[r + row_shift, c + col_shift]`` where that index exists, 0
    elsewhere (:func:`shifted_overlap`). ``source`` is float32 and may be smaller than the
    image (the valid correlation) or empty (a flat fragment).

    raw : yield a fragment's NCC before clipping and the exponent (compare it with
        :func:`vote_thresholds` ``(t, raw=True)``); only with a delta mask (the box mask
        averages cubed votes). A probe's map is its value either way (probes first).

    The unplaced form lets a voter work on the part of the image a fragment reaches
    without building the padded map; each filtered image is computed once.
    """
    if raw and dictionary.mask_radius:
        raise ValueError("raw NCC maps need a delta vote mask (mask_radius 0)")
    image = _as_image(image)
    _check_channels(image, dictionary)
    selected = _selection(dictionary, indices)
    probe = dictionary.kind[selected] != FRAGMENT
    filters = dictionary.filter_index[selected]
    for f in np.unique(filters[probe]):
        group = np.flatnonzero((filters == f) & probe)
        # One contiguous copy per channel: OpenCV reads a strided channel view wrongly.
        plane = np.ascontiguousarray(_probe_plane(image, dictionary, int(selected[group[0]])))
        for k in group:
            yield (int(k), *_probe_votes(plane, dictionary, int(selected[k])))
    for f in np.unique(filters[~probe]):
        filtered = _FilteredImage(apply_filter(image, int(f)))
        for k in np.flatnonzero((filters == f) & ~probe):
            yield (int(k), *_votes(filtered, dictionary, int(selected[k]), raw))


def iter_feature_maps(image: np.ndarray, dictionary: FragmentDictionary, indices=None):
    """Yield ``(k, map)`` for the fragments ``indices`` (default all), ``map`` the float32
    ``(H, W)`` Eq. (6) map of fragment ``indices[k]``, in filter order (not ``k`` order).

    Lets a caller handle maps one at a time instead of holding all of them (150 maps of
    a 361 x 400 image are 87 MB).
    """
    shape = _as_image(image).shape[:2]
    fill = outside_values(dictionary, _selection(dictionary, indices))
    for k, *votes in iter_shifted_votes(image, dictionary, indices):
        yield k, _place_shifted(*votes, shape=shape, fill=fill[k])


def feature_maps(image: np.ndarray, dictionary: FragmentDictionary, indices=None) -> np.ndarray:
    """Eq. (6) maps of the fragments ``indices`` (default all), float32
    ``(n_selected, H, W)``, row ``k`` for fragment ``indices[k]``.

    Each filtered image is computed once per filter used.
    """
    image = _as_image(image)
    selected = _selection(dictionary, indices)
    out = np.empty((len(selected),) + image.shape[:2], dtype=np.float32)
    for k, response in iter_feature_maps(image, dictionary, selected):
        out[k] = response
    return out


def features_at(
    image: np.ndarray, dictionary: FragmentDictionary, points, indices=None
) -> np.ndarray:
    """Eq. (6) sampled at ``points`` (``(n_points, 2)`` integer (row, col) inside the
    image): float32 ``(n_points, n_selected)``, equal to
    ``feature_maps(image, dictionary, indices)[:, rows, cols].T``.

    Only the patches ``point + offset_j`` are correlated: fragments are grouped by
    (filter, size), the patches gathered from a sliding-window view, and the NCC is one
    batched dot product per group (float64), so 2400 fragments cost a few milliseconds
    per point instead of 2400 full-image correlations. With a vote mask
    (``mask_radius`` m > 0) a point's feature is the mean of the delta-mask features at
    the ``(2 m + 1)^2`` pixels around it (0 beyond the image). Probes are read directly.
    """
    image = _as_image(image)
    _check_channels(image, dictionary)
    points = np.asarray(points, dtype=np.int64).reshape(-1, 2)
    n_rows, n_cols = image.shape[:2]
    if len(points) and (
        points.min() < 0 or points[:, 0].max() >= n_rows or points[:, 1].max() >= n_cols
    ):
        raise ValueError(f"points must lie inside the {n_rows} x {n_cols} image")
    selected = _selection(dictionary, indices)
    probe = dictionary.kind[selected] != FRAGMENT
    out = np.empty((len(points), len(selected)), dtype=np.float32)
    out[:, probe] = _probes_at(image, dictionary, points, selected[probe])
    out[:, ~probe] = _fragment_features_at(image, dictionary, points, selected[~probe])
    return out


def _fragment_features_at(
    image: np.ndarray, dictionary: FragmentDictionary, points: np.ndarray, selected: np.ndarray
) -> np.ndarray:
    """:func:`features_at` of the fragments ``selected``."""
    n_rows, n_cols = image.shape[:2]
    radius = dictionary.mask_radius
    if radius == 0:
        return _delta_features_at(image, dictionary, points, selected)
    # One pass per shift: a batch of all shifts at once gathers patches out of cache.
    out = np.zeros((len(points), len(selected)), dtype=np.float32)
    for dr in range(-radius, radius + 1):
        for dc in range(-radius, radius + 1):
            moved = points + (dr, dc)
            inside = (
                (moved[:, 0] >= 0)
                & (moved[:, 0] < n_rows)
                & (moved[:, 1] >= 0)
                & (moved[:, 1] < n_cols)
            )
            out[inside] += _delta_features_at(image, dictionary, moved[inside], selected)
    return out / np.float32((2 * radius + 1) ** 2)


def _delta_features_at(
    image: np.ndarray, dictionary: FragmentDictionary, points: np.ndarray, selected: np.ndarray
) -> np.ndarray:
    """:func:`features_at` with a delta mask, for points inside the image."""
    n_rows, n_cols = image.shape[:2]
    out = np.zeros((len(points), len(selected)), dtype=np.float32)
    if len(points) == 0 or len(selected) == 0:
        return out
    sel_filter = dictionary.filter_index[selected]
    sel_size = dictionary.sizes[selected]
    for f in np.unique(sel_filter):
        filtered = apply_filter(image, int(f))
        filtered64 = filtered.astype(np.float64)
        for size in np.unique(sel_size[sel_filter == f]):
            size = int(size)
            if n_rows < size or n_cols < size:
                continue
            group = np.flatnonzero((sel_filter == f) & (sel_size == size))
            frag_ids = selected[group]
            templates = dictionary.patches[frag_ids, :size, :size].reshape(len(group), -1)
            templates = templates.astype(np.float64)
            templates -= templates.mean(axis=1, keepdims=True)
            norms = np.linalg.norm(templates, axis=1)
            informative = templates.std(axis=1) >= FLAT_WINDOW_STD
            templates[informative] /= norms[informative, None]
            # Top-left corner of the patch each (point, fragment) pair looks at.
            half = size // 2
            top = points[:, None, :] + dictionary.offset[frag_ids][None, :, :] - half
            inside = (
                (top[..., 0] >= 0)
                & (top[..., 0] <= n_rows - size)
                & (top[..., 1] >= 0)
                & (top[..., 1] <= n_cols - size)
                & informative[None, :]
            )
            p_idx, g_idx = np.nonzero(inside)
            if len(p_idx) == 0:
                continue
            windows = sliding_window_view(filtered64, (size, size))
            patches = windows[top[p_idx, g_idx, 0], top[p_idx, g_idx, 1]].reshape(len(p_idx), -1)
            n = size * size
            patch_sum = patches.sum(axis=1)
            patch_sum2 = np.einsum("ij,ij->i", patches, patches)
            deviation2 = patch_sum2 - patch_sum * patch_sum / n
            numerator = np.einsum("ij,ij->i", patches, templates[g_idx])
            flat = deviation2 <= _flat_limit(patch_sum2, n)
            ncc = np.where(flat, 0.0, numerator / np.sqrt(np.where(flat, 1.0, deviation2)))
            ncc = np.clip(ncc, -1.0, 1.0)
            out[p_idx, group[g_idx]] = _power(ncc)
    return out


def scaled_for_object(image: np.ndarray, box) -> tuple[np.ndarray, PixelTransform]:
    """The whole image scaled by ``scale_to_fit``'s factor for this object:
    ``min(28 / h, 56 / w)`` with ``h``, ``w`` the box's height and width."""
    x0, y0, x1, y1 = (float(v) for v in box)
    factor = min(OBJECT_WINDOW[0] / (y1 - y0), OBJECT_WINDOW[1] / (x1 - x0))
    n_rows, n_cols = image.shape[:2]
    height = max(1, round(n_rows * factor))
    width = max(1, round(n_cols * factor))
    return crop_and_scale(image, None, height, width)


def object_window(image: np.ndarray, box) -> np.ndarray:
    """The object's normalised window, cut from :func:`scaled_for_object`'s image so
    that its centre pixel ``(h // 2, w // 2)`` *is* :func:`centre_pixel` of the scaled
    box: a fragment's offset then points exactly at the pixel where
    :func:`training_examples` puts the positive (a window resized on its own is off by
    up to a pixel from it, which halves the fragment's self-match there). ``h x w`` is
    the scaled box's size rounded, at most :data:`OBJECT_WINDOW`; pixels beyond the
    image border repeat the edge."""
    scaled, transform = scaled_for_object(image, box)
    target = transform.to_target(np.asarray(box, dtype=np.float64))
    height = int(min(OBJECT_WINDOW[0], max(1, round(target[3] - target[1]))))
    width = int(min(OBJECT_WINDOW[1], max(1, round(target[2] - target[0]))))
    row, col = centre_pixel(target)
    r0, c0 = row - height // 2, col - width // 2
    pad = max(0, -r0, -c0, r0 + height - scaled.shape[0], c0 + width - scaled.shape[1])
    if pad:
        spread = ((pad, pad), (pad, pad)) + ((0, 0),) * (scaled.ndim - 2)
        scaled = np.pad(scaled, spread, mode="edge")
        r0, c0 = r0 + pad, c0 + pad
    return np.ascontiguousarray(scaled[r0 : r0 + height, c0 : c0 + width])


def _in_boxes(points: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """bool ``(n_points, n_boxes)``: the centre of (row, col) pixel ``i`` lies in box
    ``j``."""
    rows = points[:, 0:1] + 0.5
    cols = points[:, 1:2] + 0.5
    return (
        (cols >= boxes[None, :, 0])
        & (cols < boxes[None, :, 2])
        & (rows >= boxes[None, :, 1])
        & (rows < boxes[None, :, 3])
    )


def _part_points(shape, boxes: np.ndarray, k: int, n: int, rng: np.random.Generator):
    """Up to ``n`` pixels on objects where no object of box ``k``'s scale is centred
    (see :func:`training_examples`' ``part_negatives``)."""
    n_rows, n_cols = shape
    sizes = np.stack([boxes[:, 3] - boxes[:, 1], boxes[:, 2] - boxes[:, 0]], axis=1)
    ratio = np.max(sizes / np.maximum(sizes[k], 1e-9), axis=1)
    other_scale = (ratio > 1.5) | (np.max(sizes[k] / np.maximum(sizes, 1e-9), axis=1) > 1.5)
    draw = np.stack([rng.integers(0, n_rows, 40 * n), rng.integers(0, n_cols, 40 * n)], axis=1)
    rows, cols = draw[:, 0:1] + 0.5, draw[:, 1:2] + 0.5
    inside = _in_boxes(draw, boxes)
    cy, cx = (boxes[k, 1] + boxes[k, 3]) / 2, (boxes[k, 0] + boxes[k, 2]) / 2
    off_centre = (np.abs(rows[:, 0] - cy) > sizes[k, 0] / 4) | (
        np.abs(cols[:, 0] - cx) > sizes[k, 1] / 4
    )
    # No pixel near the centre of an object of a similar scale (its would-be positive).
    similar = ~other_scale
    near_similar = (
        (np.abs(rows - (boxes[None, :, 1] + boxes[None, :, 3]) / 2) <= sizes[None, :, 0] / 4)
        & (np.abs(cols - (boxes[None, :, 0] + boxes[None, :, 2]) / 2) <= sizes[None, :, 1] / 4)
        & similar[None, :]
    ).any(axis=1)
    on_part = (inside[:, k] & off_centre) | (inside & other_scale[None, :]).any(axis=1)
    chosen = np.unique(draw[on_part & ~near_similar], axis=0)
    return chosen[rng.permutation(len(chosen))[:n]]


def _negative_points(
    shape,
    boxes: np.ndarray,
    target_box: np.ndarray,
    n_negatives: int,
    rng: np.random.Generator,
    max_rounds: int = 20,
) -> np.ndarray:
    """``n_negatives`` background pixels (fewer if the background is too small): half
    uniform over the image, half "hard" ones within one object size of ``target_box``
    (its box grown by its own width and height on each side), none inside any box."""
    n_rows, n_cols = shape
    x0, y0, x1, y1 = target_box
    w, h = x1 - x0, y1 - y0
    near = (
        int(max(0, np.floor(y0 - h))),
        int(min(n_rows, np.ceil(y1 + h))),
        int(max(0, np.floor(x0 - w))),
        int(min(n_cols, np.ceil(x1 + w))),
    )
    chosen = np.zeros((0, 2), dtype=np.int64)
    # Near ones first; whatever the near region cannot supply is drawn uniformly.
    for region, count in ((near, n_negatives // 2), ((0, n_rows, 0, n_cols), n_negatives)):
        r0, r1, c0, c1 = region
        want = min(count, n_negatives - len(chosen))
        got = np.zeros((0, 2), dtype=np.int64)
        for _ in range(max_rounds):
            if len(got) >= want or want == 0:
                break
            draw = np.stack(
                [rng.integers(r0, r1, 4 * want), rng.integers(c0, c1, 4 * want)], axis=1
            )
            draw = draw[~_in_boxes(draw, boxes).any(axis=1)]
            # Drop pixels already chosen so no example appears twice.
            draw = draw[~(draw[:, None, :] == chosen[None, :, :]).all(-1).any(1)]
            got = np.unique(np.concatenate([got, draw]), axis=0)
        chosen = np.concatenate([chosen, got[rng.permutation(len(got))[:want]]])
    return chosen


def training_examples(
    images,
    boxes_per_image,
    labels_per_image,
    dictionary: FragmentDictionary,
    n_negatives: int = 30,
    rng: np.random.Generator | None = None,
    indices=None,
    jitter: int = 0,
    part_negatives: int = 0,
    progress: Progress | None = None,
    difficult_per_image=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Training rows of Eq. (6) features, one positive and ``n_negatives`` negatives per
    object (paper 000: 70 objects -> 70 positives and 2100 negatives per class).

    images : sequence of float arrays (BA images, holes filled; ``(H, W, C)`` for a
        multi-channel dictionary)
    boxes_per_image : sequence of ``(n_objects, 4)`` ``[x0, y0, x1, y1]`` pixel-edge boxes
    labels_per_image : sequence of ``(n_objects,)`` class indices, >= 1 (0 = background)

    For each object the *whole* image is scaled by ``scale_to_fit``'s factor
    ``min(28 / h, 56 / w)`` so that this object fits 28 x 56 (the scale fragments were
    cut at); the positive is the object's centre pixel in that scaled image. Negatives
    are pixels of the same scaled image whose centre lies in no object box: half drawn
    uniformly, half "hard" ones near the object (within one object width/height of its
    box), where the background looks most like the object's context.

    ``jitter`` > 0 adds positives at every pixel within ``jitter`` (Chebyshev distance)
    of the centre, ``(2 jitter + 1)^2`` per object, so that the voting peak tolerates
    the centre being off by a pixel or two at detection time.

    ``part_negatives`` > 0 adds that many negatives *on* objects where no object of
    this scale is centred: pixels of the object's own box more than a quarter of its
    size from its centre, and pixels of any object whose own scale factor differs from
    this one by more than 1.5x (a sofa's cushion in the image scaled for a monitor).
    Background-only negatives never show the voting stage the parts of objects, which
    is where it fires most.

    ``difficult_per_image`` (optional bool ``(n_objects,)`` per image) flags objects that
    give no examples of their own; their boxes still count as objects, so no negative is
    drawn on them except as another scale's part.

    ``progress`` (:data:`models.progress.Progress`) hears of each image.

    Returns ``X`` float32 ``(n_examples, n_selected)`` and ``y`` int64 ``(n_examples,)``.
    """
    rng = np.random.default_rng() if rng is None else rng
    n_selected = len(dictionary) if indices is None else len(np.asarray(indices).reshape(-1))
    rows_x: list[np.ndarray] = []
    rows_y: list[np.ndarray] = []
    if difficult_per_image is None:
        difficult_per_image = [None] * len(images)
    examples = zip(images, boxes_per_image, labels_per_image, difficult_per_image, strict=True)
    for image, boxes, labels, difficult in tracked(examples, progress, "training examples"):
        image = _as_image(image)
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        labels = np.asarray(labels, dtype=np.int64).reshape(-1)
        if len(boxes) != len(labels):
            raise ValueError(f"{len(boxes)} boxes but {len(labels)} labels")
        if len(labels) and labels.min() < 1:
            raise ValueError("object labels must be >= 1 (0 is the background)")
        if difficult is None:
            difficult = np.zeros(len(labels), dtype=bool)
        difficult = np.asarray(difficult, dtype=bool).reshape(-1)
        if len(difficult) != len(labels):
            raise ValueError(f"{len(labels)} objects but {len(difficult)} difficult flags")
        for k, label in enumerate(labels):
            if difficult[k]:
                continue
            scaled, transform = scaled_for_object(image, boxes[k])
            scaled_boxes = transform.to_target(boxes)
            target = scaled_boxes[k]
            shape = scaled.shape[:2]
            centre = np.clip(centre_pixel(target), 0, np.array(shape) - 1)
            negatives = _negative_points(shape, scaled_boxes, target, n_negatives, rng)
            if part_negatives:
                parts = _part_points(shape, scaled_boxes, k, part_negatives, rng)
                negatives = np.concatenate([negatives, parts])
            steps = np.arange(-jitter, jitter + 1)
            shifts = np.stack(np.meshgrid(steps, steps, indexing="ij"), axis=-1).reshape(-1, 2)
            positives = np.unique(np.clip(centre[None, :] + shifts, 0, np.array(shape) - 1), axis=0)
            points = np.concatenate([positives, negatives])
            rows_x.append(features_at(scaled, dictionary, points, indices))
            y = np.zeros(len(points), dtype=np.int64)
            y[: len(positives)] = label
            rows_y.append(y)
    if not rows_x:
        return np.zeros((0, n_selected), dtype=np.float32), np.zeros(0, dtype=np.int64)
    return np.concatenate(rows_x), np.concatenate(rows_y)
