"""SLEAP files (``.slp``, analysis ``.h5``) into `Points`, through the optional ``sleap-io``.

sleap-io parses the file in a forked child with a deadline (`io.isolated`): a damaged file on
which it never returns (found by `benchmarks/fuzz.py`) is a one-line error, not a hang. The
child sends back only arrays and names; the HDF5 links are checked there first (nothing may
point into another file).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.errors import TrackFormatError, UnsupportedFormatError
from ..core.points import Points
from .isolated import first_line, read_isolated
from .tracks import FALLBACK_FPS, TrackOptions, point_names


def read_sleap(path: str | Path, options: TrackOptions = TrackOptions()) -> Points:
    """A SLEAP ``.slp`` (or analysis ``.h5``) file; ``options.individual`` picks a track."""
    path = Path(path)
    try:  # here, with what load_file imports on its first call (video backends, remote
        # files: ~2 s), so that no child pays for it again
        import sleap_io  # noqa: F401
        import sleap_io.io.main  # noqa: F401
        import sleap_io.io.slp  # noqa: F401
        import sleap_io.io.video_reading  # noqa: F401
    except ImportError:
        raise UnsupportedFormatError(
            "reading SLEAP files needs the optional extra: pip install 'mkmquad[sleap]'", path
        ) from None
    got = read_isolated(lambda p: _extract(p, options.max_frames), path, "SLEAP")
    arr, names = got["array"], got["tracks"]
    if arr.ndim != 4 or arr.shape[1] == 0:
        raise TrackFormatError("the SLEAP file holds no tracked instances", path)
    track = 0
    if options.individual is not None:
        if options.individual not in names:
            raise TrackFormatError(f"no track {options.individual!r}; the file has "
                                   f"{', '.join(names) or 'no named tracks'}", path)
        track = names.index(options.individual)
    animal = ({"individuals": names, "individual": names[track],
               "individual_source": "option" if options.individual else "default"}
              if len(names) > 1 or options.individual else {})
    pos = arr[:, track, :, :2].astype(float)
    conf = arr[:, track, :, 2].astype(float)
    conf[~np.isfinite(conf)] = 0.0
    pos[conf < options.min_likelihood] = np.nan
    pos[~np.isfinite(pos).all(axis=-1)] = np.nan  # a damaged file's infinities: missing
    fps = options.fps or got["fps"]
    return Points(
        names=point_names(got["nodes"], path),
        positions=pos,
        fps=float(fps) if fps else FALLBACK_FPS,
        up_axis=options.up_axis or "-y",
        units=options.units or "px",
        confidence=conf,
        source=str(path),
        format="sleap",
        meta={"fps_source": ("option" if options.fps else "file") if fps else "assumed",
              **animal},
    )


def _extract(path: Path, max_frames: int) -> dict:
    """In the child: the labels as (frames, tracks, nodes, 3) x, y, score; track and node
    names; the first video's rate. A file whose frame numbers reach past ``max_frames``
    (``--max-frames``) is refused before the array is made."""
    import sleap_io

    from .hdf5 import open_h5, refuse_external

    h5 = open_h5(path)
    try:
        refuse_external(h5, path)
    finally:
        h5.close()
    try:
        labels = sleap_io.load_file(str(path))
    except Exception as e:  # sleap-io raises many types; all mean "not readable"
        raise TrackFormatError(f"unreadable SLEAP file: {first_line(e)}", path) from None
    frames = 1 + max((int(lf.frame_idx) for lf in labels.labeled_frames), default=-1)
    if frames > max_frames:
        raise TrackFormatError(f"the SLEAP file declares {frames} frames, over the limit of "
                               f"{max_frames} (raise it with --max-frames)", path)
    try:  # a damaged file can declare absurd sizes
        arr = labels.numpy(return_confidence=True)
    except MemoryError:
        raise TrackFormatError("the SLEAP file declares more frames or tracks than fit in "
                               "memory (damaged?)", path) from None
    except Exception as e:  # sleap-io raises many types for inconsistent labels
        raise TrackFormatError(f"unreadable SLEAP labels: {first_line(e)}", path) from None
    fps = getattr(labels.videos[0], "fps", None) if labels.videos else None
    return {"array": np.asarray(arr), "tracks": [str(t.name) for t in labels.tracks],
            "nodes": [str(n.name) for n in labels.skeleton.nodes],
            "fps": float(fps) if fps else None}
