"""albo.batch and `albo batch`: caching, atomic results, failures, Dask backends."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import albo
from albo import batch
from albo.batch import Step
from albo.cli import main
from albo.validation import MeshWarning
from batch_faults import CRASH
from shapes import cylinder, icosphere

PYTHON = sys.executable
DASK = str(Path(sys.executable).with_name("dask"))
K = 12
HKS = ("hks",)


def small_pipeline(alpha: float = 10.0, k: int = K) -> tuple[Step, ...]:
    return batch.pipeline("alb", k=k, descriptors=HKS, alpha=alpha)


@pytest.fixture(scope="module")
def small_inputs(tmp_path_factory) -> list[Path]:
    """Two small shapes that need no shared data: an icosphere and the bundled wolf0."""
    folder = tmp_path_factory.mktemp("inputs")
    ico = albo.save_mesh(folder / "ico.off", icosphere(3))
    wolf = folder / "wolf.off"
    wolf.write_bytes(albo.datasets.sample_path("wolf").read_bytes())
    return [ico, wolf]


@pytest.fixture(scope="module")
def corrupt_mesh(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("corrupt") / "truncated.off"
    path.write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n3 0 1 2\n")
    return path


def result_files(out: Path) -> dict[str, int]:
    """Every result file (not the summary) of an output directory with its mtime in ns."""
    return {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.name != batch.SUMMARY_FILE}


def read_summary_csv(out: Path) -> list[dict[str, str]]:
    with open(out / batch.SUMMARY_FILE, newline="") as stream:
        return list(csv.DictReader(stream))


def assert_only_complete_results(out: Path) -> None:
    """No half-written file: npz/json come in pairs, each loads, temporaries are hidden."""
    for path in out.iterdir():
        if path.name.startswith("."):
            assert ".tmp" in path.name, path.name
            continue
        assert path.suffix in {".npz", ".json", ".csv"}, path.name
        if path.suffix == ".npz":
            assert path.with_suffix(".json").exists(), f"{path.name} has no record"
            with np.load(path) as arrays:
                assert all(np.all(np.isfinite(arrays[name])) for name in arrays.files)
        elif path.suffix == ".json":
            record = json.loads(path.read_text())
            if record["status"] == "ok":
                assert path.with_suffix(".npz").exists()


def assert_agree_to_1e12(actual: np.ndarray, desired: np.ndarray, what: str) -> None:
    """Equal to 1e-12 relative to the array's scale.

    The scale matters for the zero eigenvalue, which is round-off (|λ₀| ~ 1e-13 against
    λ_max ~ 1e3) and changes with the number of BLAS threads of the process.
    """
    scale = np.abs(desired).max()
    np.testing.assert_allclose(actual, desired, rtol=1e-12, atol=1e-12 * scale, err_msg=what)


# --- planning: keys and parameters ----------------------------------------------------------


def test_plan_makes_parameters_explicit_and_keys_content_addressed(small_inputs, tmp_path):
    ico, wolf = small_inputs
    tasks = batch.plan([ico, wolf], [small_pipeline(10.0), small_pipeline(0.0)])
    assert [(Path(t.path).name, t.steps[1].params["alpha"]) for t in tasks] == [
        ("ico.off", 10.0),
        ("ico.off", 0.0),
        ("wolf.off", 10.0),
        ("wolf.off", 0.0),
    ]
    assert len({task.key for task in tasks}) == 4
    assert tasks[0].steps[0] == Step("load", {"repair": False})
    # a pipeline of steps that read the file themselves gets no load of its own
    assert [s.name for s in batch.normalize_pipeline([Step(CRASH.name)])] == [CRASH.name]
    operator_params = tasks[0].steps[1].params
    # defaults of albo.operators.anisotropic_laplacian are written out explicitly
    assert operator_params["kind"] == "alb" and operator_params["psi"] == "rational"
    assert tasks[0].steps[2].params["k"] == K
    assert tasks[0].input_sha256 == batch.file_sha256(ico)

    # an int where the function's default is a float names the same computation
    again = batch.plan(ico, batch.pipeline("alb", k=K, descriptors=HKS, alpha=10))
    assert again[0].key == tasks[0].key

    # same bytes under another name: same key; one changed byte: another key
    copy = tmp_path / "copy.off"
    copy.write_bytes(ico.read_bytes())
    assert batch.plan(copy, small_pipeline())[0].key == tasks[0].key
    copy.write_bytes(ico.read_bytes().replace(b"0", b"1", 1))
    assert batch.plan(copy, small_pipeline())[0].key != tasks[0].key


def test_heaviest_tasks_start_first_and_a_weight_is_not_part_of_the_key(small_inputs):
    from dataclasses import replace

    from albo.batch.executors import start_order

    ico, wolf = small_inputs  # wolf.off is the larger file
    tasks = batch.plan([ico, wolf], small_pipeline())
    assert [t.expected_work for t in tasks] == [ico.stat().st_size, wolf.stat().st_size]
    assert [Path(t.path).name for t in start_order(tasks)] == ["wolf.off", "ico.off"]
    heavy_ico = replace(tasks[0], weight=10.0 * wolf.stat().st_size)
    assert heavy_ico.key == tasks[0].key
    assert [Path(t.path).name for t in start_order([tasks[1], heavy_ico])] == [
        "ico.off",
        "wolf.off",
    ]


@pytest.mark.parametrize(
    ("steps", "message"),
    [
        ([Step("spectrum", {"k": 5})], "needs a 'operator' step"),
        ([Step("operator"), Step("hks")], "needs a 'spectrum' step"),
        ([Step("operator"), Step("operator")], "appears twice"),
        ([Step("load"), Step("load", {"repair": True})], "appears twice"),
        ([Step("smooth")], "unknown step 'smooth'"),
        ([Step("operator", {"kind": "cubic"})], "unknown operator kind 'cubic'"),
        ([Step("operator", {"alpah": 3.0})], "no parameter alpah"),
        ([Step("operator", {"alpha": float("nan")})], "finite JSON value"),
        ([Step("operator", {"alpha": np.ones(2)})], "finite JSON value"),
    ],
)
def test_plan_rejects_bad_pipelines_before_running(small_inputs, steps, message):
    with pytest.raises(ValueError, match=message):
        batch.plan(small_inputs[0], steps)


@pytest.mark.parametrize("workers", [-1, 1.5, True])
def test_run_rejects_a_bad_worker_count(small_inputs, tmp_path, workers):
    with pytest.raises(ValueError, match="workers must be a non-negative integer"):
        batch.run(small_inputs[0], small_pipeline(), tmp_path, workers=workers)
    assert not list(tmp_path.iterdir())


def test_expand_inputs_globs_directories_and_missing(small_inputs, tmp_path):
    folder = small_inputs[0].parent
    (folder / "notes.txt").write_text("not a mesh")
    assert batch.expand_inputs(folder) == sorted(small_inputs)
    assert batch.expand_inputs(str(folder / "**" / "*wolf*.off")) == [small_inputs[1]]
    assert batch.expand_inputs([small_inputs[1], folder]) == [small_inputs[1], small_inputs[0]]
    with pytest.raises(FileNotFoundError, match="no input file matches"):
        batch.expand_inputs(str(tmp_path / "*.off"))


# --- serial runs: results, caching, recomputation ---------------------------------------------


def test_serial_run_writes_results_and_rerun_submits_nothing(small_inputs, tmp_path):
    out = tmp_path / "results"
    summary = batch.run(small_inputs, small_pipeline(), out, scheduler="serial", progress=False)
    assert summary.submitted == 2 and summary.count("ok") == 2, str(summary)
    for record, path in zip(summary.records, small_inputs, strict=True):
        document = json.loads((out / f"{record.task.key}.json").read_text())
        assert document["status"] == "ok" and document["albo_version"] == albo.__version__
        assert document["input"]["sha256"] == batch.file_sha256(path)
        assert document["input"]["path"] == str(path.resolve())
        assert set(document["timings"]) == {"load", "operator", "spectrum", *HKS}
        assert document["peak_rss_scope"] == ("task" if sys.platform == "linux" else "process")
        assert document["params"] == record.task.params
        with np.load(out / f"{record.task.key}.npz") as arrays:
            n = document["input"]["n_vertices"]
            assert arrays["eigenvalues"].shape == (K,)
            assert arrays["eigenvectors"].shape == (n, K)
            assert document["peak_rss_bytes"] > arrays["eigenvectors"].nbytes
            for name in HKS:
                assert arrays[name].shape[0] == n
            # the stored spectrum is the library's spectrum of that file
            mesh = albo.load_mesh(path)
            expected = albo.eigen(albo.anisotropic_laplacian(mesh, alpha=10.0), k=K)
            assert_agree_to_1e12(arrays["eigenvalues"], expected.values, "eigenvalues")
    rows = read_summary_csv(out)
    assert [row["status"] for row in rows] == ["ok", "ok"]
    assert [Path(row["shape"]).name for row in rows] == ["ico.off", "wolf.off"]

    before = result_files(out)
    rerun = batch.run(small_inputs, small_pipeline(), out, scheduler="serial", progress=False)
    assert rerun.submitted == 0
    assert [r.cached for r in rerun.records] == [True, True]
    assert result_files(out) == before
    assert [row["cached"] for row in read_summary_csv(out)] == ["yes", "yes"]

    forced = batch.run(small_inputs, small_pipeline(), out, workers=0, force=True, progress=False)
    assert forced.submitted == 2 and not any(r.cached for r in forced.records)


def test_changed_file_or_parameter_recomputes_only_that_task(small_inputs, tmp_path):
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    ico, wolf = (inputs / p.name for p in small_inputs)
    for source, target in zip(small_inputs, (ico, wolf), strict=True):
        target.write_bytes(source.read_bytes())
    out = tmp_path / "results"
    first = batch.run(inputs, small_pipeline(), out, scheduler="serial", progress=False)
    assert first.submitted == 2

    mesh = albo.load_mesh(wolf)
    albo.save_mesh(wolf, mesh.with_vertices(mesh.vertices * 1.5))
    second = batch.run(inputs, small_pipeline(), out, scheduler="serial", progress=False)
    assert second.submitted == 1
    assert [r.cached for r in second.records] == [True, False]
    assert second.records[1].task.key != first.records[1].task.key
    # a 1.5× larger wolf has eigenvalues 1/1.5² as large
    with (
        np.load(out / f"{first.records[1].task.key}.npz") as old,
        np.load(out / f"{second.records[1].task.key}.npz") as new,
    ):
        np.testing.assert_allclose(new["eigenvalues"][1:], old["eigenvalues"][1:] / 2.25, rtol=1e-6)

    third = batch.run(
        inputs, [small_pipeline(), small_pipeline(alpha=5.0)], out, workers=0, progress=False
    )
    assert third.submitted == 2
    assert [r.cached for r in third.records] == [True, False, True, False]


def test_failed_task_is_recorded_and_retried_on_next_run(small_inputs, corrupt_mesh, tmp_path):
    out = tmp_path / "results"
    summary = batch.run(
        [corrupt_mesh, small_inputs[1]], small_pipeline(), out, scheduler="serial", progress=False
    )
    bad, good = summary.records
    assert (bad.status, good.status) == ("error", "ok")
    assert bad.error.startswith("MeshError:") and "truncated.off" in bad.error
    document = json.loads((out / f"{bad.task.key}.json").read_text())
    assert document["status"] == "error" and document["failed_step"] == "load"
    assert "Traceback" in document["traceback"]
    assert not (out / f"{bad.task.key}.npz").exists()
    assert "MeshError" in str(summary)
    rerun = batch.run(
        [corrupt_mesh, small_inputs[1]], small_pipeline(), out, scheduler="serial", progress=False
    )
    assert rerun.submitted == 1 and rerun.records[0].status == "error"


def test_solver_failure_is_recorded_with_its_step(small_inputs, tmp_path):
    # k larger than the number of vertices makes albo.eigen refuse
    steps = batch.pipeline("alb", k=10**6, descriptors=())
    summary = batch.run(small_inputs[1], steps, tmp_path, scheduler="serial", progress=False)
    (record,) = summary.records
    assert record.status == "error" and record.error.startswith("ValueError: k must be")
    document = json.loads((tmp_path / f"{record.task.key}.json").read_text())
    assert document["failed_step"] == "spectrum"
    assert set(document["timings"]) == {"load", "operator"}


def test_leftovers_of_an_interrupted_run_are_removed(small_inputs, tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    stale = out / ".0123456789abcdef0123456789abcdef.npz.4242.deadbeef.tmp"
    stale.write_bytes(b"half")
    orphan = out / "0123456789abcdef0123456789abcdef.npz"  # arrays whose record never got written
    orphan.write_bytes(b"PK")
    unrelated = out / "notes.npz"
    np.savez(unrelated, x=np.ones(2))
    batch.run(small_inputs[1], small_pipeline(), out, scheduler="serial", progress=False)
    assert not stale.exists() and not orphan.exists() and unrelated.exists()
    unrelated.unlink()
    assert_only_complete_results(out)


def test_serial_progress_bar_goes_to_stderr(small_inputs, tmp_path, capsys):
    batch.run(small_inputs[1], small_pipeline(), tmp_path, scheduler="serial", progress=True)
    captured = capsys.readouterr()
    assert "albo batch" in captured.err and "1/1" in captured.err
    assert captured.out == ""


def test_every_descriptor_and_region_step_stores_what_the_library_computes(small_inputs, tmp_path):
    wolf = small_inputs[1]
    steps = batch.pipeline(
        "alb", k=30, descriptors=batch.DESCRIPTOR_STEPS, regions=tuple(batch.REGION_FUNCTIONS)
    )
    summary = batch.run(wolf, steps, tmp_path, scheduler="serial", progress=False)
    (record,) = summary.records
    assert record.status == "ok", record.error
    document = json.loads((tmp_path / f"{record.task.key}.json").read_text())
    assert document["result_params"]["spectrum"]["k"] == 30
    assert document["result_params"]["mser"]["t"] > 0

    mesh = albo.load_mesh(wolf)
    op = albo.anisotropic_laplacian(mesh, alpha=10.0)
    spectrum = albo.eigen(op, k=30)
    with np.load(tmp_path / f"{record.task.key}.npz") as arrays:
        for name in batch.DESCRIPTOR_STEPS:
            expected = getattr(albo, name)(spectrum)
            assert_agree_to_1e12(arrays[name], expected, name)
        regions = albo.regions.diffusion_mser(spectrum, mesh, areas=op.mass)
        offsets = arrays["mser_offsets"]
        stored = [
            arrays["mser_vertices"][a:b] for a, b in zip(offsets[:-1], offsets[1:], strict=True)
        ]
        assert len(stored) == len(regions) > 0
        assert all(np.array_equal(x, y) for x, y in zip(stored, regions.regions, strict=True))
        np.testing.assert_array_equal(arrays["mser_polarity"], regions.polarity)
        back = albo.regions.RegionSet.from_arrays(arrays, "mser")
        assert back.detector == "mser" and back.params == regions.params
        np.testing.assert_array_equal(back.variation, regions.variation)
        segmentation = albo.regions.consensus_segmentation(spectrum, mesh, areas=op.mass)
        np.testing.assert_array_equal(arrays["consensus_labels"], segmentation.labels)
        assert len(arrays["consensus_offsets"]) == len(segmentation.regions) + 1


def test_spectrum_step_receives_the_mesh_for_dirichlet_boundaries(tmp_path):
    path = albo.save_mesh(tmp_path / "cylinder.off", cylinder(nu=40, nh=20))
    steps = [Step("operator", {"kind": "lb"}), Step("spectrum", {"k": 8, "boundary": "dirichlet"})]
    summary = batch.run(path, steps, tmp_path / "out", scheduler="serial", progress=False)
    assert summary.records[0].status == "ok", summary.records[0].error
    with pytest.warns(MeshWarning, match="80 boundary edges"):
        mesh = albo.load_mesh(path)
    boundary = np.unique(mesh.boundary_edges)
    assert len(boundary) == 80
    with np.load(tmp_path / "out" / f"{summary.records[0].task.key}.npz") as arrays:
        assert arrays["eigenvalues"][0] > 0  # no zero eigenvalue with φ = 0 on the boundary
        assert np.all(arrays["eigenvectors"][boundary] == 0)


# --- the command line ---------------------------------------------------------------------------


def test_cli_parameter_grid_summary_and_exit_status(small_inputs, corrupt_mesh, tmp_path, capsys):
    out = tmp_path / "results"
    pattern = str(small_inputs[0].parent / "*.off")
    argv = ["batch", pattern, "--alpha", "0,5", "--alpha", "10", "-k", str(K)]
    argv += ["--descriptors", ",".join(HKS), "--out", str(out), "--workers", "0", "--no-progress"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    rows = read_summary_csv(out)
    assert len(rows) == 6 and {row["status"] for row in rows} == {"ok"}
    alphas = [json.loads(row["params"])[1]["params"]["alpha"] for row in rows]
    assert alphas == [0.0, 5.0, 10.0, 0.0, 5.0, 10.0]
    assert "6 tasks: 6 ok (0 cached), 0 failed" in printed

    assert main(argv) == 0
    assert "6 ok (6 cached)" in capsys.readouterr().out

    assert main([*argv[:2], str(corrupt_mesh), *argv[2:]]) == 1
    printed = capsys.readouterr().out
    assert "9 tasks: 6 ok (6 cached), 3 failed" in printed and "MeshError" in printed

    assert main(["batch", str(tmp_path / "nothing*.off"), *argv[2:]]) == 1
    assert "no input file matches" in capsys.readouterr().err
    assert main(["batch", pattern, "--operator", "lb", "--alpha", "3", "--out", str(out)]) == 1


def vertex_array_shape(mesh: albo.Mesh) -> tuple[int, ...]:
    return mesh.vertices.shape


def test_step_registry_extension_point_and_no_fault_injection_in_the_library(tmp_path):
    import albo.batch.steps as steps_module

    with pytest.raises(ValueError, match="registered already"):
        batch.register_step(batch.StepKind("crash", "path", "os:getcwd"))
    with pytest.raises(ValueError, match="unknown context"):
        batch.StepKind("odd", "spectrum", "os:getcwd", context=("colour",))
    # a registered step runs like a built-in one and its arrays reach the npz file
    kind = batch.StepKind(
        "sizes", "mesh", vertex_array_shape, arrays=lambda name, shape: {name: np.asarray(shape)}
    )
    batch.register_step(kind)
    try:
        path = tmp_path / "ico.off"
        albo.save_mesh(path, icosphere(1))
        summary = batch.run(path, [Step("sizes")], tmp_path / "out", workers=0, progress=False)
        assert summary.count("ok") == 1
        with np.load(tmp_path / "out" / f"{summary.records[0].task.key}.npz") as stored:
            assert stored["sizes"].tolist() == [42, 3]
    finally:
        del steps_module.STEP_KINDS["sizes"]
    library = Path(batch.__file__).parent
    assert not any("os._exit" in f.read_text() for f in library.glob("*.py"))


def test_importing_albo_and_the_batch_module_does_not_import_dask():
    code = (
        "import sys, albo, albo.batch, albo.cli; albo.cli.build_parser();"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in {'dask', 'distributed'}))"
    )
    result = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


# --- Dask: failures, interruption, identical results on every backend ----------------------------


@pytest.mark.timeout(120)
def test_local_workers_keep_the_allocator_default(monkeypatch):
    # Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in its workers: every freed array goes
    # back to the system and the next one page-faults in again (about 15x the page faults
    # of a reproduction task); albo's own cluster leaves glibc's default
    from albo.batch.executors import dask_client

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with dask_client(None, 1) as client:
        environ = client.run(lambda: {k: os.environ.get(k) for k in ENV_CHECKED})
    (worker,) = environ.values()
    assert worker == {"MALLOC_TRIM_THRESHOLD_": None, "OMP_NUM_THREADS": "1"}


ENV_CHECKED = ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS")


@pytest.mark.timeout(240)
def test_corrupt_mesh_and_killed_worker_are_reported_while_others_complete(
    small_inputs, corrupt_mesh, tmp_path
):
    out = tmp_path / "results"
    inputs = [*small_inputs, corrupt_mesh]
    crash_on_ico = (Step(CRASH.name, {"only": "ico.off"}), *small_pipeline())
    summary = batch.run(inputs, [small_pipeline(), crash_on_ico], out, workers=2, progress=False)
    statuses = {(Path(r.task.shape).name, "crash" in r.task.label): r for r in summary.records}
    assert statuses[("ico.off", True)].status == "error"
    assert "KilledWorker" in statuses[("ico.off", True)].error
    assert "worker process died" in statuses[("ico.off", True)].error
    for crashed in (False, True):
        assert statuses[("truncated.off", crashed)].error.startswith("MeshError:")
        assert statuses[("wolf.off", crashed)].status == "ok"
    assert statuses[("ico.off", False)].status == "ok"
    assert summary.count("ok") == 3 and summary.count("error") == 3
    printed = str(summary)
    assert "KilledWorker" in printed and "MeshError" in printed
    rows = {
        (Path(row["shape"]).name, "crash" in row["parameters"]): row
        for row in read_summary_csv(out)
    }
    assert "KilledWorker" in rows[("ico.off", True)]["error"]
    assert rows[("truncated.off", False)]["error"].startswith("MeshError:")
    killed = json.loads((out / f"{statuses[('ico.off', True)].task.key}.json").read_text())
    assert killed["status"] == "error" and "KilledWorker" in killed["error"]
    assert_only_complete_results(out)


def _wait_for(condition, process: subprocess.Popen, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            raise AssertionError(f"the batch exited ({process.returncode}) before {what}")
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@contextlib.contextmanager
def _process_group(argv: list[str], **kwargs):
    """Run a command in its own process group; kill the whole group on exit.

    SIGINT is reset to its default in the child: a test run started in the background
    by a non-interactive shell inherits an *ignored* SIGINT, and Python then installs no
    KeyboardInterrupt handler.
    """
    process = subprocess.Popen(argv, start_new_session=True, preexec_fn=_default_sigint, **kwargs)
    try:
        yield process
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)


def _batch_command(inputs: list[Path], out: Path, n_alpha: int, workers: int) -> list[str]:
    """``python -m albo batch`` on the inputs with α = 1..n_alpha, HKS only, no progress bar."""
    argv = [PYTHON, "-m", "albo", "batch", *map(str, inputs), "-k", str(K)]
    argv += ["--alpha", ",".join(str(a) for a in range(1, n_alpha + 1)), "--out", str(out)]
    argv += ["--descriptors", ",".join(HKS), "--workers", str(workers), "--no-progress"]
    return argv


@pytest.mark.timeout(240)
def test_killed_run_leaves_no_half_written_result(small_inputs, tmp_path):
    out = tmp_path / "results"
    argv = _batch_command(small_inputs, out, n_alpha=10, workers=0)
    with _process_group(argv, cwd=tmp_path, stdout=subprocess.DEVNULL) as process:
        _wait_for(lambda: len(list(out.glob("*.json"))) >= 2, process, 180, "the first results")
        time.sleep(0.3)
    n_done = len(list(out.glob("*.json")))
    assert 0 < n_done < 20, "the run was not interrupted mid-way"
    assert_only_complete_results(out)
    summary = batch.run(
        small_inputs,
        [small_pipeline(alpha=float(a)) for a in range(1, 11)],
        out,
        scheduler="serial",
        progress=False,
    )
    assert summary.count("ok") == 20 and summary.submitted == 20 - n_done
    assert not list(out.glob(".*"))
    assert_only_complete_results(out)


@pytest.mark.timeout(240)
def test_interrupt_stops_a_local_cluster_run_cleanly(small_inputs, tmp_path):
    out = tmp_path / "results"
    # enough tasks (2 shapes × 40 α) that the run cannot finish before the signal lands
    argv = _batch_command(small_inputs, out, n_alpha=40, workers=2)
    with _process_group(argv, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as p:
        _wait_for(lambda: len(list(out.glob("*.json"))) >= 1, p, 180, "the first result")
        p.send_signal(signal.SIGINT)
        _, stderr = p.communicate(timeout=60)
        assert p.returncode == 130, stderr.decode()
    assert "interrupted" in stderr.decode()
    assert not list(out.glob(".*"))
    assert_only_complete_results(out)
    rows = read_summary_csv(out)
    assert len(rows) == 80 and "interrupted" in {row["status"] for row in rows}


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def external_cluster(tmp_path):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1; yields the address."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path / "dask-logs"
    logs.mkdir()
    with contextlib.ExitStack() as stack:
        scheduler_log = stack.enter_context(open(logs / "scheduler.log", "wb"))
        stack.enter_context(
            _process_group(
                [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                cwd=tmp_path,
                stdout=scheduler_log,
                stderr=subprocess.STDOUT,
            )
        )
        for index in range(2):
            worker_log = stack.enter_context(open(logs / f"worker{index}.log", "wb"))
            argv = [DASK, "worker", address, "--nworkers", "1", "--nthreads", "1"]
            argv += ["--no-dashboard", "--local-directory", str(tmp_path / f"worker{index}")]
            stack.enter_context(
                _process_group(argv, cwd=tmp_path, stdout=worker_log, stderr=subprocess.STDOUT)
            )
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
            assert len(client.nthreads()) == 2
        yield address


@pytest.mark.timeout(300)
def test_same_results_serially_on_local_cluster_and_external_scheduler(
    small_inputs, external_cluster, tmp_path
):
    inputs = [*small_inputs, albo.datasets.sample_path("horse")]
    steps = small_pipeline(alpha=10.0)
    runs = {
        "serial": batch.run(inputs, steps, tmp_path / "serial", scheduler="serial", progress=False),
        "local": batch.run(inputs, steps, tmp_path / "local", workers=2, progress=False),
        "external": batch.run(
            inputs, steps, tmp_path / "external", scheduler=external_cluster, progress=False
        ),
    }
    for name, summary in runs.items():
        assert summary.count("ok") == 3 and summary.submitted == 3, f"{name}: {summary}"
    pids = {
        name: {
            json.loads((tmp_path / name / f"{r.task.key}.json").read_text())["pid"]
            for r in s.records
        }
        for name, s in runs.items()
    }
    assert pids["serial"] == {os.getpid()}
    assert os.getpid() not in pids["external"] | pids["local"]
    for record in runs["serial"].records:
        with np.load(tmp_path / "serial" / f"{record.task.key}.npz") as reference:
            for name in ("local", "external"):
                with np.load(tmp_path / name / f"{record.task.key}.npz") as other:
                    assert sorted(other.files) == sorted(reference.files)
                    # albo.eigen fixes each eigenvector's sign, so the vectors themselves
                    # compare; residuals (~1e-10, round-off by definition) are not compared
                    for array in ("eigenvalues", "eigenvectors", *HKS):
                        assert_agree_to_1e12(other[array], reference[array], array)


# --- must-hold 1: the whole shared collection ---------------------------------------------------


#: Meshes of each folder of ../shared/data in the collection test: every file of a folder of at
#: most LARGE_FOLDER meshes, the first PER_FOLDER (sorted) of a larger one (SHREC'16 partial's
#: cuts and holes, FAUST_r, TOSCA non-isometric), so that every collection is in the run.
LARGE_FOLDER, PER_FOLDER = 12, 4


def shared_collection_sample(root: Path) -> list[Path]:
    """Every mesh of the small folders below root, the first few of the large ones."""
    by_folder: dict[Path, list[Path]] = {}
    for path in batch.expand_inputs([str(root / "**" / "*.off"), str(root / "**" / "*.obj")]):
        by_folder.setdefault(path.parent, []).append(path)
    return [
        path
        for paths in by_folder.values()
        for path in (paths if len(paths) <= LARGE_FOLDER else paths[:PER_FOLDER])
    ]


@pytest.mark.timeout(400)
def test_whole_shared_collection_on_two_workers_then_rerun_executes_nothing(
    shared_data, tmp_path, capsys
):
    """SLOW (1-2 min): `albo batch` on meshes of every folder of ../shared/data, k = 10, 2 workers.

    Some of the real meshes need --repair (a duplicate face in kid00, inconsistently
    oriented faces in a SHREC'10 horse, non-manifold edges in the SHREC'16 cat null).
    """
    patterns = [str(path) for path in shared_collection_sample(shared_data)]
    n_meshes = len(patterns)
    assert n_meshes >= 30
    out = tmp_path / "results"
    argv = ["batch", *patterns, "--alpha", "10", "-k", "10", "--descriptors", "hks", "--repair"]
    argv += ["--workers", "2", "--out", str(out), "--no-progress"]
    assert main(argv) == 0, capsys.readouterr().out
    assert f"{n_meshes} tasks: {n_meshes} ok (0 cached), 0 failed; {n_meshes} executed" in (
        capsys.readouterr().out
    )
    before = result_files(out)
    assert len(before) == 2 * n_meshes

    assert main(argv) == 0
    rerun = capsys.readouterr().out
    assert f"{n_meshes} ok ({n_meshes} cached), 0 failed; 0 executed" in rerun
    assert result_files(out) == before
    assert {row["cached"] for row in read_summary_csv(out)} == {"yes"}


def test_a_ctrl_c_inside_a_lock_wait_stays_a_keyboard_interrupt():
    from albo.batch.executors import interruptible

    def interrupted_wait():
        yield 1
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise RuntimeError("cannot release un-acquired lock")  # noqa: B904 (the context)

    iterator = interruptible(interrupted_wait())
    assert next(iterator) == 1
    with pytest.raises(KeyboardInterrupt):
        next(iterator)

    def broken():
        raise RuntimeError("something else")
        yield

    with pytest.raises(RuntimeError, match="something else"):
        list(interruptible(broken()))
    assert list(interruptible(iter([1, 2]))) == [1, 2]
