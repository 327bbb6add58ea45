"""Support phases as a table: one row per support, ``limb, start_frame, end_frame, start_s,
end_s`` (half-open frame intervals; ``start_s``/``end_s`` are those frames in seconds) and, where
the detector gave them, ``touchdown_s, lift_off_s``: the support's touchdown and lift-off in
continuous time (sub-frame, the same values as `detect --json`; blank where the support runs
into the clip's edge, which is no event). `detect -o` writes it; `classify` reads it (with the
event columns when they are there, so that classifying the table gives what classifying the
file gives; without them the frames are the events), so a footfall table from another tool
(hand-labelled, a pressure walkway) can be classified directly."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..core.errors import TrackFormatError
from ..core.limbs import LIMBS
from .atomic import atomic_write
from .csv_safe import write_rows

if TYPE_CHECKING:
    import pandas as pd

COLUMNS = ("limb", "start_frame", "end_frame", "start_s", "end_s")
EVENT_COLUMNS = ("touchdown_s", "lift_off_s")

#: Per limb, each support's continuous touchdown and lift-off in frames (NaN: none).
Events = dict[str, tuple[np.ndarray, np.ndarray]]


def support_rows(intervals: dict[str, list[tuple[int, int]]], fps: float,
                 events: Events | None = None) -> tuple[list[str], list[tuple]]:
    """The support table's column names and rows (tuples), without pandas."""
    rows = [(k, a, b, a / fps, b / fps) for k in LIMBS for a, b in intervals.get(k, [])]
    if events is None:
        return list(COLUMNS), rows
    cols = []
    for j in range(len(EVENT_COLUMNS)):
        t = [np.asarray(events[k][j], float) if k in events else
             np.full(len(intervals.get(k, [])), np.nan) for k in LIMBS]
        vals = np.concatenate(t) if t else np.zeros(0)
        if len(vals) != len(rows):
            raise ValueError("one touchdown and one lift-off per support are needed")
        cols.append(np.round(vals / fps, 6).tolist())
    return [*COLUMNS, *EVENT_COLUMNS], [(*r, *e) for r, *e in zip(rows, *cols, strict=True)]


def support_frame(intervals: dict[str, list[tuple[int, int]]], fps: float,
                  events: Events | None = None) -> pd.DataFrame:
    import pandas as pd

    columns, rows = support_rows(intervals, fps, events)
    return pd.DataFrame(rows, columns=columns)


def write_support_table(intervals: dict[str, list[tuple[int, int]]], fps: float,
                        path: str | Path, individual: str | None = None,
                        events: Events | None = None) -> None:
    """The table and ``<name>.units.json`` beside it; with ``individual`` (one animal of a
    multi-animal file) a first column names it, the key a movement dataset's ``individuals``
    joins on (with the times); with ``events`` the continuous touchdown and lift-off columns
    (seconds; blank where NaN)."""
    columns, rows = support_rows(intervals, fps, events)
    if individual is not None:
        columns, rows = ["individual", *columns], [(individual, *r) for r in rows]
    with atomic_write(path, "w", newline="") as f:
        write_rows(f, columns, rows)
    from .stride_table import write_units

    write_units(path, {c: "frame" if c.endswith("_frame") else "s" if c.endswith("_s") else ""
                       for c in columns}, fps=fps)


def read_support_table(path: str | Path) -> tuple[dict[str, list[tuple[int, int]]], float | None]:
    """Intervals per limb and the frame rate implied by the table (None if it has no times)."""
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError, UnicodeDecodeError) as e:
        raise TrackFormatError(f"unreadable support table: {str(e).splitlines()[0]}", path) from None
    missing = [c for c in ("limb", "start_frame", "end_frame") if c not in df.columns]
    if missing:
        raise TrackFormatError(f"support table lacks column(s) {', '.join(missing)}", path, 1)
    out: dict[str, list[tuple[int, int]]] = {k: [] for k in LIMBS}
    for i, row in enumerate(df.itertuples(index=False), start=2):
        limb = str(row.limb).strip()
        if limb not in out:
            raise TrackFormatError(f"limb {limb!r} is not one of {', '.join(LIMBS)}", path, i)
        try:
            a, b = int(row.start_frame), int(row.end_frame)
        except (TypeError, ValueError):
            raise TrackFormatError("start_frame and end_frame must be integers", path, i) from None
        if not 0 <= a < b:
            raise TrackFormatError(f"interval [{a}, {b}) is empty or negative", path, i)
        out[limb].append((a, b))
    for k in LIMBS:
        out[k].sort()
    fps = None
    if "start_s" in df.columns and len(df):
        frames = df["end_frame"] - df["start_frame"]
        secs = df["end_s"] - df["start_s"]
        ok = secs > 0
        if ok.any():
            fps = float((frames[ok] / secs[ok]).median())
    return out, fps


def read_support_events(path: str | Path, fps: float) -> Events | None:
    """The table's continuous touchdown and lift-off per limb, in frames at ``fps``, in the
    order of `read_support_table`'s intervals (NaN where blank); None when the table has no
    event columns (a footfall table from another tool: its frames are the events)."""
    import pandas as pd

    df = pd.read_csv(Path(path))
    if not all(c in df.columns for c in EVENT_COLUMNS):
        return None
    out: Events = {}
    for k in LIMBS:
        rows = df[df["limb"].astype(str).str.strip() == k]
        order = np.lexsort((rows["end_frame"].to_numpy(), rows["start_frame"].to_numpy()))
        out[k] = tuple(pd.to_numeric(rows[c], errors="coerce").to_numpy(float)[order] * fps
                       for c in EVENT_COLUMNS)
    return out


def looks_like_support_table(path: str | Path) -> bool:
    """A CSV whose header names limb, start_frame and end_frame."""
    path = Path(path)
    if path.suffix.lower() not in (".csv", ".tsv", ".txt"):
        return False
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = f.readline().lower()
    except OSError:
        return False
    return all(c in head for c in ("limb", "start_frame", "end_frame"))
