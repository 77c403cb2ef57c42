"""The two-core build: same operators bit for bit, errors from either step surface."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import albo
import albo.threads as threads
from albo.threads import run_both


@pytest.fixture(params=[1, 2], ids=["one-cpu", "two-cpus"])
def cpus(request, monkeypatch) -> int:
    monkeypatch.setattr(threads, "usable_cpus", lambda: request.param)
    return request.param


def test_run_both_returns_both_values_and_uses_a_thread_only_with_two_cpus(cpus):
    def name() -> str:
        return threading.current_thread().name

    background, foreground = run_both(name, name)
    assert foreground == "MainThread"
    assert background == ("MainThread" if cpus == 1 else "albo-background")


def test_an_error_in_either_step_is_raised_after_both_ended(cpus):
    finished = threading.Event()

    def failing() -> None:
        raise KeyError("background")

    with pytest.raises(KeyError, match="background"):
        run_both(failing, finished.set)
    assert finished.is_set()

    def slow() -> None:
        threading.Event().wait(0.05)
        finished.set()

    finished.clear()
    with pytest.raises(ZeroDivisionError):
        run_both(slow, lambda: 1 / 0)
    assert finished.is_set()  # joined before the foreground's error propagates


@pytest.mark.parametrize("build", [albo.laplacian, albo.anisotropic_laplacian, albo.kim_laplacian])
def test_operators_are_identical_on_one_and_two_cpus(wolf, build, monkeypatch):
    built = {}
    for count in (1, 2):
        monkeypatch.setattr(threads, "usable_cpus", lambda count=count: count)
        built[count] = build(albo.Mesh(wolf.vertices, wolf.faces))  # a fresh, uncached mesh
    for name in ("stiffness", "mass"):
        one, two = getattr(built[1], name), getattr(built[2], name)
        assert np.array_equal(one.indptr, two.indptr) and np.array_equal(one.indices, two.indices)
        assert np.array_equal(one.data, two.data)


def test_omp_num_threads_caps_the_cpus(monkeypatch):
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: {0, 1, 2, 3}, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    assert threads.usable_cpus() == 1
    monkeypatch.setenv("OMP_NUM_THREADS", "8")
    assert threads.usable_cpus() == 4
    for ignored in ("", "0", "two"):
        monkeypatch.setenv("OMP_NUM_THREADS", ignored)
        assert threads.usable_cpus() == 4
