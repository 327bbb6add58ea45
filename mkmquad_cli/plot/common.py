"""Shared plotting helpers."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..core.errors import MkmquadError
from ..io.atomic import atomic_path

FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
LIMB_COLOURS = {"LF": "#1f77b4", "RF": "#d62728", "LH": "#2ca02c", "RH": "#ff7f0e"}


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FIGURE_SUFFIXES:
        plt.close(fig)
        raise MkmquadError(f"figure must end in {', '.join(FIGURE_SUFFIXES)}", path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=suffix[1:], dpi=dpi, bbox_inches="tight",
                        metadata={"Software": "mkmquad"} if suffix == ".png" else None)
    finally:
        plt.close(fig)
