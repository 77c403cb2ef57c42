"""The reproduction of Andreux et al. (2014) — a package beside the library, built on it.

``albo`` is the library (everything a user computes on shapes, including the generic
evaluation protocols and statistics); ``albo_paper`` is the paper's reproduction: the
plan (:mod:`~albo_paper.plan`), the operators and spectrum cache of the experiments
(:mod:`~albo_paper.spectra`), the figure runners (:mod:`~albo_paper.figures`,
:mod:`~albo_paper.fig7`), the per-pair measures and their batch loop
(:mod:`~albo_paper.pair_measures`, :mod:`~albo_paper.pair_batch`), the claims
(:mod:`~albo_paper.claims`), the MSER-settings grid (:mod:`~albo_paper.sensitivity`), the
report (:mod:`~albo_paper.report`), the run (:mod:`~albo_paper.reproduction`) and the
``albo reproduce`` / ``albo demo`` commands (:mod:`~albo_paper.cli`).

It uses ``albo`` through its public modules only; ``albo`` never imports it. The two
commands reach ``albo``'s command line as a plugin: ``albo.cli`` registers the commands of
every top-level package named ``albo_*`` that defines ``ALBO_COMMANDS``
(docs/design.md, "Two houses"). This module imports nothing heavy, since the command
line reads it at start-up.
"""

ALBO_COMMANDS = ("albo_paper.cli.demo", "albo_paper.cli.reproduce")
"""Modules with a ``register(subparsers)`` that ``albo``'s command line adds."""

__all__ = ["ALBO_COMMANDS"]
