"""The machine's memory, so that a request too large is refused before anything is allocated.

:func:`available_memory` reads ``MemAvailable`` of ``/proc/meminfo`` (``os.sysconf`` elsewhere),
capped by a cgroup v2 limit; :func:`require_memory` raises :class:`MemoryLimitError` (a
``ValueError``: bad input, exit 2 on the command line) when an estimate from array shapes is
more than :data:`MEMORY_SHARE` of it.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import BeamrouteError

__all__ = ["available_memory", "require_memory", "MemoryLimitError", "MEMORY_SHARE"]

#: the share of the available memory a request may plan to use (the rest is the margin)
MEMORY_SHARE = 0.8


class MemoryLimitError(BeamrouteError, ValueError):
    """A request would need more memory than the machine has available."""


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _cgroup_available() -> int | None:
    """What the cgroup (v2) memory limit still allows, if there is one."""
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit == "max":
            return None
        return max(0, int(limit) - int(Path("/sys/fs/cgroup/memory.current").read_text().strip()))
    except (OSError, ValueError):
        return None


def available_memory() -> int | None:
    """Bytes of memory this process can still allocate without swapping: ``MemAvailable`` of
    ``/proc/meminfo`` (or ``os.sysconf``), capped by a cgroup limit; ``None`` when unknown."""
    values = [v for v in (_meminfo_available(), _cgroup_available()) if v is not None]
    return min(values) if values else None


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.3g} GiB"


def require_memory(need_bytes: float, what: str, fix: str) -> None:
    """Raise :class:`MemoryLimitError` (one line: the estimate, the available memory, ``fix``) when
    ``need_bytes`` is more than :data:`MEMORY_SHARE` of :func:`available_memory`; ``what`` says
    what needs it. Unknown available memory: no check."""
    avail = available_memory()
    if avail is not None and need_bytes > MEMORY_SHARE * avail:
        raise MemoryLimitError(
            f"{what} needs about {_gib(need_bytes)} of memory, more than this machine can give "
            f"({_gib(avail)} available, {MEMORY_SHARE:.0%} of it usable); {fix}"
        )
