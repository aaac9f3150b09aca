"""Figures: the one place that picks matplotlib's backend and saves a figure as a vector
PDF and a 300-dpi PNG, both written atomically.

``subplots(...)`` and ``figure(...)`` select the non-interactive Agg backend (the package
draws files, never windows) and create the figure; ``save_figure(fig, "out/grf.png")``
writes ``out/grf.png`` and ``out/grf.pdf`` and closes the figure.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from problems.common.atomic import atomic_path

if TYPE_CHECKING:  # matplotlib is imported only when a figure is drawn
    from matplotlib.figure import Figure

PNG_DPI = 300
"""Resolution of the raster copy (dots per inch)."""


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def subplots(*args: Any, **kwargs: Any) -> tuple[Figure, Any]:
    """``matplotlib.pyplot.subplots`` on the Agg backend: (figure, axes)."""
    return _pyplot().subplots(*args, **kwargs)


def figure(**kwargs: Any) -> Figure:
    """``matplotlib.pyplot.figure`` on the Agg backend."""
    return _pyplot().figure(**kwargs)


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write ``fig`` as ``path`` with suffix .pdf (vector) and .png (300 dpi), atomically,
    then close it. ``path`` may carry either suffix or none; returns (pdf, png)."""
    path = Path(path)
    pdf, png = path.with_suffix(".pdf"), path.with_suffix(".png")
    try:
        with atomic_path(pdf) as tmp:
            fig.savefig(tmp, format="pdf")
        with atomic_path(png) as tmp:
            fig.savefig(tmp, format="png", dpi=PNG_DPI)
    finally:
        _pyplot().close(fig)
    return pdf, png
