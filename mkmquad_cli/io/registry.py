"""One entry point for every input: the format is inferred from the file, as `movement` does."""

from __future__ import annotations

from pathlib import Path

from ..core.errors import MkmquadError, UnsupportedFormatError
from ..core.points import Points

FORMATS = ("bvh", "s4d", "dlc-csv", "dlc-h5", "sleap", "c3d", "movement", "table")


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
    if ext == ".nc":
        return "movement"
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
        ".c3d, movement .nc and marker tables (.csv/.tsv/.txt)",
        path,
    )


def _is_sleap_h5(path: Path) -> bool:
    """SLEAP analysis files store a 'tracks' dataset; DeepLabCut H5 files are pandas tables.
    Sniffed with h5py by link names only: PyTables would unpickle the root's attributes."""
    from .hdf5 import is_sleap_h5

    return is_sleap_h5(path)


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
