"""The MOTION value table of a BVH file: vectorized, streamed, exact.

Two readers, both built on Arrow's CSV parser (``pyarrow.csv``: C++, correctly rounded floats, no
Python loop per frame; pandas already loads pyarrow, so it costs no start-up):

* the **fast path** streams the rest of the file in blocks of ``_BLOCK_BYTES`` (Arrow parses the
  blocks on its threads) straight into the preallocated table. The layout of the first row is
  sniffed first and given to the parser: space or tab between values, any number of blanks
  before the first value or after the last, LF, CRLF or CR line ends, blank lines. The blank
  columns this makes are declared of Arrow's null type, so a value in one is an error, not a
  value silently dropped. Memory stays near the size of the float64 table.
* the **careful path** takes over, from the same place, whenever the fast one refuses anything
  (rows laid out differently, runs of blanks, an error): chunks of whole lines of at most
  ``_CHUNK_BYTES`` are normalized (every run of blanks to one space, no blank at either end;
  newlines kept, so line numbers hold) and parsed, and a chunk that fails is read line by line
  to name the first bad line and what is wrong with it. A hostile line (say 2·10⁷ blanks after
  one value) shrinks as it is read, never growing the parser's memory.

Both paths parse every number with the same converter, so they give bit-identical values.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..core.errors import BVHSyntaxError

#: Bytes of MOTION text per block of the fast path (Arrow's unit of work and of memory).
_BLOCK_BYTES = 1 << 19
#: Bytes of MOTION text per chunk of the careful path (whole lines).
_CHUNK_BYTES = 8 << 20
#: How much of the MOTION text the layout sniffer looks at for the first row.
_SNIFF_BYTES = 1 << 20
#: A plain decimal number, as Arrow's converter accepts it (used only to name a bad value).
_NUMBER = re.compile(rb"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_BLANKS = bytes.maketrans(b"\t\r\v\f", b"    ")


def read_values(f, path: Path, header_end: int, n_frames: int, n_channels: int) -> np.ndarray:
    """The ``(n_frames, n_channels)`` table that follows the header; ``f`` is positioned at its
    first byte and ``header_end`` is the number of the last header line."""
    start = f.tell()
    out = np.empty((n_frames, n_channels), dtype=np.float64)
    if n_frames and _fast(path, start, out):
        return out
    f.seek(start)
    _careful(f, path, header_end, out)
    return out


# --------------------------------------------------------------------------- fast path


def _sniff(path: Path, start: int, n_channels: int):
    """(delimiter, blank columns before, blank columns after) of the first row, or None."""
    with open(path, "rb") as f:
        f.seek(start)
        sample = f.read(_SNIFF_BYTES)
    for line in sample.split(b"\n")[:-1]:  # whole lines only
        line = line.rstrip(b"\r")
        if not line:
            continue  # an empty line; the parser skips those too
        tab, space = b"\t" in line, b" " in line
        if tab and space:
            return None
        delim = b"\t" if tab else b" "
        fields = line.split(delim)
        lead = next((k for k, v in enumerate(fields) if v), len(fields))
        trail = next((k for k, v in enumerate(reversed(fields)) if v), len(fields))
        if len(fields) - lead - trail != n_channels or b"" in fields[lead : len(fields) - trail]:
            return None
        return delim.decode(), lead, trail
    return None


def _fast(path: Path, start: int, out: np.ndarray) -> bool:
    """Fill ``out`` in one streamed pass over the rest of the file, or return False."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    n_frames, n_channels = out.shape
    layout = _sniff(path, start, n_channels)
    if layout is None:
        return False
    delim, lead, trail = layout
    names = [f"f{k}" for k in range(lead + n_channels + trail)]
    types = {name: pa.null() for name in names}
    types.update({name: pa.float64() for name in names[lead : lead + n_channels]})
    filled = 0
    try:
        source = pa.OSFile(str(path))
        source.seek(start)
        reader = pacsv.open_csv(
            source,
            read_options=pacsv.ReadOptions(
                column_names=names, block_size=_BLOCK_BYTES, use_threads=True),
            parse_options=pacsv.ParseOptions(delimiter=delim, quote_char=False),
            convert_options=pacsv.ConvertOptions(
                column_types=types, null_values=[""], strings_can_be_null=False),
        )
        with source, reader:
            for batch in reader:
                m = batch.num_rows
                if filled + m > n_frames:
                    return False
                cols = batch.columns[lead : lead + n_channels]
                if any(c.null_count for c in cols):
                    return False
                block = out[filled : filled + m]
                for k, col in enumerate(cols):  # the float64 buffer as it is: Arrow's
                    # to_numpy would import pandas (its converter's set-up), ~0.8 s of start-up
                    block[:, k] = np.frombuffer(col.buffers()[1], np.float64, len(col),
                                                col.offset * 8)
                if not np.isfinite(block).all():
                    return False
                filled += m
    except (pa.ArrowException, OSError, UnicodeError, ValueError):
        return False
    return filled == n_frames


