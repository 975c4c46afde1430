"""``python -m vfxmodal``: the command line."""

import sys

from vfxmodal.app.cli import main

sys.exit(main())
