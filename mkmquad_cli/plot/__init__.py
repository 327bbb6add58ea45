"""Figures: detector view (and, with the gait issue, footfall diagrams and gait graphs).

Every figure is written atomically to PNG, SVG or PDF (by the file's suffix), with the Agg
backend so that it works on machines without a display.
"""

from .detector import detector_view

__all__ = ["detector_view"]
