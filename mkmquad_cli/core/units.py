"""The length units mkmquad knows (docs/conventions.md): the list every ``--units`` option and
every file's unit is checked against, and their size in metres (``px`` has none)."""

from __future__ import annotations

#: Units a user may give, in the order help texts list them.
UNITS = ("mm", "cm", "m", "in", "ft", "px")
#: Metres per unit (pixels are not a length until calibrated).
UNIT_TO_M = {"mm": 0.001, "cm": 0.01, "m": 1.0, "in": 0.0254, "ft": 0.3048}
