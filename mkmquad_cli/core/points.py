"""`Points`: world positions of named points over frames, what every source reduces to."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

#: Up axes a source can declare. ``-y`` is image convention (rows grow downwards).
UP_AXES = ("x", "y", "z", "-y")


@dataclass(frozen=True, eq=False)
class Points:
    """Positions ``(frames, points, dims)``, ``dims`` 3 (world) or 2 (image/side view).

    Missing or untrustworthy samples are NaN in ``positions``; ``confidence`` (frames, points),
    when the source has one, keeps the raw score so that later steps can apply their own cut.
    ``parents`` carries the skeleton topology where there is one (BVH), else ``None``.
    """

    names: tuple[str, ...]
    positions: np.ndarray
    fps: float
    up_axis: str = "y"
    units: str = "unknown"
    confidence: np.ndarray | None = None
    parents: np.ndarray | None = None
    source: str = ""
    format: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.positions.ndim != 3 or self.positions.shape[1] != len(self.names):
            raise ValueError(
                f"positions must be (frames, {len(self.names)}, dims), got {self.positions.shape}"
            )
        if self.positions.shape[2] not in (2, 3):
            raise ValueError("points must be 2-D or 3-D")
        if self.up_axis not in UP_AXES:
            raise ValueError(f"up axis must be one of {UP_AXES}, got {self.up_axis!r}")
        if self.confidence is not None and self.confidence.shape != self.positions.shape[:2]:
            raise ValueError("confidence must be (frames, points)")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"fps must be a positive number, got {self.fps}")

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def dims(self) -> int:
        return self.positions.shape[2]

    @property
    def duration_s(self) -> float:
        return self.n_frames / self.fps

    @cached_property
    def index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    def up_vector(self) -> np.ndarray:
        """Unit vector pointing up, in the points' own coordinates."""
        v = np.zeros(self.dims)
        axis = self.up_axis.lstrip("-")
        v["xyz".index(axis)] = -1.0 if self.up_axis.startswith("-") else 1.0
        return v

    def heights(self) -> np.ndarray:
        """Signed height of every sample along the up axis (frames, points)."""
        return self.positions @ self.up_vector()

    def __getitem__(self, name: str) -> np.ndarray:
        return self.positions[:, self.index[name]]
