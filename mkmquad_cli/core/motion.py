"""`Motion`: a skeleton animated by a table of channel values (what a BVH file holds)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .points import Points
from .skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class Motion:
    skeleton: Skeleton
    values: np.ndarray  # (frames, channels), BVH units (angles in degrees)
    frame_time: float  # seconds, kept exactly as read so a rewrite loses nothing
    source: str = ""

    def __post_init__(self) -> None:
        if self.values.ndim != 2 or self.values.shape[1] != self.skeleton.n_channels:
            raise ValueError(
                f"values must be (frames, {self.skeleton.n_channels}), got {self.values.shape}"
            )

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def n_frames(self) -> int:
        return self.values.shape[0]

    def points(self, units: str = "unknown", up_axis: str = "y") -> Points:
        """World positions of every joint and end site, by vectorized forward kinematics."""
        from .kinematics import forward_kinematics

        return Points(
            names=self.skeleton.names,
            positions=forward_kinematics(self.skeleton, self.values),
            fps=self.fps,
            up_axis=up_axis,
            units=units,
            parents=self.skeleton.parents,
            source=self.source,
            format="bvh",
        )
