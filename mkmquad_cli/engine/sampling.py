"""Sampling: each character's motion at its local time, linear between frames (looped motions
wrap and add their displacement per cycle; docs/engine.md, "The runtime step")."""

from __future__ import annotations

import numpy as np

from ..core.workspace import Workspace, apply
from .bank import _LEG_CHANNELS


class Sampling:
    """Sampling for `runtime.Crowd` (its ``bank``, ``rate`` and ``_length_f``)."""

    def _frames(self, ws: Workspace, motion: np.ndarray, phase: np.ndarray):
        """Where ``phase`` (frames) falls in ``motion``: the two frames around it in the bank,
        the weight of the second, and the cycles done (and a fraction at the seam)."""
        b = self.bank
        c = len(phase)
        n = np.take(self._length_f, motion, out=ws("n", (c,)), mode="clip")
        ph = np.maximum(phase, 0.0, out=ws("ph", (c,)))
        cycles = np.floor(np.divide(ph, n, out=ws("cycles", (c,))), out=ws("cycles", (c,)))
        f = np.subtract(ph, np.multiply(cycles, n, out=ws("f", (c,))), out=ws("f", (c,)))
        i0 = np.floor(f, out=ws("i0", (c,)))
        w = np.subtract(f, i0, out=ws("w", (c,)))
        # Between a cycle's last frame and the next cycle's first, the root has moved on by
        # one displacement: interpolating to the stored first frame would pull it back.
        nxt = np.add(i0, 1.0, out=ws("next", (c,)))
        seam = np.greater_equal(nxt, n, out=ws("seam", (c,), bool))
        on_seam = ws("on_seam", (c,))
        on_seam.fill(0.0)
        np.copyto(on_seam, w, where=seam)
        cycles += on_seam  # cycles + where(seam, w, 0)
        np.remainder(nxt, n, out=nxt)
        start = np.take(b.start, motion, out=ws("start", (c,), np.int64), mode="clip")
        g0, g1 = ws("g0", (c,), np.int64), ws("g1", (c,), np.int64)
        np.copyto(g0, i0, casting="unsafe")  # integral floats: exact
        np.copyto(g1, nxt, casting="unsafe")
        g0 += start
        g1 += start
        return g0, g1, w, cycles

    @staticmethod
    def _lerp(ws: Workspace, name: str, a: np.ndarray, g0, g1, w, one_minus_w) -> np.ndarray:
        """``a[..., g0] * (1 - w) + a[..., g1] * w`` for bank arrays (..., N)."""
        shape = a.shape[:-1] + (len(w),)
        out = np.take(a, g0, axis=-1, out=ws(name, shape), mode="clip")
        apply(np.multiply, out, one_minus_w, out)
        second = np.take(a, g1, axis=-1, out=ws(name + ".1", shape), mode="clip")
        out += apply(np.multiply, second, w, second)
        return out

    def _root(self, ws: Workspace, motion: np.ndarray, phase: np.ndarray) -> np.ndarray:
        """The normalized root of ``motion`` at ``phase``, per character (cycles added)."""
        return self._root_and_frames(ws, motion, phase)[0]

    def _root_and_frames(self, ws: Workspace, motion: np.ndarray, phase: np.ndarray):
        g0, g1, w, cycles = self._frames(ws, motion, phase)
        c = len(w)
        one_minus_w = np.subtract(1.0, w, out=ws("1-w", (c,)))
        root = self._lerp(ws, "root", self.bank.root, g0, g1, w, one_minus_w)
        disp = np.take(self.bank.displacement, motion, axis=1, out=ws("disp", (3, c)),
                       mode="clip")
        root += apply(np.multiply, cycles, disp, disp)
        return root, (g0, g1, w, one_minus_w)

    def _sample(self, ws: Workspace, motion: np.ndarray, phase: np.ndarray):
        """Normalized channels of ``motion`` at ``phase`` (frames), per character: root, body
        frame, leg channels, support."""
        b = self.bank
        root, frames = self._root_and_frames(ws, motion, phase)
        body = self._lerp(ws, "body", b.body, *frames)
        legs = {k: self._lerp(ws, k, b.legs[k], *frames) for k in _LEG_CHANNELS}
        support = np.take(b.support, frames[0], axis=1, out=ws("support", (4, len(phase)), bool),
                          mode="clip")
        legs["to_touchdown"] = np.take(b.to_touchdown, frames[0], axis=1,
                                       out=ws("to_touchdown", (4, len(phase))), mode="clip")
        return root, body, legs, support

    def _advance(self, ws: Workspace, phase: np.ndarray, motion: np.ndarray, dt: float,
                 where: np.ndarray | None = None) -> None:
        """``phase += dt · fps[motion] · rate`` in place (only ``where`` given)."""
        step = np.take(self.bank.fps, motion, out=ws("advance", phase.shape), mode="clip")
        step *= dt
        step *= self.rate
        if where is None:
            phase += step
        else:
            np.copyto(phase, np.add(phase, step, out=step), where=where)
