"""Uniform local binary patterns (P = 8, R = 1) of many equally sized windows at once,
and their per-cell histograms: the LBP half of paper 000's HOG-LBP feature (Section IV).

Codes are those of ``skimage.feature.local_binary_pattern(window, P=8, R=1,
method="uniform")``, bit for bit, for each window taken as a whole image:

* the window is taken in float64 (scikit-image converts every input to float64);
* neighbour ``i = 0 .. 7`` sits at row offset ``round(-sin(2 pi i / 8), 5)`` and column
  offset ``round(cos(2 pi i / 8), 5)``: right, up-right, up, up-left, left, down-left,
  down, down-right. The four axis neighbours are plain pixels; the four diagonal ones
  (offsets +-0.70711) are bilinear interpolations computed with scikit-image's exact
  operation order, ``(1 - dr) * ((1 - dc) * tl + dc * tr) + dr * ((1 - dc) * bl + dc *
  br)`` with ``dr = (r + offset) - floor(r + offset)`` per row (and ``dc`` per column),
  so ties on flat regions fall the same way;
* pixels outside the window read as 0 (scikit-image's constant mode, ``cval = 0``), so a
  border pixel of a positive image has 0 bits towards the outside;
* bit ``i`` is ``neighbour_i >= centre``; the code is the number of 1 bits when the bit
  string ``0 .. 7`` has at most two 0/1 changes (read linearly, as scikit-image; for a
  circular string of 8 bits that is the same as at most two circular changes), else 9.
  Codes are 0 .. 9.

Inputs are expected finite (bearing-angle images are in [0, pi]).

Histograms: the codes of each whole ``cell`` x ``cell`` cell (default 8 x 8, the HOG
cell, so the two halves of the feature describe the same cells; pixels beyond the last
whole cell are ignored, as for HOG), counted per code and divided by the cell's pixel
count (each sums to 1, as ``np.histogram(codes, bins=10, range=(0, 10),
density=True)``), concatenated in (cell row, cell col, code) order.

Speed: chunks of ~16k pixels keep the float64 intermediates in the L2 cache and every
operation runs on long contiguous 1-D slices of one framed buffer into preallocated
arrays (see ``_Plan``); the two horizontal interpolations (columns +-0.70711) are shared
by the two diagonal neighbours that use them; the eight bits are packed into one byte
(Horner, in the order they are computed) and mapped to the code by a 256-entry
``cv2.LUT``; cell histograms are one ``bincount`` per chunk.
"""

from __future__ import annotations

import cv2
import numpy as np

from models.reclassify.hog import window_batch

#: Number of codes of uniform LBP with P = 8: 0 .. 8 ones (uniform) and 9 (not uniform).
N_CODES = 10
_P = 8
_CHUNK_PIXELS = 1 << 14


def _offsets() -> tuple[np.ndarray, np.ndarray]:
    """scikit-image's neighbour offsets for P = 8, R = 1 (float64, rounded to 5 places)."""
    angles = 2 * np.pi * np.arange(_P, dtype=np.float64) / _P
    return np.round(-1.0 * np.sin(angles), 5), np.round(1.0 * np.cos(angles), 5)


#: Order in which the neighbours' bits are computed (axis neighbours first, then the
#: diagonals two by two); the first computed ends up as the highest bit of the pattern.
_BIT_ORDER = (0, 2, 4, 6, 1, 7, 3, 5)


def _code_table() -> np.ndarray:
    """Uniform code (uint8) of each 8-bit pattern, whose bit ``7 - j`` is the bit of
    neighbour ``_BIT_ORDER[j]``."""
    patterns = np.arange(256)
    bits = np.zeros((256, _P), np.int64)  # bits[:, i]: neighbour i
    for j, i in enumerate(_BIT_ORDER):
        bits[:, i] = (patterns >> (_P - 1 - j)) & 1
    changes = (bits[:, :-1] != bits[:, 1:]).sum(1)
    return np.where(changes <= 2, bits.sum(1), _P + 1).astype(np.uint8)


_ROW_OFFSETS, _COL_OFFSETS = _offsets()
_CODES = _code_table()


