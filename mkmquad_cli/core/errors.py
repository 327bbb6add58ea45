"""One exception family per kind of failure.

Every library error carries the file and, where it applies, the line, so that the CLI can print
``mkmquad: error: FILE:LINE: message`` and a batch can record the same three fields in a table.
"""

from __future__ import annotations

from pathlib import Path


class MkmquadError(Exception):
    """Base class of every error the library raises on purpose."""

    def __init__(self, message: str, file: str | Path | None = None, line: int | None = None):
        self.message = message
        self.file = None if file is None else str(file)
        self.line = line
        super().__init__(self.location() + message)

    def location(self) -> str:
        if self.file is None:
            return ""
        return f"{self.file}:{self.line}: " if self.line is not None else f"{self.file}: "


class BVHSyntaxError(MkmquadError):
    """A BVH file breaks the grammar or carries impossible values."""


class TrackFormatError(MkmquadError):
    """A track/marker table cannot be read as points."""


class LimbMapError(MkmquadError):
    """No quadruped limb mapping can be found, or a given one does not fit the data."""


class UnsupportedFormatError(MkmquadError):
    """The file's format is not one the toolkit reads (or an optional extra is missing)."""


class VideoError(MkmquadError):
    """A video cannot be read or written, or does not match its tracks."""
