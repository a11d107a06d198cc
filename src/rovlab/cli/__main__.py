"""``python -m rovlab.cli ...``: the same as the ``rovlab`` command."""

import sys

from rovlab.cli import main

sys.exit(main())
