"""The output directory: content keys, finished records, atomic writes of results and summary."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import secrets
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from albo.batch.model import SUMMARY_COLUMNS, TaskRecord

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
    """Delete temporaries of interrupted writes and arrays whose record never got written."""
    for temporary in out.glob(".*.tmp"):
        temporary.unlink(missing_ok=True)
    for arrays in out.glob("*.npz"):
        if _is_key(arrays.stem) and not arrays.with_suffix(".json").exists():
            arrays.unlink(missing_ok=True)


def _write_temporary(final: Path, write: Callable[[io.BufferedWriter], Any]) -> Path:
    """Write a hidden temporary next to ``final`` and flush it to disk; return its path."""
    temporary = final.with_name(f".{final.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(temporary, "xb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return temporary


def _publish(pairs: Sequence[tuple[Path, Path]]) -> None:
    """Rename temporaries over their final names, in order, then sync the directory."""
    for temporary, final in pairs:
        os.replace(temporary, final)
    directory = os.open(pairs[0][1].parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def write_result(out: Path, record: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Store a task's npz (when it succeeded) and then its JSON record, atomically."""
    arrays_path, record_path = out / f"{record['key']}.npz", out / f"{record['key']}.json"
    document = (json.dumps(record, indent=1, allow_nan=False) + "\n").encode()
    ok = record["status"] == "ok"
    pairs: list[tuple[Path, Path]] = []  # (temporary, final), the record last
    try:
        if ok:
            temporary = _write_temporary(arrays_path, lambda s: np.savez(s, **arrays))
            pairs.append((temporary, arrays_path))
        pairs.append((_write_temporary(record_path, lambda s: s.write(document)), record_path))
        _publish(pairs)
        if not ok:
            arrays_path.unlink(missing_ok=True)
    except BaseException:
        for temporary, _ in pairs:
            temporary.unlink(missing_ok=True)
        raise


def write_summary_csv(path: Path, records: Sequence[TaskRecord]) -> None:
    """Write ``summary.csv`` (one row per record) atomically."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=SUMMARY_COLUMNS)
    writer.writeheader()
    writer.writerows(record.csv_row() for record in records)
    _publish([(_write_temporary(path, lambda s: s.write(text.getvalue().encode())), path)])
