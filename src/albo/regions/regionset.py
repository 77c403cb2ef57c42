"""The result type of every region detector: a set of vertex regions with per-region values.

One type for diffusion-geometric MSER (:func:`albo.regions.diffusion_mser`) and consensus
segmentation (:func:`albo.regions.consensus_segmentation`), with one array layout
(:meth:`RegionSet.to_arrays`) used by ``albo segment``, ``albo batch`` and
:meth:`RegionSet.save` / :meth:`RegionSet.load`. Every array it hands out is read-only.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

from albo.atomic import atomic_open

__all__ = ["RegionSet", "read_only"]


def read_only(array: ArrayLike, dtype: DTypeLike | None = None) -> np.ndarray:
    """A read-only copy of ``array`` (optionally converted to ``dtype``)."""
    copy = np.array(array, dtype=dtype, copy=True)
    copy.setflags(write=False)
    return copy


@dataclass(frozen=True, eq=False)
class RegionSet:
    """Regions of a mesh: vertex index sets with values per region and per detector run.

    Parameters
    ----------
    regions : sequence of array_like of int
        Region ``i`` is the sorted vertex index array ``regions[i]``; regions may nest
        (MSER) or be disjoint (consensus). Stored as a tuple of read-only int64 arrays.
    values : mapping of str to array_like, optional
        Arrays of shape (r,) with one value per region (MSER: ``level``,
        ``area_fraction``, ``variation``, ``polarity``).
    extras : mapping of str to array_like, optional
        Other arrays of the run (consensus: ``labels`` (n,), ``objective`` (T + 1,)).
    params : dict, optional
        The detector's parameters (JSON-serializable).
    detector : str, optional
        ``"mser"`` or ``"consensus"`` (any name for other detectors).

    Notes
    -----
    The entries of ``values`` and ``extras`` are also attributes (``rs.level``,
    ``rs.labels``). All arrays are read-only: writing to one raises ValueError.
    """

    regions: tuple[np.ndarray, ...]
    values: Mapping[str, np.ndarray] = field(default_factory=dict)
    extras: Mapping[str, np.ndarray] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    detector: str = ""

    def __post_init__(self) -> None:
        regions = tuple(read_only(region, np.int64) for region in self.regions)
        if any(region.ndim != 1 for region in regions):
            raise ValueError("every region must be a 1-D array of vertex indices")
        values = {name: read_only(array) for name, array in self.values.items()}
        for name, array in values.items():
            if array.shape[:1] != (len(regions),):
                raise ValueError(
                    f"values[{name!r}] has shape {array.shape}; it needs one entry per region "
                    f"({len(regions)})"
                )
        extras = {name: read_only(array) for name, array in self.extras.items()}
        clash = (set(values) & set(extras)) | ((set(values) | set(extras)) & _FIELDS)
        if clash:
            raise ValueError(f"array names {sorted(clash)} are used twice")
        object.__setattr__(self, "regions", regions)
        object.__setattr__(self, "values", _FrozenDict(values))
        object.__setattr__(self, "extras", _FrozenDict(extras))

    def __len__(self) -> int:
        return len(self.regions)

    def __getattr__(self, name: str) -> np.ndarray:
        # only called for names that are not fields: the per-region and extra arrays
        for table in ("values", "extras"):
            arrays = self.__dict__.get(table, {})
            if name in arrays:
                return arrays[name]
        raise AttributeError(f"RegionSet has no attribute or array {name!r}")

    def to_labels(self, n_vertices: int) -> np.ndarray:
        """One label per vertex: the index of the smallest region holding it, −1 for none.

        Parameters
        ----------
        n_vertices : int
            Number of mesh vertices n.

        Returns
        -------
        ndarray, shape (n,), int64, read-only
            Where regions nest, the smallest one wins (ties: the later region).
        """
        labels = np.full(n_vertices, -1, dtype=np.int64)
        sizes = np.array([len(region) for region in self.regions], dtype=np.int64)
        for index in np.argsort(-sizes, kind="stable"):
            labels[self.regions[index]] = index
        labels.setflags(write=False)
        return labels

    def to_arrays(self, prefix: str = "region") -> dict[str, np.ndarray]:
        """The region set as flat arrays (the npz layout of ``albo segment`` and batch).

        Parameters
        ----------
        prefix : str, default "region"
            Start of every key (batch uses the step name, e.g. ``"mser"``).

        Returns
        -------
        dict of str to ndarray, all read-only
            ``{prefix}_vertices`` (int64, all regions concatenated) and ``{prefix}_offsets``
            (r + 1,): region i is ``vertices[offsets[i]:offsets[i + 1]]``; then
            ``{prefix}_<name>`` for every per-region value and extra array;
            ``{prefix}_params`` (JSON text) and ``{prefix}_detector``, 0-d strings.
        """
        sizes = np.array([len(region) for region in self.regions], dtype=np.int64)
        flat = np.concatenate(self.regions) if self.regions else np.zeros(0, dtype=np.int64)
        arrays = {
            f"{prefix}_vertices": flat,
            f"{prefix}_offsets": np.concatenate([[0], np.cumsum(sizes)]),
            **{f"{prefix}_{name}": array for name, array in self.values.items()},
            **{f"{prefix}_{name}": array for name, array in self.extras.items()},
            f"{prefix}_params": np.array(json.dumps(self.params, default=str)),
            f"{prefix}_detector": np.array(self.detector),
        }
        return {name: read_only(array) for name, array in arrays.items()}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], prefix: str = "region") -> RegionSet:
        """Rebuild a region set from :meth:`to_arrays` output (or an npz file holding it).

        Arrays of length r under the prefix become per-region values, the others extras
        (``labels`` and ``objective`` are always extras).
        """
        start = f"{prefix}_"
        offsets = np.asarray(arrays[f"{start}offsets"])
        flat = np.asarray(arrays[f"{start}vertices"])
        regions = [flat[a:b] for a, b in zip(offsets[:-1], offsets[1:], strict=True)]
        fixed = {f"{start}{name}" for name in ("vertices", "offsets", "params", "detector")}
        values: dict[str, np.ndarray] = {}
        extras: dict[str, np.ndarray] = {}
        for key in arrays:
            if key.startswith(start) and key not in fixed:
                array = np.asarray(arrays[key])
                is_value = array.ndim >= 1 and len(array) == len(regions)
                (values if is_value and key[len(start) :] not in _EXTRAS else extras)[
                    key[len(start) :]
                ] = array
        # params and detector are absent from files written before they were stored
        params = arrays.get(f"{start}params")
        detector = arrays.get(f"{start}detector")
        return cls(
            tuple(regions),
            values,
            extras,
            params={} if params is None else json.loads(str(params)),
            detector="" if detector is None else str(detector),
        )

    def save(self, path: str | os.PathLike, prefix: str = "region") -> None:
        """Write :meth:`to_arrays` to a compressed ``.npz`` file at exactly ``path``."""
        with atomic_open(path, "wb") as handle:
            np.savez_compressed(handle, allow_pickle=False, **self.to_arrays(prefix))

    @classmethod
    def load(cls, path: str | os.PathLike, prefix: str = "region") -> RegionSet:
        """Read a region set written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as stored:
            return cls.from_arrays({key: stored[key] for key in stored.files}, prefix)


_FIELDS = {"regions", "values", "extras", "params", "detector", "vertices"}
# arrays that are never per-region, even when their length happens to equal r
_EXTRAS = {"labels", "objective"}


class _FrozenDict(dict):
    """A dict that refuses item assignment and deletion (the arrays' mapping)."""

    def _refuse(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError("the arrays of a RegionSet cannot be replaced")

    def __reduce__(self) -> tuple[type, tuple[dict[str, Any]]]:
        return type(self), (dict(self),)

    __setitem__ = __delitem__ = update = pop = popitem = clear = setdefault = _refuse  # type: ignore[assignment]
