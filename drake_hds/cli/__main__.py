"""``python -m drake_hds.cli``: the ``drake-hds`` command."""

import sys

from drake_hds.cli import main

sys.exit(main())
