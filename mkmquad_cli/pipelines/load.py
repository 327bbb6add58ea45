"""`load`: any input file to a `Source` (an S4D file is rebuilt on its original body)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..core.errors import MkmquadError, UnsupportedFormatError
from ..core.motion import Motion
from ..core.points import Points
from ..core.source import Source
from ..io.bvh import read_bvh
from ..io.registry import FORMATS, detect_format, guess_units_bvh
from ..io.tracks import TrackOptions, read_c3d, read_dlc_csv, read_dlc_h5, read_marker_table, read_sleap


def load(path: str | Path, options: TrackOptions = TrackOptions(), fmt: str | None = None) -> Source:
    """Read any supported file into a `Source`."""
    fmt = fmt or detect_format(path)
    if fmt == "bvh":
        if options.calibration is not None:
            raise MkmquadError("a calibration from two image points applies to 2-D tracks, "
                               "not to a BVH", path)
        motion = read_bvh(path)
        pts = motion.points(up_axis=options.up_axis or "y")
        units = options.units or guess_units_bvh(pts)
        return Source(points=_with_units(pts, units), motion=motion)
    if fmt == "s4d":
        return _load_s4d(path)
    readers = {
        "dlc-csv": read_dlc_csv,
        "dlc-h5": read_dlc_h5,
        "sleap": read_sleap,
        "c3d": read_c3d,
        "table": read_marker_table,
    }
    if fmt not in readers:
        raise UnsupportedFormatError(f"unknown format {fmt!r}; one of {', '.join(FORMATS)}", path)
    from ..io.tracks import calibrate

    return Source(points=calibrate(readers[fmt](path, options), options.calibration, path))


def _load_s4d(path: str | Path) -> Source:
    """An S4D file rebuilt on its original body, so that every command that reads motions
    (info, detect, classify, analyze, batch) reads S4D too."""
    from ..encode.reconstruct import reconstruct
    from ..encode.targets import original_target
    from ..io.s4d import read_s4d

    nm = read_s4d(path)
    motion = reconstruct(nm, original_target(nm)).motion
    motion = Motion(motion.skeleton, motion.values, motion.frame_time, source=str(path))
    pts = motion.points(units=nm.units)
    return Source(points=replace(pts, format="s4d"), motion=motion)


def _with_units(pts: Points, units: str) -> Points:
    return replace(pts, units=units)
