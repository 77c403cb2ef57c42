"""Reading and writing every file format albo knows: meshes and ground-truth correspondences.

- :mod:`albo.io.meshes`: OFF (standard and the SHREC'10 variant), OBJ, PLY, STL.
- :mod:`albo.io.correspondence`: ``.labels``, ``_ref.txt``, ``.baryc_gt``, ``.vts`` pairs and
  the one ground-truth type :class:`GroundTruth` (:func:`read_truth`).

:mod:`albo.datasets` discovers collections and builds their pairs from these readers.
"""

from albo.io.correspondence import (
    BARYCENTRIC_SUFFIX,
    SYMMETRIC_VTS_SUFFIX,
    VTS_SUFFIX,
    WEIGHT_TOLERANCE,
    Barycentric,
    CorrespondenceError,
    GroundTruth,
    load_labels,
    load_ref,
    load_vts,
    read_barycentric,
    read_correspondence,
    read_landmarks,
    read_truth,
    read_vts_pair,
    remap_labels,
    symmetric_vts,
    vts_pair_spec,
)
from albo.io.meshes import (
    READ_FORMATS,
    WRITE_FORMATS,
    load_mesh,
    load_repaired,
    off_vertex_count,
    parse_mesh,
    save_mesh,
)

__all__ = [
    "BARYCENTRIC_SUFFIX",
    "READ_FORMATS",
    "SYMMETRIC_VTS_SUFFIX",
    "VTS_SUFFIX",
    "WEIGHT_TOLERANCE",
    "WRITE_FORMATS",
    "Barycentric",
    "CorrespondenceError",
    "GroundTruth",
    "load_labels",
    "load_mesh",
    "load_ref",
    "load_repaired",
    "load_vts",
    "off_vertex_count",
    "parse_mesh",
    "read_barycentric",
    "read_correspondence",
    "read_landmarks",
    "read_truth",
    "read_vts_pair",
    "remap_labels",
    "save_mesh",
    "symmetric_vts",
    "vts_pair_spec",
]
