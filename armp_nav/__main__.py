"""``python -m armp_nav``: the ``armp-nav`` command line."""

import sys

from armp_nav.cli import main

sys.exit(main())
