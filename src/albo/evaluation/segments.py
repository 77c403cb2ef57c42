"""Agreement of two segmentations through a truth (the paper's Fig. 1 measure).

The truth follows the SHREC'10 direction, B → A: ``truth_b[i]`` is the vertex of shape A
of B's vertex i (−1 = none).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["match_labels", "segment_agreement"]


def match_labels(
    labels_a: np.ndarray, labels_b: np.ndarray, truth_b: np.ndarray, areas_b: np.ndarray
) -> np.ndarray:
    """Relabel a segmentation of shape B so that its labels agree with shape A's.

    Labels are paired by maximum total overlap area (Hungarian assignment on the
    area-weighted contingency table through the correspondence); unpaired B labels get
    fresh numbers after A's.

    Parameters
    ----------
    labels_a : ndarray of int, shape (n_a,)
    labels_b : ndarray of int, shape (n_b,)
    truth_b : ndarray of int, shape (n_b,)
        Vertex of A for each vertex of B (−1 = none).
    areas_b : ndarray, shape (n_b,)
        Vertex areas of B.

    Returns
    -------
    ndarray of int64, shape (n_b,)
    """
    labels_a, labels_b = np.asarray(labels_a), np.asarray(labels_b)
    valid = (truth_b >= 0) & (labels_b >= 0)
    valid[valid] &= labels_a[truth_b[valid]] >= 0
    n_a, n_b = int(labels_a.max()) + 1, int(labels_b.max()) + 1
    table = np.zeros((n_b, n_a))
    np.add.at(table, (labels_b[valid], labels_a[truth_b[valid]]), areas_b[valid])
    rows, cols = linear_sum_assignment(table, maximize=True)
    mapping = np.arange(n_a, n_a + n_b)
    mapping[rows] = cols
    unpaired = np.setdiff1d(np.arange(n_b), rows)
    mapping[unpaired] = n_a + np.arange(len(unpaired))
    out = np.where(labels_b >= 0, mapping[np.maximum(labels_b, 0)], -1)
    return out.astype(np.int64)


def segment_agreement(
    labels_a: np.ndarray, labels_b: np.ndarray, truth_b: np.ndarray, areas_b: np.ndarray
) -> tuple[np.ndarray, float]:
    """How much of shape B lands in the same segment as its correspondent on shape A.

    Parameters are those of :func:`match_labels`.

    Returns
    -------
    relabelled_b : ndarray of int64, shape (n_b,)
        B's segmentation relabelled to agree with A's (:func:`match_labels`).
    share : float
        Area share of B's matched vertices whose segment equals their correspondent's, in
        [0, 1] (1 = both poses produce the same regions).
    """
    truth_b = np.asarray(truth_b)
    relabelled = match_labels(labels_a, labels_b, truth_b, areas_b)
    valid = truth_b >= 0
    agree = valid.copy()
    agree[valid] = np.asarray(labels_a)[truth_b[valid]] == relabelled[valid]
    return relabelled, float(areas_b[agree].sum() / areas_b[valid].sum())
