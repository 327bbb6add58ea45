"""Native parsers run in a forked child with a deadline.

Two optional readers hand a file to code mkmquad cannot bound: ``ezc3d`` (C++) loops forever on
some damaged C3D files, and ``sleap-io`` (h5py, HDF5's C library) never returns on some damaged
SLEAP files (both found by `benchmarks/fuzz.py`). A parser that loops, crashes (SIGSEGV) or
raises must cost one clean line naming the file, never the process or a stuck batch. So
`read_isolated` runs ``extract(path)`` in a forked child (`core.process.run_forked`, the same
mechanism a Dask batch runs its files with) and reads back the plain dict of arrays and strings
it returns, with a deadline (past it the child is killed) and a memory budget (past it an
allocation fails).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..core.errors import MkmquadError, TrackFormatError
from ..core.process import run_forked

#: A parser's deadline: this many seconds, plus `SECONDS_PER_MB` per MB of file (the
#: environment variable ``MKMQUAD_PARSER_SECONDS`` replaces the first number).
SECONDS = 8.0
SECONDS_PER_MB = 1.0


#: A parser's memory: this many bytes of address space beyond the reader's, plus
#: `MEMORY_PER_MB` per MB of file; past it an allocation fails (a ``MemoryError``, reported as
#: a file declaring more than fits) instead of filling the machine (a damaged SLEAP file makes
#: sleap-io allocate 10 GiB and fill it at ~0.5 GB/s: found by benchmarks/fuzz.py).
MEMORY = 2 << 30
MEMORY_PER_MB = 50 << 20


def memory_for(path: Path) -> int:
    try:
        size = path.stat().st_size
    except OSError:
        size = 0
    return MEMORY + MEMORY_PER_MB * size // (1 << 20)


def deadline_for(path: Path) -> float:
    import os

    try:
        size = path.stat().st_size
    except OSError:
        size = 0
    try:
        base = float(os.environ.get("MKMQUAD_PARSER_SECONDS", SECONDS))
    except ValueError:
        base = SECONDS
    return (base if base > 0 else SECONDS) + SECONDS_PER_MB * size / 1e6


def read_isolated(extract: Callable[[Path], dict], path: Path, what: str,
                  seconds: float | None = None) -> dict:
    """``extract(path)`` run in a forked child, its dict returned. ``what`` names the parser in
    the errors ("the SLEAP parser did not finish in 6 s (a damaged file?)"). An error the child
    meets comes back as a `TrackFormatError` on ``path``: a `MkmquadError`'s own message, a
    ``MemoryError`` as such, anything else as ``unreadable <what> file: <its first line>``."""
    path = Path(path)
    seconds = seconds or deadline_for(path)
    how, result = run_forked(_guarded, (extract, path, what), seconds, memory_for(path))
    if how == "timeout":
        raise TrackFormatError(f"the {what} parser did not finish in {seconds:.0f} s "
                               "(a damaged file?)", path)
    if how == "died":
        raise TrackFormatError(f"the {what} parser crashed reading this file ({result})", path)
    if how == "raised":  # _guarded catches everything: only an interrupted child gets here
        raise TrackFormatError(f"the {what} parser failed ({result})", path)
    if "error" in result:
        raise TrackFormatError(result["error"], path, result.get("line"))
    return result["ok"]


def _guarded(extract, path: Path, what: str) -> dict:
    try:
        return {"ok": extract(path)}
    except MkmquadError as e:
        return {"error": e.message, "line": e.line}
    except MemoryError:
        return {"error": f"the {what} file declares more than fits in memory (damaged?)"}
    except BaseException as e:  # parsers raise many types; each means "not readable"
        return {"error": f"unreadable {what} file: {first_line(e)}"}


def first_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0][:200] if text else type(e).__name__
