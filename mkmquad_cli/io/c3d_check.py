"""A C3D file's layout checked before it is handed to ``ezc3d``.

ezc3d, a C++ parser, loops forever on some truncated files (a file cut a few bytes into its
parameter section never returns: found by the fuzz harness, `tests/fuzzcases.py`). The 512-byte
header says where the parameter section starts and the section's first block says how many
blocks it takes: a file shorter than that, or whose header is not C3D's, is refused here with a
clean error instead.
"""

from __future__ import annotations

from pathlib import Path

from ..core.errors import TrackFormatError

BLOCK = 512
#: The C3D parser's deadline: this many seconds, plus one per MB of file.
C3D_SECONDS = 5.0
PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}


def check_c3d_layout(path: Path) -> None:
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            header = f.read(BLOCK)
            first = header[0] if header else 0
            if len(header) < BLOCK or header[1] != 0x50 or first < 2:
                raise TrackFormatError("not a C3D file (its 512-byte header lacks the C3D key "
                                       "0x50 or a parameter block number)", path)
            f.seek((first - 1) * BLOCK)
            params = f.read(4)
    except OSError as e:
        raise TrackFormatError(f"cannot read: {e.strerror}", path) from None
    if len(params) < 4:
        raise TrackFormatError(f"C3D file truncated: its parameter section starts at byte "
                               f"{(first - 1) * BLOCK}, past its end ({size} bytes)", path)
    blocks, processor = params[2], params[3]
    if processor not in PROCESSORS:
        raise TrackFormatError(f"C3D parameter section: processor type {processor} is not "
                               "84, 85 or 86", path)
    end = (first - 1 + max(blocks, 1)) * BLOCK
    if size < end:
        raise TrackFormatError(f"C3D file truncated: {size} bytes, its parameter section "
                               f"({max(blocks, 1)} blocks) ends at byte {end}", path)


def read_c3d_isolated(path: Path, seconds: float | None = None) -> dict:
    """What mkmquad needs of a C3D file, read by ezc3d in a forked child: a file that makes the
    C++ parser loop (flipped bytes in the parameter section do) or crash costs a clean error,
    not the process. Returns points (4, markers, frames), labels, residuals or None, rate, units."""
    import os
    import pickle
    import select
    import signal
    import time

    seconds = seconds or C3D_SECONDS + path.stat().st_size / 1e6
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: parse, send, leave without running the parent's cleanup
        os.close(read_end)
        try:
            result = _extract(path)
        except BaseException as e:  # ezc3d raises RuntimeError/OSError for malformed files
            text = str(e).strip().splitlines()
            result = {"error": text[0][:200] if text else type(e).__name__}
        try:
            with os.fdopen(write_end, "wb") as f:
                pickle.dump(result, f, protocol=pickle.HIGHEST_PROTOCOL)
        finally:
            os._exit(0)
    os.close(write_end)
    chunks, deadline = [], time.monotonic() + seconds
    with os.fdopen(read_end, "rb") as f:
        while True:
            left = deadline - time.monotonic()
            ready = select.select([f], [], [], max(left, 0))[0] if left > 0 else []
            if not ready:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                raise TrackFormatError(f"the C3D parser did not finish in {seconds:.0f} s "
                                       "(a damaged file?)", path)
            block = os.read(f.fileno(), 1 << 20)
            if not block:
                break
            chunks.append(block)
    _, status = os.waitpid(pid, 0)
    if not chunks:
        sig = os.WTERMSIG(status) if os.WIFSIGNALED(status) else None
        name = signal.Signals(sig).name if sig else f"status {os.WEXITSTATUS(status)}"
        raise TrackFormatError(f"the C3D parser crashed reading this file ({name})", path)
    result = pickle.loads(b"".join(chunks))  # our own child's pickle, never the file's
    if "error" in result:
        raise TrackFormatError(f"unreadable C3D file: {result['error']}", path)
    return result


def _extract(path: Path) -> dict:
    import ezc3d
    import numpy as np

    c = ezc3d.c3d(str(path))
    point = c["parameters"]["POINT"]
    try:
        units = str(point["UNITS"]["value"][0])
    except (KeyError, IndexError):
        units = "unknown"
    meta = c["data"].get("meta_points") if hasattr(c["data"], "get") else None
    return {"points": np.asarray(c["data"]["points"], dtype=float),
            "labels": tuple(str(x) for x in point["LABELS"]["value"]),
            "residuals": None if meta is None else np.asarray(meta["residuals"][0], float),
            "rate": float(point["RATE"]["value"][0]), "units": units}
