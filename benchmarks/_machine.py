"""The line benchmarks print about the machine they ran on."""

from __future__ import annotations

import os
import platform


def machine() -> str:
    """CPU model, usable cores, Python and numpy versions."""
    import numpy as np

    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    ncpu = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{cpu}, {ncpu} usable cores (shared), Python {platform.python_version()}, numpy {np.__version__}"
