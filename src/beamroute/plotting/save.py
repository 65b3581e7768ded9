"""Writing figures to files."""

from __future__ import annotations

from io import BytesIO
from pathlib import Path
from typing import TYPE_CHECKING

from ..io.atomic import atomic_write_bytes

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.figure import Figure

__all__ = ["save_figure", "FIGURE_SUFFIXES"]

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def save_figure(fig: Figure, path: str | Path, dpi: int = 150) -> Path:
    """Write ``fig`` as PNG, PDF or SVG (by the suffix of ``path``), atomically, creating the folder,
    and close it.

    Raises:
        ValueError: the suffix is not one of ``.png``, ``.pdf``, ``.svg``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FIGURE_SUFFIXES:
        raise ValueError(f"save_figure: cannot write {path.name!r}; give a file name ending in .png, .pdf or .svg")
    buf = BytesIO()
    try:
        fig.savefig(buf, format=suffix[1:], dpi=dpi, bbox_inches="tight")
    finally:
        import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

        plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())
