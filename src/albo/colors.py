"""Per-vertex colors for PLY export, without a plotting library.

Scalars use a perceptually ordered ramp from dark blue through teal and green to
yellow (interpolated between a few anchor colors); labels get well-separated hues
from the golden-angle sequence, with −1 (no label) in gray; positions map the bounding
box to RGB (a visual check of a correspondence).
"""

from __future__ import annotations

import colorsys

import numpy as np

__all__ = [
    "NO_LABEL_GRAY",
    "label_colors",
    "position_colors",
    "scalar_colors",
]

_RAMP = np.array(
    [
        [48, 18, 59],
        [65, 69, 171],
        [57, 118, 224],
        [27, 170, 211],
        [34, 206, 150],
        [122, 230, 86],
        [202, 226, 56],
        [249, 186, 56],
        [241, 111, 33],
        [180, 40, 10],
    ],
    dtype=np.float64,
)
NO_LABEL_GRAY = (170, 170, 170, 255)


def scalar_colors(
    values: np.ndarray, vmin: float | None = None, vmax: float | None = None
) -> np.ndarray:
    """Map scalars to RGBA colors.

    Parameters
    ----------
    values : ndarray, shape (n,)
        Values per vertex; non-finite values get gray.
    vmin, vmax : float, optional
        Range mapped to the ends of the ramp (default: the 1st and 99th percentiles of
        the finite values, so a few outliers do not wash out the map).

    Returns
    -------
    ndarray of uint8, shape (n, 4)

    """
    values = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(values)
    out = np.tile(np.array(NO_LABEL_GRAY, dtype=np.uint8), (len(values), 1))
    if not finite.any():
        return out
    lo = np.percentile(values[finite], 1) if vmin is None else vmin
    hi = np.percentile(values[finite], 99) if vmax is None else vmax
    span = hi - lo if hi > lo else 1.0
    t = np.clip((values[finite] - lo) / span, 0.0, 1.0) * (len(_RAMP) - 1)
    rgb = np.column_stack([np.interp(t, np.arange(len(_RAMP)), _RAMP[:, c]) for c in range(3)])
    out[finite, :3] = np.round(rgb).astype(np.uint8)
    return out


def label_colors(labels: np.ndarray) -> np.ndarray:
    """Distinct RGBA colors per integer label; −1 (or any negative) is gray.

    Parameters
    ----------
    labels : ndarray of int, shape (n,)
        Region or cluster label per vertex.

    Returns
    -------
    ndarray of uint8, shape (n, 4)

    """
    labels = np.asarray(labels, dtype=np.int64)
    out = np.tile(np.array(NO_LABEL_GRAY, dtype=np.uint8), (len(labels), 1))
    valid = labels >= 0
    if valid.any():
        top = int(labels[valid].max()) + 1
        hues = (np.arange(top) * 0.618033988749895) % 1.0
        sat = 0.55 + 0.35 * (np.arange(top) % 3) / 2
        palette = np.array(
            [colorsys.hsv_to_rgb(h, s, 0.92) for h, s in zip(hues, sat, strict=True)]
        )
        out[valid, :3] = np.round(255 * palette[labels[valid]]).astype(np.uint8)
    return out


def position_colors(vertices: np.ndarray) -> np.ndarray:
    """RGBA uint8 per vertex from its place in the bounding box (x: red, y: green, z: blue).

    Parameters
    ----------
    vertices : numpy.ndarray, shape (n, 3)

    Returns
    -------
    numpy.ndarray, shape (n, 4), uint8
        Opaque colors; a flat extent maps to 0.
    """
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    unit = (vertices - low) / np.where(high > low, high - low, 1.0)
    colors = np.full((len(vertices), 4), 255, dtype=np.uint8)
    colors[:, :3] = np.round(255 * unit).astype(np.uint8)
    return colors
