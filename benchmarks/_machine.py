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


def write_text(path, text: str) -> None:
    """Write a results file atomically (a temporary file beside it, then ``os.replace``):
    an interrupted benchmark leaves the previous results or the new ones, never half a file."""
    from pathlib import Path

    from navmesh.fileio import atomic_path

    with atomic_path(Path(path)) as tmp:
        tmp.write_text(text)
