"""Batch results: compressed, written through albo.atomic record last, read back as objects."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import albo
from albo import batch
from albo.interrupt import sigint_deferred
from albo.regions import RegionSet
from albo.spectrum import Spectrum
from shapes import icosphere

K = 8


@pytest.fixture(scope="module")
def ico(tmp_path_factory) -> Path:
    return albo.save_mesh(tmp_path_factory.mktemp("inputs") / "ico.off", icosphere(3))


def run_once(ico: Path, out: Path, *, regions: tuple[str, ...] = ()) -> batch.TaskRecord:
    steps = batch.pipeline("alb", k=K, descriptors=("hks", "wks"), regions=regions, alpha=10.0)
    summary = batch.run(ico, steps, out, scheduler="serial", progress=False)
    (record,) = summary.records
    assert record.status == "ok", record.error
    return record


def test_result_whose_record_write_fails_is_absent_and_removed(ico, tmp_path, monkeypatch):
    """A failure between the npz and its record (full disk, kill) leaves no result."""
    import albo.atomic

    real_replace = albo.atomic.os.replace

    def no_record(source, target):
        if str(target).endswith(".json"):
            raise OSError(28, "No space left on device")
        real_replace(source, target)

    monkeypatch.setattr(albo.atomic.os, "replace", no_record)
    steps = batch.pipeline("alb", k=K, descriptors=("hks",), alpha=10.0)
    with pytest.raises(OSError, match="No space"):
        batch.run(ico, steps, tmp_path, scheduler="serial", progress=False)
    monkeypatch.setattr(albo.atomic.os, "replace", real_replace)
    (task,) = batch.plan(ico, steps)
    # the shared writer removed its temporary; the npz without record is not a result
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert not (tmp_path / f"{task.key}.json").exists()
    with pytest.raises(FileNotFoundError, match="not a finished batch result"):
        batch.load_result(tmp_path / f"{task.key}.npz")
    summary = batch.run(ico, steps, tmp_path, scheduler="serial", progress=False)
    assert [r.cached for r in summary.records] == [False]
    assert batch.load_result(tmp_path / f"{task.key}.npz").spectrum.k == K


def test_leftover_temporaries_of_the_shared_writer_are_removed(ico, tmp_path):
    stale = albo.atomic.temporary_name(tmp_path / ("0" * batch.store.KEY_LENGTH + ".npz"))
    stale.write_bytes(b"half")
    run_once(ico, tmp_path)
    assert not stale.exists()


def test_load_result_gives_the_library_objects(ico, tmp_path):
    record = run_once(ico, tmp_path, regions=("mser",))
    result = batch.load_result(tmp_path / f"{record.task.key}.npz")
    assert result.record["key"] == record.task.key
    # the same spectrum as albo.eigen of the same operator
    expected = albo.eigen(albo.anisotropic_laplacian(albo.load_mesh(ico), alpha=10.0), k=K)
    assert isinstance(result.spectrum, Spectrum)
    np.testing.assert_allclose(result.spectrum.values, expected.values, rtol=1e-9, atol=1e-9)
    assert result.spectrum.params["k"] == K and "sigma" in result.spectrum.params
    assert set(result.arrays) == {"hks", "wks"}
    np.testing.assert_allclose(
        result.arrays["hks"], albo.descriptors.hks(result.spectrum), rtol=1e-9, atol=1e-12
    )
    assert set(result.regions) == {"mser"}
    assert isinstance(result.regions["mser"], RegionSet)
    # the json path reads the same pair
    same = batch.load_result(tmp_path / f"{record.task.key}.json")
    np.testing.assert_array_equal(same.spectrum.vectors, result.spectrum.vectors)


def test_load_result_refuses_a_failed_task_and_a_foreign_file(tmp_path):
    key = "0" * batch.store.KEY_LENGTH
    (tmp_path / f"{key}.json").write_text(json.dumps({"status": "error", "error": "boom"}))
    with pytest.raises(ValueError, match="the task failed.*boom"):
        batch.load_result(tmp_path / f"{key}.npz")
    (tmp_path / "x.json").write_text(json.dumps({"status": "ok"}))
    (tmp_path / "x.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="not a batch result"):
        batch.load_result(tmp_path / "x.npz")


@pytest.mark.timeout(240)
def test_ctrl_c_on_a_local_cluster_prints_one_line(tmp_path):
    """Ctrl-C reaches the whole process group (client and Dask workers): one line is printed."""
    wolf = tmp_path / "wolf.off"
    wolf.write_bytes(albo.datasets.sample_path("wolf").read_bytes())
    alphas = ",".join(str(a) for a in range(1, 41))
    argv = [sys.executable, "-m", "albo", "batch", str(wolf), "-k", str(K), "--alpha", alphas]
    argv += ["--out", "out", "--descriptors", "hks", "--workers", "2", "--no-progress"]
    process = subprocess.Popen(
        argv,
        cwd=tmp_path,
        start_new_session=True,
        # a background test run may inherit an ignored SIGINT; a terminal's is the default
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 180
        while not list((tmp_path / "out").glob("*.json")):
            assert process.poll() is None and time.monotonic() < deadline, "no first result"
            time.sleep(0.05)
        os.killpg(process.pid, signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)
    assert process.returncode == 130, stderr.decode()
    assert stderr.decode().strip().splitlines() == ["albo batch: interrupted"]


def test_sigint_deferred_finishes_the_block_then_raises():
    finished = []
    with pytest.raises(KeyboardInterrupt):
        with sigint_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            finished.append(True)
    assert finished == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
