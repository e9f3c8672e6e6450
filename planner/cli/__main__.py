"""``python -m planner.cli ARGS``: the ``lc-planner`` command without its console script."""

import sys

from planner.cli import main

raise SystemExit(main(sys.argv[1:]))
