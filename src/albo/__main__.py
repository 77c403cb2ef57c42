"""``python -m albo`` runs the command line."""

import sys

from albo.cli import main

__all__: list[str] = []


sys.exit(main())
