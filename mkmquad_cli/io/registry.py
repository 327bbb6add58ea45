"""One entry point for every input: the format is inferred from the file, as `movement` does."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import MkmquadError, UnsupportedFormatError
from ..motion import Motion
from ..points import Points
from .bvh import read_bvh
from .tracks import TrackOptions, read_c3d, read_dlc_csv, read_dlc_h5, read_marker_table, read_sleap

FORMATS = ("bvh", "s4d", "dlc-csv", "dlc-h5", "sleap", "c3d", "table")


@dataclass(frozen=True)
class Source:
    """What was read: the points always, the motion (skeleton + channels) for a BVH."""

    points: Points
    motion: Motion | None = None

    @property
    def format(self) -> str:
        return self.points.format


def detect_format(path: str | Path) -> str:
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".bvh":
        return "bvh"
    if ext == ".slp":
        return "sleap"
    if ext == ".c3d":
        return "c3d"
    if ext == ".s4d":
        return "s4d"
    if ext in (".h5", ".hdf5", ".hdf"):
        return "sleap" if _is_sleap_h5(path) else "dlc-h5"
    try:
        with open(path, "rb") as f:
            head = f.read(64).lstrip(b"\xef\xbb\xbf").lower()
    except OSError as e:
        raise MkmquadError(f"cannot open: {e.strerror}", path) from None
    if head.startswith(b"hierarchy"):
        return "bvh"
    if head.startswith(b"\x89s4d"):  # lowered above
        return "s4d"
    if head.startswith(b"scorer"):
        return "dlc-csv"
    if ext in (".csv", ".tsv", ".txt", ".dat", ""):
        return "table"
    raise UnsupportedFormatError(
        f"unknown file type {ext!r}: mkmquad reads .bvh, DeepLabCut .csv/.h5, SLEAP .slp/.h5, "
        ".c3d and marker tables (.csv/.tsv/.txt)",
        path,
    )


def _is_sleap_h5(path: Path) -> bool:
    """SLEAP analysis files store a 'tracks' dataset; DeepLabCut H5 files are pandas tables."""
    try:
        import tables
    except ImportError:
        return False
    try:
        with tables.open_file(str(path), "r") as h5:
            return "/tracks" in h5 and "/node_names" in h5
    except Exception:  # not HDF5 at all: let the DLC reader give the error
        return False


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
    from .tracks import calibrate

    return Source(points=calibrate(readers[fmt](path, options), options.calibration, path))


def _load_s4d(path: str | Path) -> Source:
    """An S4D file rebuilt on its original body, so that every command that reads motions
    (info, detect, classify, analyze, batch) reads S4D too."""
    from ..encode import original_target
    from ..reconstruct import reconstruct
    from .s4d import read_s4d

    nm = read_s4d(path)
    motion = reconstruct(nm, original_target(nm)).motion
    motion = Motion(motion.skeleton, motion.values, motion.frame_time, source=str(path))
    pts = motion.points(units=nm.units)
    return Source(points=replace(pts, format="s4d"), motion=motion)


def _with_units(pts: Points, units: str) -> Points:
    return replace(pts, units=units)


def guess_units_bvh(points: Points) -> str:
    """Centimetres, metres or millimetres, from the body height (animals 3 cm to 4 m tall)."""
    import numpy as np

    h = points.heights()[:: max(1, points.n_frames // 500)]
    if h.size == 0:
        return "unknown"
    span = float(np.nanmedian(np.nanmax(h, axis=1) - np.nanmin(h, axis=1)))
    if not np.isfinite(span) or span <= 0:
        return "unknown"
    if span < 4:
        return "m"
    if span < 400:
        return "cm"
    return "mm"
