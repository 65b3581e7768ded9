"""Keeps numba's on-disk cache of the kernels honest.

numba invalidates a cached kernel only when the kernel's *own* file changes (its documented
caching limitation), not when a helper it calls from another file does — and the kernels here
call across ``core.py``, ``insertion.py`` and ``local_search.py``. So, on import, before any
kernel module loads: if the digest of this folder's sources differs from the one recorded
beside the cache, the cache files of this folder (``__pycache__/*.nbi``, ``*.nbc``) are
dropped and the digest recorded. A read-only install is left alone (numba then caches
elsewhere, and an install replaces every file at once, which numba does notice).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__: list[str] = []


def _drop_stale_caches(folder: Path) -> None:
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(folder.glob("*.py")))).hexdigest()
    cache = folder / "__pycache__"
    stamp = cache / "kernels.sha256"
    try:
        if stamp.read_text(encoding="ascii") == digest:
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for f in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
            f.unlink(missing_ok=True)
        stamp.write_text(digest, encoding="ascii")
    except OSError:
        pass  # not writable: numba caches elsewhere


_drop_stale_caches(Path(__file__).parent)
