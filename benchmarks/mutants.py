"""Hand-written mutants of the evaluation layer: does some test fail for each? (issue 22)

Each mutant replaces one exact piece of source (it must occur exactly once) in a copy of
``src/``, then runs the tests that cover it with that copy first on ``PYTHONPATH``. A mutant
is *killed* when the tests fail, a *survivor* when they pass. Run::

    PYTHONPATH=src python benchmarks/mutants.py            # every mutant
    PYTHONPATH=src python benchmarks/mutants.py 3 7         # mutants 3 and 7

It prints one line per mutant and the survivors at the end (exit status 1 if any).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    """One source change and the tests that should notice it."""

    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    what: str


# (the 300-interval coverage check is left out: slow, and about the bootstrap, not the rule)
STATS = ("tests/test_statistics.py", "-k", "not covers_the_true_mean")
CLAIMS = ("tests/test_claims.py", "tests/test_report_claims.py")
PROTOCOLS = ("tests/test_evaluation.py",)
# the figure runners' tests without the end-to-end runs (pytest arguments)
FIGURES = ("tests/test_pair_scores.py", "tests/test_experiments.py", "-k", "not tiny and not demo")
STATISTICS = "src/albo/evaluation/statistics.py"
PROTOCOL = "src/albo/evaluation/protocols.py"

MUTANTS = (
    Mutant(
        STATISTICS,
        "    if low > margin and rejects:\n        return REPRODUCED\n    if high",
        "    if low >= margin and rejects:\n        return REPRODUCED\n    if high",
        STATS,
        "superiority: an interval touching +m reproduces",
    ),
    Mutant(
        STATISTICS,
        "    if low > margin and rejects:\n        return REPRODUCED\n    if high",
        "    if low > margin:\n        return REPRODUCED\n    if high",
        STATS,
        "superiority: no paired test needed",
    ),
    Mutant(
        STATISTICS,
        "    if high < -margin and rejects:",
        "    if high < 0 and rejects:",
        STATS,
        "contradicted below 0 instead of −m",
    ),
    Mutant(
        STATISTICS,
        "    if high < margin:\n        return SMALLER",
        "    if high <= margin:\n        return SMALLER",
        STATS,
        "smaller than claimed when the interval touches +m",
    ),
    Mutant(
        STATISTICS,
        "    if high < margin:\n        return SMALLER",
        "    if high < margin and rejects:\n        return SMALLER",
        STATS,
        "smaller than claimed only with a rejecting test",
    ),
    Mutant(
        STATISTICS,
        "    if n_pairs < MIN_PAIRS:",
        "    if n_pairs < MIN_PAIRS - 1:",
        STATS,
        "five pairs decide",
    ),
    Mutant(
        STATISTICS,
        "    tail = (1 - confidence) / 2",
        "    tail = 1 - confidence",
        STATS,
        "90 % interval instead of 95 %",
    ),
    Mutant(
        STATISTICS,
        'name = "sign" if differences.size < sign_test_below else "wilcoxon"',
        'name = "sign" if differences.size <= sign_test_below else "wilcoxon"',
        STATS,
        "sign test one pair too long",
    ),
    Mutant(
        STATISTICS,
        "    for decisive in (CONTRADICTED, SMALLER):",
        "    for decisive in (SMALLER, CONTRADICTED):",
        STATS,
        "all_of: smaller than claimed outranks contradicted",
    ),
    Mutant(
        STATISTICS,
        "        if low > margin and rejects:\n            return CONTRADICTED",
        "        if low > margin:\n            return CONTRADICTED",
        STATS,
        "at-most: contradicted without a rejecting test",
    ),
    Mutant(
        STATISTICS,
        "        if -margin < low and high < margin:\n            return REPRODUCED",
        "        if -margin <= low and high <= margin:\n            return REPRODUCED",
        STATS,
        "equivalence: touching ±m reproduces",
    ),
    Mutant(
        PROTOCOL,
        "    return 100.0 * np.mean(best[None, :] > thresholds[:, None], axis=1)",
        "    return 100.0 * np.mean(best[None, :] >= thresholds[:, None], axis=1)",
        PROTOCOLS,
        "repeatability counts overlaps equal to ν",
    ),
    Mutant(
        PROTOCOL,
        "    intersection = (deformed @ sp.diags(weights) @ pulled.T).toarray()",
        "    intersection = (deformed @ pulled.T).toarray()",
        PROTOCOLS,
        "overlap intersection unweighted",
    ),
    Mutant(
        PROTOCOL,
        "    return np.maximum(1, np.ceil(np.round(fractions * n_deformed, 9))).astype(",
        "    return np.maximum(1, np.floor(np.round(fractions * n_deformed, 9))).astype(",
        PROTOCOLS,
        "hit-ratio cutoffs rounded down",
    ),
    Mutant(
        PROTOCOL,
        "    return np.mean(ranks[None, :] <= cutoffs[:, None], axis=1)",
        "    return np.mean(ranks[None, :] < cutoffs[:, None], axis=1)",
        PROTOCOLS,
        "hit ratio misses the cutoff rank",
    ),
    Mutant(
        "src/albo_paper/claims.py",
        "        scores = np.array([[p.scores[treatment], p.scores[control]] for p in pairs])",
        "        scores = np.array([[p.scores[control], p.scores[treatment]] for p in pairs])",
        CLAIMS,
        "claims compare control − treatment",
    ),
    Mutant(
        "src/albo_paper/claims.py",
        '                kind="at-most",',
        '                kind="superiority",',
        CLAIMS,
        "hit-ratio claim decided as superiority",
    ),
    Mutant(
        "src/albo/evaluation/segments.py",
        "    return relabelled, float(areas_b[agree].sum() / areas_b[valid].sum())",
        "    return relabelled, float(agree.sum() / valid.sum())",
        ("tests/test_experiments.py", "tests/test_evaluation.py"),
        "segment agreement counts vertices, not area",
    ),
    Mutant(
        "src/albo_paper/figures.py",
        "    weights = vertex_weights(mass_b, len(truth_b))[valid]",
        "    weights = np.ones(int(valid.sum()))",
        ("tests/test_experiments.py", "tests/test_pair_scores.py"),
        "issue 22's survivor: Fig. 4 correlation unweighted",
    ),
    Mutant(
        "src/albo/evaluation/deformations.py",
        "        if pieces <= mesh.n_components and holes == loops + n_holes:",
        "        if True:",
        ("tests/test_deformations.py",),
        "issue 22's survivor: the hole-validity check disabled",
    ),
)


def run(index: int, mutant: Mutant) -> bool:
    """Apply ``mutant`` in a copy of ``src`` and run its tests; True when it is killed."""
    source = (ROOT / mutant.path).read_text(encoding="utf-8")
    if source.count(mutant.old) != 1:
        raise SystemExit(
            f"mutant {index}: the text to replace occurs {source.count(mutant.old)} "
            f"times in {mutant.path} (it must occur once)"
        )
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "src"
        shutil.copytree(ROOT / "src", copy, ignore=shutil.ignore_patterns("__pycache__"))
        target = copy / Path(mutant.path).relative_to("src")
        target.write_text(source.replace(mutant.old, mutant.new), encoding="utf-8")
        env = dict(os.environ, PYTHONPATH=str(copy), PYTHONDONTWRITEBYTECODE="1")
        command = [
            sys.executable,
            "-m",
            "pytest",
            "-x",
            "-q",
            "-p",
            "no:cacheprovider",
            *mutant.tests,
        ]
        result = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
    return result.returncode != 0


def main(argv: list[str]) -> int:
    chosen = [int(a) for a in argv] or range(len(MUTANTS))
    survivors = []
    for index in chosen:
        mutant = MUTANTS[index]
        killed = run(index, mutant)
        print(f"{index:2d} {'killed  ' if killed else 'SURVIVED'} {mutant.what}", flush=True)
        if not killed:
            survivors.append(index)
    print(f"{len(survivors)} survivor(s) of {len(chosen)}: {survivors}")
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
