"""BVH reader and writer.

The hierarchy is parsed token by token with line numbers (no recursion, so deep nesting cannot
overflow the stack); the MOTION block is parsed in chunks of whole lines, so memory
stays near the size of the value table and no Python loop runs per frame: pandas' C tokenizer
reads each chunk, and only a chunk that fails is normalized or examined line by line. Errors name the file,
the line and the problem.

Conventions as files in the wild use them: any subset and order of the six channels per joint,
``End Site`` in any case, tabs, CRLF, blank lines, names with colons or spaces. Position channels
*replace* their joint's OFFSET component (for the root they are its position).
"""

from __future__ import annotations

import io
import math
import os
import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.errors import BVHSyntaxError
from ..core.motion import Motion
from ..core.skeleton import CHANNEL_NAMES, Skeleton
from .atomic import atomic_write

_CANONICAL_CHANNEL = {c.lower(): c for c in CHANNEL_NAMES}
_TOKEN = re.compile(r"[{}]|[^\s{}]+")
_FRAMES = re.compile(r"^\s*frames\s*:?\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME = re.compile(r"^\s*frame\s+time\s*:?\s*(\S*)\s*$", re.IGNORECASE)
#: Bytes of MOTION text handed to the numeric reader at once (whole lines), when the file
#: needs the careful path; the fast path reads this many rows at a time.
_CHUNK_BYTES = 8 << 20
_ROWS_PER_BLOCK = 32768


def read_bvh(path: str | Path) -> Motion:
    """Read a BVH file into a `Motion`. Raises `BVHSyntaxError` naming file, line and problem."""
    path = Path(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise BVHSyntaxError(f"cannot open: {e.strerror}", path) from None
    with f:
        size = os.fstat(f.fileno()).st_size
        skeleton, line_no = _read_hierarchy(f, path)
        n_frames, frame_time, line_no = _read_motion_header(f, path, line_no)
        remaining = size - f.tell()
        values = _read_values(f, path, line_no, n_frames, skeleton.n_channels, remaining)
    return Motion(skeleton=skeleton, values=values, frame_time=frame_time, source=str(path))


# --------------------------------------------------------------------------- hierarchy


def _lines(f, path: Path, first_line: int = 1):
    """Yield (line number, text) of the header; stops after the MOTION keyword's line."""
    no = first_line - 1
    for raw in iter(f.readline, b""):
        no += 1
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise BVHSyntaxError("not UTF-8 text (is this a BVH file?)", path, no) from None
        if "\x00" in text:
            raise BVHSyntaxError("binary data (NUL byte) in the hierarchy", path, no)
        if no == 1:
            text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark some editors add
        yield no, text


class _Tokens:
    """Tokens of the hierarchy with their line numbers; ends at the MOTION keyword."""

    def __init__(self, f, path: Path):
        self.path = path
        self._lines = _lines(f, path)
        self._buf: list[tuple[int, str, bool]] = []  # (line, token, last on its line)
        self.line = 0
        self.motion_line: int | None = None

    def _fill(self) -> bool:
        while not self._buf:
            try:
                no, text = next(self._lines)
            except StopIteration:
                return False
            toks = _TOKEN.findall(text)
            if toks and toks[0].upper() == "MOTION" and len(toks) == 1:
                self.motion_line = no
                self.line = no
                return False
            self._buf = [(no, t, k == len(toks) - 1) for k, t in enumerate(toks)]
        return True

    def peek(self) -> str | None:
        return self._buf[0][1] if self._fill() else None

    def next(self, what: str) -> str:
        if not self._fill():
            where = "MOTION" if self.motion_line else "end of file"
            raise self.error(f"expected {what}, found {where}")
        self.line, tok, _ = self._buf.pop(0)
        return tok

    def rest_of_line(self, what: str) -> str:
        """The remaining tokens of the current line up to a brace (a name with spaces)."""
        if not self._fill() or self._buf[0][0] != self.line or self._buf[0][1] in "{}":
            raise self.error(f"expected {what}")
        parts = []
        while self._buf and self._buf[0][0] == self.line and self._buf[0][1] not in "{}":
            parts.append(self._buf.pop(0)[1])
        return " ".join(parts)

    def number(self, what: str) -> float:
        tok = self.next(what)
        try:
            v = float(tok)
        except ValueError:
            raise self.error(f"{what}: {tok!r} is not a number") from None
        if not math.isfinite(v):
            raise self.error(f"{what}: {tok!r} is not finite")
        return v

    def error(self, message: str) -> BVHSyntaxError:
        return BVHSyntaxError(message, self.path, self.line or None)


def _read_hierarchy(f, path: Path) -> tuple[Skeleton, int]:
    tk = _Tokens(f, path)
    first = tk.peek()
    if first is None or first.upper() != "HIERARCHY":
        raise BVHSyntaxError("missing HIERARCHY keyword at the start", path, tk.line or 1)
    tk.next("HIERARCHY")
    kw = tk.next("ROOT")
    if kw.upper() != "ROOT":
        raise tk.error(f"expected ROOT, found {kw!r}")

    names: list[str] = []
    parents: list[int] = []
    offsets: list[tuple[float, float, float]] = []
    channels: list[tuple[str, ...]] = []
    end_site: list[bool] = []
    seen: dict[str, int] = {}

    def add(name: str, parent: int, is_end: bool) -> int:
        if name in seen:
            raise tk.error(f"duplicate joint name {name!r} (first at line {seen[name]})")
        seen[name] = tk.line
        names.append(name)
        parents.append(parent)
        offsets.append((0.0, 0.0, 0.0))
        channels.append(())
        end_site.append(is_end)
        return len(names) - 1

    # Stack of open blocks: (point index, is end site, line of its opening brace).
    stack: list[tuple[int, bool, int]] = []
    current = add(tk.rest_of_line("a ROOT name"), -1, False)
    _expect_open(tk)
    stack.append((current, False, tk.line))
    while stack:
        tok = tk.next("'}' or a joint keyword (unbalanced braces?)")
        up = tok.upper()
        node, is_end, _ = stack[-1]
        if tok == "}":
            stack.pop()
        elif up == "OFFSET":
            offsets[node] = (
                tk.number("OFFSET x"),
                tk.number("OFFSET y"),
                tk.number("OFFSET z"),
            )
        elif up == "CHANNELS":
            if is_end:
                raise tk.error("an End Site has no CHANNELS")
            channels[node] = _read_channels(tk)
        elif up == "JOINT":
            if is_end:
                raise tk.error("an End Site cannot have children")
            child = add(tk.rest_of_line("a JOINT name"), node, False)
            _expect_open(tk)
            stack.append((child, False, tk.line))
        elif up == "END":
            site = tk.next("'Site' after 'End'")
            if site.upper() != "SITE":
                raise tk.error(f"expected 'End Site', found 'End {site}'")
            if is_end:
                raise tk.error("an End Site cannot have children")
            base = f"{names[node]}_end"
            name, k = base, 1
            while name in seen:
                name, k = f"{base}{k}", k + 1
            child = add(name, node, True)
            _expect_open(tk)
            stack.append((child, True, tk.line))
        elif up == "ROOT":
            raise tk.error("a ROOT inside another joint (unbalanced braces?)")
        else:
            raise tk.error(f"unexpected {tok!r} in the hierarchy")
    nxt = tk.peek()
    if nxt is not None:
        if nxt.upper() == "ROOT":
            tk.next("ROOT")
            raise tk.error(
                "a second ROOT: files with several skeletons are not supported; "
                "split them into one file per ROOT"
            )
        tk.next("MOTION")
        raise tk.error(f"expected MOTION after the hierarchy, found {nxt!r} (unbalanced braces?)")
    if tk.motion_line is None:
        raise BVHSyntaxError("missing MOTION section", path, tk.line or None)
    skeleton = Skeleton(
        names=tuple(names),
        parents=np.array(parents, dtype=np.int64),
        offsets=np.array(offsets, dtype=np.float64).reshape(-1, 3),
        channels=tuple(channels),
        is_end_site=np.array(end_site, dtype=bool),
    )
    return skeleton, tk.motion_line


def _expect_open(tk: _Tokens) -> None:
    tok = tk.next("'{'")
    if tok != "{":
        raise tk.error(f"expected '{{', found {tok!r}")


def _read_channels(tk: _Tokens) -> tuple[str, ...]:
    count_tok = tk.next("the channel count")
    try:
        count = int(count_tok)
    except ValueError:
        raise tk.error(f"CHANNELS count {count_tok!r} is not an integer") from None
    if not 0 <= count <= 6:
        raise tk.error(f"CHANNELS count {count} is outside 0..6")
    chans = []
    for _ in range(count):
        tok = tk.next(f"{count} channel names")
        canon = _CANONICAL_CHANNEL.get(tok.lower())
        if canon is None:
            raise tk.error(f"unknown channel {tok!r} (expected one of {', '.join(CHANNEL_NAMES)})")
        if canon in chans:
            raise tk.error(f"channel {canon} listed twice")
        chans.append(canon)
    return tuple(chans)


# --------------------------------------------------------------------------- motion


def _read_motion_header(f, path: Path, motion_line: int) -> tuple[int, float, int]:
    lines = _lines(f, path, motion_line + 1)
    no, text = _next_nonblank(lines, path, "Frames:", motion_line)
    m = _FRAMES.match(text)
    if not m:
        raise BVHSyntaxError(f"expected 'Frames: N', found {text.strip()[:40]!r}", path, no)
    try:
        n_frames = int(m.group(1))
    except ValueError:
        raise BVHSyntaxError(f"frame count {m.group(1)!r} is not an integer", path, no) from None
    if n_frames < 0:
        raise BVHSyntaxError(f"frame count {n_frames} is negative", path, no)
    no, text = _next_nonblank(lines, path, "Frame Time:", no)
    m = _FRAME_TIME.match(text)
    if not m:
        raise BVHSyntaxError(f"expected 'Frame Time: T', found {text.strip()[:40]!r}", path, no)
    try:
        frame_time = float(m.group(1))
    except ValueError:
        raise BVHSyntaxError(f"frame time {m.group(1)!r} is not a number", path, no) from None
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise BVHSyntaxError(f"frame time {m.group(1)} must be a positive number", path, no)
    return n_frames, frame_time, no


def _next_nonblank(lines, path: Path, what: str, last: int) -> tuple[int, str]:
    for no, text in lines:
        if text.strip():
            return no, text
    raise BVHSyntaxError(f"file ends before '{what}'", path, last)


def _read_values(
    f, path: Path, header_end: int, n_frames: int, n_channels: int, remaining_bytes: int
) -> np.ndarray:
    """Parse the frame rows after the header, vectorized, in chunks of whole lines."""
    if n_channels == 0:
        if n_frames:
            raise BVHSyntaxError("the hierarchy declares no channels but has frames", path)
        return np.zeros((0, 0))
    # Each value takes at least two bytes ("0 "), so the file cannot hold more rows than this:
    # refuse a hostile frame count before allocating anything for it.
    capacity = remaining_bytes // (2 * n_channels) + 1
    if n_frames > capacity:
        raise BVHSyntaxError(
            f"'Frames: {n_frames}' but the rest of the file can hold at most {capacity} frames "
            "(truncated file?)",
            path,
            header_end - 1,
        )
    fast = _read_all(f, n_frames, n_channels)
    if fast is not None:
        return fast
    out = np.empty((n_frames, n_channels), dtype=np.float64)
    filled = 0
    line_no = header_end  # number of the last line consumed
    carry = b""
    while True:
        block = f.read(_CHUNK_BYTES)
        data = carry + block
        if not block:
            carry = b""
        else:
            cut = data.rfind(b"\n") + 1
            if cut == 0:  # a single line longer than the chunk: keep reading
                carry = data
                continue
            data, carry = data[:cut], data[cut:]
        if data and not data.isspace():
            rows = _parse_rows(data, path, line_no, n_channels)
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
    return out


_SPACES = bytes.maketrans(b"\t\r\v\f", b"    ")


def _single_spaced(data: bytes) -> bytes:
    """Fold tabs, CR, runs of spaces and leading/trailing blanks to single spaces.

    Newlines are never touched, so line numbers hold.
    """
    data = data.translate(_SPACES)
    while b"  " in data:
        data = data.replace(b"  ", b" ")
    data = data.replace(b" \n", b"\n").replace(b"\n ", b"\n")
    return data[1:] if data[:1] == b" " else data


def _read_table(data: bytes) -> np.ndarray:
    """pandas' C tokenizer with one space as the delimiter: the fastest exact float reader."""
    table = pd.read_csv(
        io.BytesIO(data), sep=" ", header=None, dtype=np.float64, na_filter=False,
        engine="c", skip_blank_lines=True,
    )
    return table.to_numpy()


def _read_all(f, n_frames: int, n_channels: int) -> np.ndarray | None:
    """The common case in one pass of pandas' C reader over the rest of the file: single-spaced
    finite rows of the right width and count, taken in blocks of rows so that memory stays near
    the size of the table. Anything else returns None, and the chunked reader (which normalizes
    blanks and names the bad line) takes over from the same place."""
    start = f.tell()
    out = np.empty((n_frames, n_channels), dtype=np.float64)
    filled = 0
    try:
        reader = pd.read_csv(f, sep=" ", header=None, dtype=np.float64, na_filter=False,
                             engine="c", skip_blank_lines=True, chunksize=_ROWS_PER_BLOCK)
        with reader:
            for block in reader:
                rows = block.to_numpy()
                if (rows.shape[1] != n_channels or filled + len(rows) > n_frames
                        or not np.isfinite(rows).all()):
                    raise ValueError("not the common case")
                out[filled:filled + len(rows)] = rows
                filled += len(rows)
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError):
        filled = -1
    if filled != n_frames:
        f.seek(start)
        return None
    return out


def _parse_rows(data: bytes, path: Path, line_no: int, n_channels: int) -> np.ndarray:
    # The single-space reader is the fastest C path; it either parses a row exactly or fails
    # (an empty field, a tab inside a field), and only then is the chunk normalized and retried.
    rows = None
    try:
        rows = _read_table(data)
    except ValueError:
        try:
            rows = _read_table(_single_spaced(data))
        except ValueError:
            pass
    if rows is None or rows.shape[1] != n_channels or not np.isfinite(rows).all():
        _raise_row_error(data, path, line_no, n_channels)
    return rows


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
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise BVHSyntaxError("not UTF-8 text in the frame data", path, line_no + i) from None
        fields = text.split()
        if not fields:
            continue
        if len(fields) != n_channels:
            raise BVHSyntaxError(
                f"frame row has {len(fields)} values, the hierarchy declares {n_channels} channels",
                path,
                line_no + i,
            )
        for col, tok in enumerate(fields, start=1):
            try:
                v = float(tok)
            except ValueError:
                raise BVHSyntaxError(
                    f"value {col} {tok[:20]!r} is not a number", path, line_no + i
                ) from None
            if not math.isfinite(v):
                raise BVHSyntaxError(f"value {col} is {tok!r} (not finite)", path, line_no + i)
    raise BVHSyntaxError("unreadable frame data", path, line_no + 1)


# --------------------------------------------------------------------------- writer


def bvh_text_header(skeleton: Skeleton) -> str:
    """The HIERARCHY section of a skeleton, as BVH text."""
    out = ["HIERARCHY"]
    close: list[int] = []  # depths waiting for their closing brace

    def fmt(v: float) -> str:
        return repr(float(v))

    for i, name in enumerate(skeleton.names):
        d = int(skeleton.depth[i])
        while close and close[-1] >= d:
            out.append("  " * close.pop() + "}")
        pad = "  " * d
        if skeleton.parents[i] < 0:
            out.append(f"ROOT {name}")
        elif skeleton.is_end_site[i]:
            out.append(f"{pad}End Site")
        else:
            out.append(f"{pad}JOINT {name}")
        out.append(pad + "{")
        out.append(f"{pad}  OFFSET " + " ".join(fmt(v) for v in skeleton.offsets[i]))
        if not skeleton.is_end_site[i]:
            ch = skeleton.channels[i]
            out.append(f"{pad}  CHANNELS {len(ch)}" + "".join(" " + c for c in ch))
        close.append(d)
    while close:
        out.append("  " * close.pop() + "}")
    return "\n".join(out) + "\n"


def write_bvh(motion: Motion, path: str | Path) -> None:
    """Write a BVH that reads back to the same skeleton and bit-identical values.

    Floats are written in their shortest round-trip form (``repr``), so nothing is lost; the file
    appears whole or not at all (temp file, then rename).
    """
    header = bvh_text_header(motion.skeleton)
    with atomic_write(path, "w", newline="\n") as out:
        out.write(header)
        out.write("MOTION\n")
        out.write(f"Frames: {motion.n_frames}\n")
        out.write(f"Frame Time: {motion.frame_time!r}\n")
        _write_rows(out, motion.values)


def _write_rows(out, values: np.ndarray, chunk: int = 4096) -> None:
    # repr() of every float is the shortest exact form; numpy's str of a float64 is the same
    # (Dragon4 shortest), and doing it per row in chunks keeps memory flat.
    for start in range(0, len(values), chunk):
        block = values[start : start + chunk]
        lines = [" ".join(map(repr, row)) for row in block.tolist()]
        out.write("\n".join(lines) + "\n")
