"""``albo reproduce`` and ``albo demo``: the paper's commands, added to ``albo``'s CLI.

Each module has ``register(subparsers)`` like the modules of :mod:`albo.cli`; they are
listed in :data:`albo_paper.ALBO_COMMANDS`.
"""

__all__: list[str] = []
