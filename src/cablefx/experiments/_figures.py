"""The stages' one way to finish a figure: lay it out, write the PNG, close it."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def save_figure(fig: Any, path: str | Path, dpi: int) -> None:
    """Lay out ``fig``, write it to ``path`` (PNG) at ``dpi`` and close it.

    Closing matters: a reproduce draws a dozen figures in one process, and pyplot keeps every
    open one alive. ``fig`` comes from ``_common.pyplot()`` (the Agg backend is set there).
    """
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
