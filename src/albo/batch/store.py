"""The output directory: content keys, finished records, atomic writes of results and summary."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from albo.atomic import atomic_open
from albo.batch.model import SUMMARY_COLUMNS, TaskRecord
from albo.interrupt import sigint_deferred

__all__ = [
    "KEY_LENGTH",
    "completed_record",
    "file_sha256",
    "remove_incomplete_files",
    "write_result",
    "write_summary_csv",
]

KEY_LENGTH = 32
"""Hex digits of SHA-256 kept in result file names (128 bits)."""


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 (hex) of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _is_key(name: str) -> bool:
    return len(name) == KEY_LENGTH and all(c in "0123456789abcdef" for c in name)


def completed_record(out: Path, key: str) -> dict[str, Any] | None:
    """The JSON record of a finished, successful task with this key, if any."""
    try:
        record = json.loads((out / f"{key}.json").read_text())
    except (OSError, ValueError):
        return None
    if record.get("status") != "ok" or record.get("key") != key:
        return None
    return record if (out / f"{key}.npz").is_file() else None


def remove_incomplete_files(out: Path) -> None:
    """Delete temporaries of interrupted writes and arrays whose record never got written.

    Temporaries are :func:`albo.atomic.temporary_name`'s (``.<name>.tmp-<random><suffix>``)
    and those of albo versions before it (``.<name>.<pid>.<random>.tmp``).
    """
    for pattern in (".*.tmp-*", ".*.tmp"):
        for temporary in out.glob(pattern):
            temporary.unlink(missing_ok=True)
    for arrays in out.glob("*.npz"):
        if _is_key(arrays.stem) and not arrays.with_suffix(".json").exists():
            arrays.unlink(missing_ok=True)


def write_result(out: Path, record: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Store a task's npz (when it succeeded), then its JSON record.

    The npz is not compressed: float64 eigenvectors and descriptors barely compress
    (6 % smaller on wolf0, k = 50, HKS + WKS) and zlib made the write about 40 times
    slower (benchmarks/README.md, "Batch").

    Each file is written atomically (:mod:`albo.atomic`), the record last: a result
    whose record is missing (the process died between the two renames) is not
    :func:`completed_record` and is removed by :func:`remove_incomplete_files`.
    A failed task's record replaces the record of an earlier success first, then
    that success's arrays are deleted. Ctrl-C during the write takes effect once
    both files are written (:func:`albo.interrupt.sigint_deferred`).
    """
    arrays_path, record_path = out / f"{record['key']}.npz", out / f"{record['key']}.json"
    document = json.dumps(record, indent=1, allow_nan=False) + "\n"
    ok = record["status"] == "ok"
    with sigint_deferred():
        if ok:
            with atomic_open(arrays_path, "wb") as stream:
                np.savez(stream, allow_pickle=False, **arrays)
        with atomic_open(record_path) as stream:
            stream.write(document)
        if not ok:
            arrays_path.unlink(missing_ok=True)


def write_summary_csv(path: Path, records: Sequence[TaskRecord]) -> None:
    """Write ``summary.csv`` (one row per record) atomically."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=SUMMARY_COLUMNS)
    writer.writeheader()
    writer.writerows(record.csv_row() for record in records)
    with atomic_open(path, newline="") as stream:
        stream.write(text.getvalue())
