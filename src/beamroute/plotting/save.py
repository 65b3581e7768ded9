"""Writing figures to files."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..formats.atomic import atomic_open, resolve_target

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.figure import Figure

__all__ = ["save_figure", "FIGURE_SUFFIXES"]

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def save_figure(fig: Figure, path: str | Path, dpi: float = 150, *, close: bool = True) -> Path:
    """Write ``fig`` as PNG, PDF or SVG (by the suffix of ``path``) and close it (unless ``close``
    is false).

    The file is written atomically (:mod:`beamroute.formats.atomic`: a temporary file in the folder,
    which is created, renamed over ``path``; a failure leaves no file behind).

    Raises:
        ValueError: the suffix is not one of ``.png``, ``.pdf``, ``.svg``.
        OSError: ``path`` is a folder, a device or a FIFO, or cannot be written.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        if suffix not in FIGURE_SUFFIXES:
            raise ValueError(f"save_figure: cannot write {path.name!r}; give a file name ending in .png, .pdf or .svg")
        resolve_target(path)  # refuse a device before rendering
        with atomic_open(path, "wb") as fh:
            fig.savefig(fh, format=suffix[1:], dpi=dpi, bbox_inches="tight")
    finally:
        if close:
            import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

            plt.close(fig)
    return path
