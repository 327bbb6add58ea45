"""Figures: detector view, footfall diagram, Hildebrand gait graph, support-pattern strip.

Every figure is written atomically to PNG, SVG or PDF (by the file's suffix), with the Agg
backend so that it works on machines without a display.
"""

from .detector import detector_view
from .gait_plots import footfall_diagram, gait_graph, joint_angle_plot, support_strip

__all__ = ["detector_view", "footfall_diagram", "gait_graph", "joint_angle_plot", "support_strip"]
