"""Calls for process-pool tests: a module with no heavy imports, so spawned workers start fast."""

from __future__ import annotations

import time


def sleep_and_return(seconds: float, value):
    """A slow pool call (module-level, so spawned workers can import it)."""
    time.sleep(seconds)
    return value