class _Plan:
    """Buffers and per-position weights for computing the codes of ``chunk`` windows of
    ``height`` x ``width`` at a time on one flat float64 buffer.

    Each window is stored with a one-pixel frame of zeros (scikit-image's ``cval = 0``)
    as ``(height + 2) * (width + 2)`` consecutive values, the windows one after another,
    after a margin of zeros. A neighbour at (dr, dc) of every position is then one
    contiguous slice of the buffer, shifted by ``dr * (width + 2) + dc``: all the
    arithmetic runs on long 1-D arrays (few numpy loop calls) into preallocated outputs
    (no page faults from fresh allocations). Positions on the frame get meaningless
    values that are never read for a window pixel."""

    def __init__(self, chunk: int, height: int, width: int):
        self.height, self.width, self.chunk = height, width, chunk
        self.stride = stride = width + 2  # one padded row
        self.window = window = (height + 2) * stride
        self.size = size = chunk * window
        self.margin = margin = stride + 2
        self.buffer = np.zeros(size + 2 * margin)
        row = np.arange(height + 2) - 1  # window row of each padded row (-1, height: frame)
        col = np.arange(stride) - 1

        def fractions(index: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
            # scikit-image: d = (x + offset) - floor(x + offset), weights 1 - d and d
            position = index.astype(np.float64) + offset
            fraction = position - np.floor(position)
            return 1 - fraction, fraction

        # Column weights, periodic with the padded row: tiled over the extended range
        # that the horizontal interpolations cover (one padded row either side).
        extended = size + 2 * stride
        self.col_weights = {}
        for offset in (_COL_OFFSETS[1], _COL_OFFSETS[3]):
            keep, take = fractions(col, offset)
            self.col_weights[offset] = (
                np.resize(keep, extended),
                np.resize(take, extended),
            )
        # Row weights, constant along a padded row, periodic with the padded window.
        self.row_weights = {}
        for offset in (_ROW_OFFSETS[1], _ROW_OFFSETS[7]):
            keep, take = fractions(row, offset)
            self.row_weights[offset] = (
                np.resize(np.repeat(keep, stride), size),
                np.resize(np.repeat(take, stride), size),
            )
        self.horizontal = np.empty(extended)
        self.product = np.empty(extended)
        self.value = np.empty(size)
        self.bit = np.empty(size, bool)
        self.pattern = np.empty(size, np.uint8)

    def load(self, windows: np.ndarray) -> int:
        """Copy ``windows`` (k <= chunk, H, W) into the framed buffer; returns the number
        of buffer positions in use."""
        k = len(windows)
        used = k * self.window
        data = self.buffer[self.margin : self.margin + used]
        data.reshape(k, self.height + 2, self.stride)[:, 1:-1, 1:-1] = windows
        return used

    def at(self, shift: int, length: int) -> np.ndarray:
        """Buffer values at every position shifted by ``shift``."""
        start = self.margin + shift
        return self.buffer[start : start + length]

    def codes(self, used: int) -> np.ndarray:
        """Uniform codes (uint8, one per buffer position in use) of the loaded windows."""
        stride = self.stride
        centre = self.at(0, used)
        pattern = self.pattern[:used]
        bit = self.bit[:used]
        pattern[:] = 0
        bits = bit.view(np.uint8)

        order = iter(_BIT_ORDER)

        def add_bit(i: int, neighbour: np.ndarray) -> None:
            # Horner: pattern = 2 * pattern + bit (uint8 adds are SIMD, shifts are not).
            assert next(order) == i
            np.greater_equal(neighbour, centre, out=bit)
            np.add(pattern, pattern, out=pattern)
            np.add(pattern, bits, out=pattern)

        # Axis neighbours (offsets exactly 0 and +-1): the pixel itself (scikit-image's
        # interpolation with d = 0 gives (1 - 0) * p + 0 * q = p).
        add_bit(0, self.at(1, used))  # right
        add_bit(2, self.at(-stride, used))  # up
        add_bit(4, self.at(-1, used))  # left
        add_bit(6, self.at(stride, used))  # down

        # Diagonal neighbours, in scikit-image's operation order:
        # (1 - dr) * ((1 - dc) * tl + dc * tr) + dr * ((1 - dc) * bl + dc * br).
        # Column offset +0.70711 interpolates columns c and c + 1, -0.70711 columns
        # c - 1 and c; one horizontal interpolation per sign, over every padded row and
        # one row either side, serves the neighbour above (rows r - 1, r) and the one
        # below (rows r, r + 1).
        extended = used + 2 * stride
        horizontal = self.horizontal[:extended]
        product = self.product[:extended]
        value = self.value[:used]
        for col_offset, left, diagonals in (
            (_COL_OFFSETS[1], 0, ((1, _ROW_OFFSETS[1]), (7, _ROW_OFFSETS[7]))),
            (_COL_OFFSETS[3], -1, ((3, _ROW_OFFSETS[3]), (5, _ROW_OFFSETS[5]))),
        ):
            keep, take = self.col_weights[col_offset]
            np.multiply(self.at(left - stride, extended), keep[:extended], out=horizontal)
            np.multiply(self.at(left + 1 - stride, extended), take[:extended], out=product)
            horizontal += product
            for i, row_offset in diagonals:
                keep_r, take_r = self.row_weights[row_offset]
                # horizontal[q] is position q - stride: rows r - 1, r, r + 1 of position
                # p are horizontal[p], [p + stride], [p + 2 * stride].
                top = 0 if row_offset < 0 else stride
                np.multiply(horizontal[top : top + used], keep_r[:used], out=value)
                np.multiply(
                    horizontal[top + stride : top + stride + used],
                    take_r[:used],
                    out=product[:used],
                )
                value += product[:used]
                add_bit(i, value)
        return cv2.LUT(pattern.reshape(-1, stride), _CODES).reshape(-1)


def _plan(n: int, height: int, width: int) -> _Plan:
    chunk = max(1, min(n, _CHUNK_PIXELS // max(1, height * width)))
    return _Plan(chunk, height, width)


def uniform_lbp(windows) -> np.ndarray:
    """Uniform LBP codes (P = 8, R = 1) of ``windows`` ((n, H, W) or one (H, W), any
    real dtype): uint8 of the same shape, values 0 .. 9, equal to scikit-image's
    ``local_binary_pattern(window, 8, 1, "uniform")`` of each window (see module doc)."""
    windows, single = window_batch(windows)
    n, height, width = windows.shape
    out = np.empty((n, height, width), np.uint8)
    if n and height and width:
        plan = _plan(n, height, width)
        for start in range(0, n, plan.chunk):
            part = windows[start : start + plan.chunk]
            codes = plan.codes(plan.load(part))
            out[start : start + len(part)] = codes.reshape(-1, height + 2, width + 2)[:, 1:-1, 1:-1]
    return out[0] if single else out


def lbp_size(shape, cell: int = 8) -> int:
    """Length of the LBP histogram feature of one ``shape`` = (H, W) window."""
    return (shape[0] // cell) * (shape[1] // cell) * N_CODES


def lbp_histograms(windows, cell: int = 8) -> np.ndarray:
    """Per-cell uniform-LBP histograms of ``windows`` ((n, H, W) or one (H, W)): float64
    ``(n, lbp_size((H, W), cell))`` (or ``(lbp_size,)``), in (cell row, cell col, code)
    order, each cell's 10 values summing to 1 (counts / ``cell**2``). Codes are taken
    on the whole window (``uniform_lbp``); only whole cells are counted."""
    windows, single = window_batch(windows)
    n, height, width = windows.shape
    n_cells_row, n_cells_col = height // cell, width // cell
    if n_cells_row == 0 or n_cells_col == 0:
        raise ValueError(f"a {height} x {width} window holds no whole {cell} x {cell} cell")
    per_window = n_cells_row * n_cells_col * N_CODES
    counts = np.zeros((n, per_window), np.int64)
    if n:
        plan = _plan(n, height, width)
        # bincount index of each framed buffer position: (window in chunk, cell) * 10,
        # to which the code is added; frame pixels and pixels outside whole cells go to
        # a dropped tail of 10 bins.
        cell_index = np.full((height + 2, width + 2), -1)
        rows, cols = n_cells_row * cell, n_cells_col * cell
        cell_index[1 : rows + 1, 1 : cols + 1] = (
            np.arange(rows)[:, None] // cell
        ) * n_cells_col + np.arange(cols) // cell
        dropped = plan.chunk * per_window
        base = np.where(
            cell_index >= 0,
            np.arange(plan.chunk)[:, None, None] * per_window + cell_index * N_CODES,
            dropped,
        ).reshape(-1)
        index = np.empty(plan.size, np.int64)
        for start in range(0, n, plan.chunk):
            part = windows[start : start + plan.chunk]
            k = len(part)
            used = plan.load(part)
            np.add(plan.codes(used), base[:used], out=index[:used])
            found = np.bincount(index[:used], minlength=dropped + N_CODES)
            counts[start : start + k] = found[: k * per_window].reshape(k, per_window)
    out = counts / float(cell * cell)
    return out[0] if single else out
