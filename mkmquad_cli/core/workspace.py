"""Scratch arrays that a repeated computation reuses instead of allocating.

The engine's step runs 60 times a second over a whole crowd: its kernels (the leg geometry of
`legs`, the frame products of `pose`, the runtime itself) write every intermediate into a
named array of a `Workspace`, allocated on first use and reused by every later call with the
same name, shape and type, so that after the first step no step allocates array memory. A
kernel called without a workspace gets a fresh one: it then allocates like plain numpy code,
which is what the offline callers (encode, retarget) want.

Names are local to a workspace: a kernel names its own arrays, and a caller that keeps two
results of one kernel alive at once gives each call its own `sub` workspace.
"""

from __future__ import annotations

import threading

import numpy as np


class Workspace:
    """Named arrays, each allocated once per (name, shape, dtype) and then handed out again."""

    __slots__ = ("_arrays", "_subs")

    def __init__(self) -> None:
        self._arrays: dict = {}
        self._subs: dict[str, Workspace] = {}

    def __call__(self, name: str, shape: tuple[int, ...], dtype=float) -> np.ndarray:
        """The array ``name`` of this ``shape`` and ``dtype`` (its content is left over from
        the last use: overwrite it)."""
        key = (name, shape, dtype)
        a = self._arrays.get(key)
        if a is None:
            a = self._arrays[key] = np.empty(shape, dtype)
        return a

    def sub(self, name: str) -> Workspace:
        """A child workspace for one call site (its names cannot clash with this one's)."""
        w = self._subs.get(name)
        if w is None:
            w = self._subs[name] = Workspace()
        return w

    @property
    def nbytes(self) -> int:
        """Memory held, children included."""
        return (sum(a.nbytes for a in self._arrays.values())
                + sum(w.nbytes for w in self._subs.values()))


def scratch(ws: Workspace | None) -> Workspace:
    """``ws``, or a fresh workspace for a call that keeps nothing between calls."""
    return Workspace() if ws is None else ws


def broadcast(*shapes: tuple[int, ...]) -> tuple[int, ...]:
    """The broadcast of array shapes (numpy's `broadcast_shapes` builds arrays to find it)."""
    ndim = max(map(len, shapes))
    out = [1] * ndim
    for shape in shapes:
        for i, n in enumerate(shape, start=ndim - len(shape)):
            if n != 1:
                if out[i] not in (1, n):
                    raise ValueError(f"shapes {shapes} do not broadcast")
                out[i] = n
    return tuple(out)


def apply(ufunc, a, b, out: np.ndarray) -> np.ndarray:
    """``ufunc(a, b, out=out)`` without numpy's ufunc buffers: where the last axis is shorter
    than its buffer size (crowds under 8,192 characters) numpy takes a buffer of up to 64 kB
    inside each call whose operands are broadcast or not contiguous. Such an operand is first
    copied, broadcast, into a contiguous scratch array of this thread (a copy takes none); a
    non-contiguous ``out`` is walked along its first axis. Same values."""
    if out.ndim <= 1 or out.shape[-1] >= _BUFSIZE:  # these take no buffer
        return ufunc(a, b, out=out)
    if not out.flags.c_contiguous:
        for i in range(out.shape[0]):
            apply(ufunc, _row(a, out.ndim, i), _row(b, out.ndim, i), out[i])
        return out
    return ufunc(_plain(a, out, 0), _plain(b, out, 1), out=out)


_scratch = threading.local()
#: numpy's ufunc buffer size (read once: `np.getbufsize` costs a context lookup per call, and
#: `apply` runs hundreds of times a step).
_BUFSIZE = np.getbufsize()


def _plain(x, out: np.ndarray, slot: int):
    if not isinstance(x, np.ndarray) or x.ndim == 0 or (x.shape == out.shape
                                                        and x.flags.c_contiguous):
        return x
    arrays = getattr(_scratch, "arrays", None)
    if arrays is None:
        arrays = _scratch.arrays = {}
    key = (slot, out.shape, x.dtype)
    buf = arrays.get(key)
    if buf is None:
        buf = arrays[key] = np.empty(out.shape, x.dtype)
    np.copyto(buf, x)
    return buf


def _row(x, ndim: int, i: int):
    if getattr(x, "ndim", 0) < ndim:
        return x  # broadcast along this axis
    return x[0] if x.shape[0] == 1 else x[i]


def count(mask: np.ndarray) -> int:
    """True elements of ``mask`` (`any`/`all` on a 2-D array take a buffer; this does not)."""
    return int(np.count_nonzero(mask))
