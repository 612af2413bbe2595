"""Range image -> uniform grid of cells: down-scaling, distance statistics, histograms.

Pure numpy over whole batches (``N x H x W``); no loop over cells or pixels. The grid
splits ``H x W`` into ``rows x cols`` cells of ``H/rows x W/cols`` pixels each.
"""

from __future__ import annotations

import numpy as np


def block_view(a: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """``N x H x W (x ...)`` -> ``N x rows x h x cols x w (x ...)`` without copying."""
    n, h, w = a.shape[:3]
    return a.reshape((n, rows, h // rows, cols, w // cols) + a.shape[3:])


def downscale(ranges: np.ndarray, valid: np.ndarray, elevation: np.ndarray, azimuth: np.ndarray,
              factor: int, max_range: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Average ``factor x factor`` pixel blocks to reduce the range noise.

    A block's range is the mean of its *returning* pixels, so a ray with no return does
    not drag a near surface towards ``max_range``; a block with no returning pixel reads
    ``max_range`` and is invalid. Angles are block means (the block's centre ray, since
    the scanner's angles are evenly spaced). Returns ``ranges, valid, elevation, azimuth``.
    """
    if factor == 1:
        return ranges, valid, elevation, azimuth
    n, h, w = ranges.shape
    rows, cols = h // factor, w // factor
    hits = block_view(valid, rows, cols).sum(axis=(2, 4))
    total = block_view(np.where(valid, ranges, 0.0), rows, cols).sum(axis=(2, 4))
    out_valid = hits > 0
    out = np.where(out_valid, total / np.maximum(hits, 1), max_range)
    el = elevation.reshape(n, rows, factor).mean(axis=2)
    az = azimuth.reshape(n, cols, factor).mean(axis=2)
    return out, out_valid, el, az


def cell_distances(ranges: np.ndarray, rows: int, cols: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest, furthest and mean range of every cell, each ``N x rows x cols``.

    ``ranges`` must already read ``max_range`` where there is no return, so a cell that
    sees nothing reads ``max_range`` in all three, and a partly empty one has its
    furthest distance at ``max_range``.
    """
    blocks = block_view(ranges, rows, cols)
    # min/max over one contiguous axis of a cell-major copy are 5x faster than over two
    # strided axes, and exact; the mean keeps numpy's own summation order.
    n = ranges.shape[0]
    cells = np.ascontiguousarray(blocks.transpose(0, 1, 3, 2, 4)).reshape(n, rows, cols, -1)
    return cells.min(axis=3), cells.max(axis=3), blocks.mean(axis=(2, 4))


def cell_index(height: int, width: int, rows: int, cols: int) -> np.ndarray:
    """``H x W`` map from pixel to its cell's flat index ``row * cols + col``."""
    r = np.arange(height) // (height // rows)
    c = np.arange(width) // (width // cols)
    return r[:, None] * cols + c[None, :]


def cell_histograms(bins_of_pixel: np.ndarray, counted: np.ndarray, cells: np.ndarray,
                    n_cells: int, n_bins: int) -> np.ndarray:
    """Per-cell bin counts, ``N x n_cells x n_bins``, of the pixels where ``counted``.

    One ``bincount`` over ``(observation, cell, bin)`` flat indices for the whole batch.
    """
    n = bins_of_pixel.shape[0]
    flat = (np.arange(n)[:, None, None] * n_cells + cells[None]) * n_bins + bins_of_pixel
    counts = np.bincount(flat[counted], minlength=n * n_cells * n_bins)
    return counts.reshape(n, n_cells, n_bins)


def cell_counts(counted: np.ndarray, cells: np.ndarray, n_cells: int) -> np.ndarray:
    """How many pixels of each cell are ``counted``, ``N x n_cells``."""
    n = counted.shape[0]
    flat = np.arange(n)[:, None, None] * n_cells + cells[None]
    return np.bincount(flat[counted], minlength=n * n_cells).reshape(n, n_cells)
