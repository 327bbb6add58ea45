"""Shared plotting helpers.

Every figure is laid out once, by the margins its function sets (``fig.subplots_adjust``): no
``tight_layout`` and no ``bbox_inches="tight"`` (each of which measures every text again), so a
figure costs one draw, and a point's position in the image is known (the report's clickable
Hildebrand graph uses it).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..core.errors import MkmquadError
from ..io.atomic import atomic_path

FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
LIMB_COLOURS = {"LF": "#1f77b4", "RF": "#d62728", "LH": "#2ca02c", "RH": "#ff7f0e"}
DPI = 110


def save_figure(fig, path: str | Path, dpi: int = DPI) -> None:
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FIGURE_SUFFIXES:
        plt.close(fig)
        raise MkmquadError(f"figure must end in {', '.join(FIGURE_SUFFIXES)}", path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=suffix[1:], dpi=dpi,
                        metadata={"Software": "mkmquad"} if suffix == ".png" else None)
    finally:
        plt.close(fig)


def pixel_positions(fig, ax, xs, ys, dpi: int = DPI):
    """Where data points land in the saved image (pixels from its top-left corner)."""
    import numpy as np

    disp = ax.transData.transform(np.column_stack([xs, ys]))
    frac = fig.transFigure.inverted().transform(disp)
    w, h = fig.get_size_inches() * dpi
    return frac[:, 0] * w, (1 - frac[:, 1]) * h
