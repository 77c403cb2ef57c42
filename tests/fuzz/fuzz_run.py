"""Run fuzz cases through ``albo`` and classify each outcome.

Usage: ``python tests/fuzz/fuzz_run.py --cases 10000 --seed 21`` (``make fuzz``),
``--only I`` to rerun one case, ``--subprocess`` to run the real command per case.

Each case runs ``albo.cli.main(argv)`` in this process (stdout and stderr captured),
in a fresh folder. Outcomes:

- ``ok``: exit 0, no warning; ``warned``: exit 0 with ``albo: warning:`` lines;
- ``refused``: a non-zero exit whose last stderr line is one ``albo ...`` message;

and the failures, each of which the fuzzer exists to find:

- ``traceback``: an exception escaped ``main`` (or ``Traceback`` on stderr);
- ``bad-message``: a non-zero exit without an ``albo ...: `` message line;
- ``numpy-warning``: a raw NumPy floating-point warning reached the user;
- ``nan-output``: a written file holds NaN or infinity;
- ``partial-file``: a temporary file was left, or a failed command left an output.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from fuzz_cases import Case, make_case  # noqa: E402

__all__ = ["FAILURES", "classify", "run_case", "run_cases"]

FAILURES = ("traceback", "bad-message", "numpy-warning", "nan-output", "partial-file")
REPO = Path(__file__).resolve().parents[2]


def _nonfinite_in(path: Path) -> bool:
    """Whether an output file holds NaN or infinity (npz arrays, CSV numbers, PLY vertices)."""
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as data:
            return any(
                data[name].dtype.kind == "f" and not np.isfinite(data[name]).all()
                for name in data.files
            )
    if path.suffix == ".csv":
        with path.open(newline="") as stream:
            return any(_nonfinite_number(cell) for row in csv.reader(stream) for cell in row)
    if path.suffix == ".ply":
        import trimesh

        mesh = trimesh.load(path, process=False, force="mesh")
        return not np.isfinite(np.asarray(mesh.vertices)).all()
    if path.suffix == ".json":
        found = []
        json.loads(path.read_text(), parse_constant=found.append)  # NaN, Infinity
        return bool(found)
    return False


def _nonfinite_number(cell: str) -> bool:
    try:
        return not np.isfinite(float(cell))
    except ValueError:
        return False


def classify(code: int | None, stdout: str, stderr: str, folder: Path, inputs: set[str]) -> str:
    """The outcome of one run (see the module docstring).

    ``albo batch`` reports failed tasks in its summary on stdout (exit 1), each with
    its one-line error, and ``albo info`` its FATAL findings in its report (exit 2);
    those are refusals too.
    """
    written = [p for p in folder.rglob("*") if p.is_file() and p.name not in inputs]
    if "Traceback" in stderr:
        return "traceback"
    if "encountered in" in stderr:
        return "numpy-warning"
    if any(".tmp" in p.name for p in written):
        return "partial-file"
    if any(_nonfinite_in(p) for p in written):
        return "nan-output"
    if code == 0:
        return "warned" if "albo: warning:" in stderr else "ok"
    lines = [line for line in stderr.strip().splitlines() if line.strip()]
    if code == 1 and " tasks: " in stdout.split("\n", 1)[0] and (folder / "results").is_dir():
        return "refused"  # batch: the failed tasks are in the summary
    if code == 2 and "usable        no" in stdout:
        return "refused"  # info: the FATAL findings are in the report
    if not lines or not lines[-1].startswith("albo ") or ": " not in lines[-1]:
        return "bad-message"
    results = [p for p in written if p.suffix != ".csv" or p.name != "summary.csv"]
    batch_records = [p for p in results if p.parent.name == "results"]
    if [p for p in results if p not in batch_records]:
        return "partial-file"
    return "refused"


def _in_process(argv: list[str]) -> tuple[int | None, str, str]:
    from albo.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except Exception:  # what the fuzzer looks for
            import traceback

            err.write(traceback.format_exc())
            code = None
    return code, out.getvalue(), err.getvalue()


def _subprocess(argv: list[str]) -> tuple[int | None, str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "src"), env.get("PYTHONPATH", "")])
    done = subprocess.run(
        [sys.executable, "-m", "albo", *argv], env=env, capture_output=True, text=True, timeout=300
    )
    return done.returncode, done.stdout, done.stderr


def run_case(case: Case, folder: Path, *, real_command: bool = False) -> tuple[str, str]:
    """Write the case's files into ``folder``, run it, return (outcome, stderr)."""
    for name, data in case.files.items():
        (folder / name).write_bytes(data)
    runner = _subprocess if real_command else _in_process
    code, stdout, stderr = runner(case.command_line(folder))
    return classify(code, stdout, stderr, folder, set(case.files)), stderr


def run_cases(
    seed: int,
    indices: range | list[int],
    *,
    real_command: bool = False,
    log: Path | None = None,
) -> tuple[Counter, list[dict]]:
    """Run cases; return the outcome counts and one record per failure.

    With ``log``, each case's index and outcome is appended to it as one JSON line as
    soon as it is known (a long run interrupted still tells what it covered).
    """
    import warnings

    counts: Counter = Counter()
    failures = []
    with tempfile.TemporaryDirectory(prefix="albo-fuzz-") as scratch:
        scratch = Path(scratch)
        for index in indices:
            folder = scratch / f"case{index}"
            folder.mkdir()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the generator's own arithmetic
                case = make_case(seed, index, scratch)
            outcome, stderr = run_case(case, folder, real_command=real_command)
            counts[outcome] += 1
            if log is not None:
                with log.open("a") as stream:
                    stream.write(json.dumps({"index": index, "outcome": outcome}) + "\n")
            if outcome in FAILURES:
                failures.append(
                    {
                        "index": index,
                        "outcome": outcome,
                        "case": case.description,
                        "argv": case.argv,
                        "stderr": stderr[-1500:],
                    }
                )
            shutil.rmtree(folder)
    return counts, failures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=21)
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--only", type=int, nargs="*", help="run these case indices")
    parser.add_argument("--subprocess", action="store_true", help="the real command per case")
    parser.add_argument("--report", type=Path, help="write counts and failures as JSON")
    parser.add_argument("--log", type=Path, help="append each case's outcome (JSON lines)")
    args = parser.parse_args()
    indices = args.only if args.only else range(args.start, args.start + args.cases)
    started = time.perf_counter()
    counts, failures = run_cases(args.seed, indices, real_command=args.subprocess, log=args.log)
    seconds = time.perf_counter() - started
    for failure in failures:
        print(json.dumps(failure, ensure_ascii=False))
    summary = {"seed": args.seed, "cases": sum(counts.values()), "seconds": round(seconds, 1)}
    summary.update(sorted(counts.items()))
    print(json.dumps(summary))
    if args.report:
        args.report.write_text(json.dumps({"summary": summary, "failures": failures}, indent=1))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
