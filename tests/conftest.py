"""Makes ``tests/oracles`` importable as ``oracles`` however pytest is started."""

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

import atexit  # noqa: E402
import os  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402

# the navmesh cache (navmesh.cache) of a test run is a fresh folder, never the user's ~/.cache;
# set before any test runs so subprocesses and pool workers inherit it
if "ARMP_NAV_TEST_KEEP_CACHE_DIR" not in os.environ:
    os.environ["ARMP_NAV_CACHE_DIR"] = _cache = tempfile.mkdtemp(prefix="armp_nav_test_navmesh_cache_")
    atexit.register(shutil.rmtree, _cache, True)
