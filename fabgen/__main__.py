"""``python -m fabgen`` runs the command-line interface."""

import sys

from fabgen.cli import main

sys.exit(main())
