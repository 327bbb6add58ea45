"""`Source`: what loading any input gives (points, and the motion for a BVH or S4D)."""

from __future__ import annotations

from dataclasses import dataclass

from .motion import Motion
from .points import Points


@dataclass(frozen=True)
class Source:
    """What was read: the points always, the motion (skeleton + channels) for a BVH."""

    points: Points
    motion: Motion | None = None

    @property
    def format(self) -> str:
        return self.points.format
