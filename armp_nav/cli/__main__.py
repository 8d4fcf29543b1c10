"""``python -m armp_nav.cli``: the same as ``python -m armp_nav`` and ``armp-nav``."""

import sys

from armp_nav.cli import main

sys.exit(main())
