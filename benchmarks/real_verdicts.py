"""The §3.1 repeatability claim on real SHREC'16 partial pairs, as ``albo reproduce`` decides it.

Runs the real-pair loop of ``albo reproduce`` (:func:`albo_paper.pair_batch.
measure_real_pairs`, on albo.batch with its cache in ``--cache``) with the full plan's
settings on the SHREC'16 partial pairs (holes and cuts), at most ``--per-class`` pairs of
each class and kind, without the hit ratio, and prints the claims section of the report
(the rule, then the verdicts per scope and per row)::

    PYTHONPATH=src python benchmarks/real_verdicts.py --data ../shared/data --per-class 6
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from albo.datasets import discover
from albo_paper.claims import repeatability_decisions
from albo_paper.pair_batch import measure_real_pairs
from albo_paper.plan import FULL, real_selection
from albo_paper.report import claims_section
from albo_paper.reproduction import pair_settings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--per-class", type=int, default=6)
    parser.add_argument("--cache", default="out/real_verdicts")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    entries = [e for e in discover(args.data) if e.kind in ("holes", "cuts")]
    plan = dataclasses.replace(FULL, real_per_dataset=args.per_class)
    chosen = []
    for kind in ("holes", "cuts"):  # the per-class limit counts each kind apart
        chosen += real_selection([e for e in entries if e.kind == kind], plan)[0]
    measured = measure_real_pairs(
        chosen,
        pair_settings(plan),
        hit=[False] * len(chosen),
        cache_dir=Path(args.cache),
        progress=True,
        workers=args.workers,
    )
    decisions = repeatability_decisions([m.overlaps.scores() for m in measured])
    print("\n".join(claims_section(decisions)))


if __name__ == "__main__":
    main()