# --------------------------------------------------------------------------- careful path


def _normalized(data: bytes) -> bytes:
    """Every run of blanks (tabs, CR, spaces) to one space, none at a line's ends; newlines
    are kept, so line numbers hold."""
    data = data.translate(_BLANKS)
    while b"  " in data:
        data = data.replace(b"    ", b" ").replace(b"  ", b" ")
    return data.replace(b" \n", b"\n").replace(b"\n ", b"\n").strip(b" ")


def _careful(f, path: Path, header_end: int, out: np.ndarray) -> None:
    n_frames, n_channels = out.shape
    filled = 0
    line_no = header_end  # number of the last line consumed
    carry = b""
    while True:
        block = f.read(_CHUNK_BYTES)
        data = carry + block
        if block:
            cut = data.rfind(b"\n") + 1
            if cut == 0:  # no line ends yet: shrink the blanks of the partial line, keep reading
                carry = data.translate(_BLANKS)
                while b"  " in carry:
                    carry = carry.replace(b"    ", b" ").replace(b"  ", b" ")
                continue
            data, carry = data[:cut], data[cut:]
        if data.strip():
            rows = _parse_chunk(_normalized(data), data, path, line_no, n_channels)
            if filled + len(rows) > n_frames:
                extra_line = line_no + _line_of_row(data, n_frames - filled)
                raise BVHSyntaxError(
                    f"more frame rows than 'Frames: {n_frames}' declares", path, extra_line
                )
            out[filled : filled + len(rows)] = rows
            filled += len(rows)
        line_no += data.count(b"\n")
        if not block:
            break
    if filled != n_frames:
        raise BVHSyntaxError(
            f"'Frames: {n_frames}' but {filled} frame rows follow (truncated file?)",
            path,
            line_no,
        )


def _parse_chunk(clean: bytes, raw: bytes, path: Path, line_no: int, n_channels: int) -> np.ndarray:
    """Rows of a normalized chunk; on any problem, the first bad line of the raw chunk is named."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    try:
        table = pacsv.read_csv(
            pa.py_buffer(clean),
            read_options=pacsv.ReadOptions(
                column_names=[f"f{k}" for k in range(n_channels)], use_threads=False),
            parse_options=pacsv.ParseOptions(delimiter=" ", quote_char=False),
            convert_options=pacsv.ConvertOptions(
                column_types={f"f{k}": pa.float64() for k in range(n_channels)},
                null_values=[""], strings_can_be_null=False),
        )
        rows = np.empty((table.num_rows, n_channels))
        for k, col in enumerate(table.columns):
            if col.null_count:
                raise ValueError("empty field")
            rows[:, k] = col.to_numpy()
        if np.isfinite(rows).all():
            return rows
    except (pa.ArrowException, ValueError):
        pass
    _raise_row_error(raw, path, line_no, n_channels)


def _line_of_row(data: bytes, row: int) -> int:
    """1-based line (within ``data``) of the ``row``-th non-blank line (0-based)."""
    k = -1
    for i, raw in enumerate(data.split(b"\n"), start=1):
        if raw.strip():
            k += 1
            if k == row:
                return i
    return data.count(b"\n")


def _raise_row_error(data: bytes, path: Path, line_no: int, n_channels: int):
    """Slow path, only on bad input: find the first bad row and say what is wrong with it."""
    for i, raw in enumerate(data.split(b"\n"), start=1):
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError:
            raise BVHSyntaxError("not UTF-8 text in the frame data", path, line_no + i) from None
        fields = raw.split()
        if not fields:
            continue
        if len(fields) != n_channels:
            raise BVHSyntaxError(
                f"frame row has {len(fields)} values, the hierarchy declares {n_channels} channels",
                path,
                line_no + i,
            )
        for col, tok in enumerate(fields, start=1):
            text = tok[:20].decode("utf-8", "replace")
            if tok.lower().lstrip(b"+-") in (b"nan", b"inf", b"infinity"):
                raise BVHSyntaxError(f"value {col} is {text!r} (not finite)", path, line_no + i)
            if not _NUMBER.fullmatch(tok):
                raise BVHSyntaxError(f"value {col} {text!r} is not a number", path, line_no + i)
            if not math.isfinite(float(tok)):
                raise BVHSyntaxError(f"value {col} is {text!r} (not finite)", path, line_no + i)
    raise BVHSyntaxError("unreadable frame data", path, line_no + 1)
