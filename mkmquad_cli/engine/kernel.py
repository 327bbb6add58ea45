"""The engine's compiled step (the optional extension `_mkmquad_engine`, engine/kernel_c/*.c).

Each stage of `runtime.Crowd.step` has a numpy implementation (the reference, and the fallback
where the extension is not built) and a C twin that does the same arithmetic for one character
at a time, called once per stage over the whole crowd. A crowd uses the C stages when the
extension is importable, unless ``MKMQUAD_ENGINE=numpy`` is set in the environment or its
``kernel`` attribute is set to None (the agreement tests step both ways and compare).
"""

from __future__ import annotations

import os
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=1)
def load():
    """The compiled module, or None (not built, or ``MKMQUAD_ENGINE=numpy``)."""
    if os.environ.get("MKMQUAD_ENGINE") == "numpy":
        return None
    try:
        import _mkmquad_engine
    except ImportError:
        return None
    return _mkmquad_engine


def terrain_spec(terrain) -> tuple:
    """A terrain (`engine.terrain` Flat, Slope or HeightMap) as the kernel reads it:
    ``(kind, (height, cos_a, sin_a, tan_s, cell), map)``, its constants computed by numpy as
    the numpy terrain computes them (so both give the same bits). None for a terrain the
    kernel does not know (any other callable): the numpy stages then run."""
    from .terrain import Flat, HeightMap, Slope

    none = np.zeros((2, 2))
    if type(terrain) is Flat:
        return 0, (float(terrain.height), 0.0, 0.0, 0.0, 1.0), none
    if type(terrain) is Slope:
        a = np.radians(terrain.direction_deg)
        return 1, (float(terrain.height), float(np.cos(a)), float(np.sin(a)),
                   float(np.tan(np.radians(terrain.slope_deg))), 1.0), none
    if type(terrain) is HeightMap:
        return 2, (float(terrain.height), 0.0, 0.0, 0.0, float(terrain.cell)), \
            np.ascontiguousarray(terrain.heights, float)
    return None


# ---- the posture stage (kernel_c/posture.c): its packed inputs and its outputs

#: Rows of the posture stage's output array (posture.c's O_*): velocity, height, body, the
#: leg channels (each 3 × 4), to_touchdown, the body's stance levels (`engine.stance`).
_POSTURE_ROWS = 3 + 1 + 9 + 12 * 6 + 4 + 6


def posture_bank(bank) -> tuple[np.ndarray, np.ndarray]:
    """A `MotionBank` as the posture stage reads it: its frames frame-major (N, 92): root,
    body (row-major), then leg by leg (20 each) its channels of `bank._LEG_CHANNELS` (3
    components each), frames to touchdown, support as 0/1; its motions (M, 7): frames, first
    frame, fps, displacement per cycle, ground. The same values (copies); the bank must not
    change afterwards."""
    from .bank import _LEG_CHANNELS

    n = bank.root.shape[1]
    legs = [np.concatenate([bank.legs[k][:, leg] for k in _LEG_CHANNELS]
                           + [bank.to_touchdown[leg:leg + 1],
                              bank.support[leg:leg + 1].astype(float)]) for leg in range(4)]
    frames = np.concatenate([bank.root, bank.body.reshape(9, n)] + legs)
    motions = np.stack([bank.length.astype(float), bank.start.astype(float),
                        np.asarray(bank.fps, float), *np.asarray(bank.displacement, float),
                        np.asarray(bank.ground, float)], axis=1)
    return np.ascontiguousarray(frames.T), np.ascontiguousarray(motions)


def posture_outputs(ws, c: int) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The posture stage's outputs for ``c`` characters, in workspace ``ws``: the array it
    writes (95, C), the stance (4, C) and ``(velocity, height, body, legs, stance)`` as
    `Crowd._posture` returns them (views of the first: contiguous, written by every call)."""
    from .bank import _LEG_CHANNELS

    out = ws("out", (_POSTURE_ROWS, c))
    stance = ws("stance", (4, c), bool)
    legs = {k: out[13 + 12 * i:25 + 12 * i].reshape(3, 4, c) for i, k in enumerate(_LEG_CHANNELS)}
    legs["to_touchdown"] = out[85:89]
    legs["stance_level"] = out[89:95]
    return out, stance, (out[0:3], out[3], out[4:13].reshape(3, 3, c), legs, stance)


# ---- the speed control (kernel_c/drive.c): its packed tables and what it reuses


class DriveKernel:
    """What the compiled speed control of one `engine.drive.Drive` reuses from step to step:
    the loops' timing packed for it (per bank frame (N, 12), each leg's `Drive._tables`: its
    stride's touchdown, span (-1 where it has no stride) and duty factor; per motion (M, 17):
    frames, first frame, fps, stride frequency, speed, each leg's 1/max(sweep, 1e-6), stance
    centre and floor), the locomotion model's constants per body
    class (the distinct columns of `Drive._model`, bit for bit, and each character's), its
    constants and the bindings of its buffers. The bank and the bodies' model constants must
    not change afterwards."""

    __slots__ = ("after", "after_binding", "before", "before_binding", "classes", "frames",
                 "klass", "motions", "setup")

    def __init__(self, drive):
        from .drive_step import SETTLE_FROUDE, SWEEP_LIMITS, SWITCH_ABOVE, SWITCH_AHEAD_S

        t_, bank, kernel = drive.timing, drive.crowd.bank, drive.crowd.kernel
        td, span, _, duty, _, ok = drive._stride_tables  # (the reciprocals: divided in C)
        self.frames = np.ascontiguousarray(np.concatenate(
            [td, np.where(ok, span, -1.0), duty]).T)
        self.motions = np.ascontiguousarray(np.concatenate(
            [np.stack([bank.length.astype(float), bank.start.astype(float),
                       np.asarray(bank.fps, float), t_.frequency, t_.speed]),
             drive._inv_sweep, t_.centre, t_.floor]).T)
        # the model's rows of each class (characters whose columns are the same bits)
        cols = np.ascontiguousarray(drive._model.T)
        rows, self.klass = np.unique(cols.view(np.dtype((np.void, cols.shape[1] * 8))).ravel(),
                                     return_inverse=True)
        self.classes = np.ascontiguousarray(rows.view(float).reshape(len(rows), -1)
                                            if len(rows) else np.zeros((1, cols.shape[1])))
        self.klass = self.klass.astype(np.int64).reshape(-1)
        # the sizes (C, N, M, K) and the constants, read by both stages (drive.c's setup_of)
        self.setup = np.array([len(drive.crowd.phase), len(self.frames), len(self.motions),
                               drive.choices.shape[1], drive.stride_a, drive.stride_b,
                               SETTLE_FROUDE, SETTLE_FROUDE * (1 + 1e-9), *SWEEP_LIMITS,
                               SWITCH_AHEAD_S, SWITCH_ABOVE * SETTLE_FROUDE,
                               len(self.classes)], float)
        self.before, self.after = kernel.drive_before, kernel.drive_after
        self.before_binding, self.after_binding = kernel.binding(), kernel.binding()

    def before_arrays(self, d) -> tuple:
        c = d.crowd
        return (self.setup, self.frames, self.motions, d._fc, d._model, d._flags, d._ic, d._fl,
                d.mode,
                d._layers, c.heading, c.position, c.motion, c.next_motion, c.phase,
                c.next_phase, c.rate, c.next_rate, c.lead, c.next_lead, d.choices, d.cover,
                self.classes, self.klass)

    def after_arrays(self, d, velocity, legs, stance) -> tuple:
        c = d.crowd
        return (self.setup, self.frames, self.motions, d._fc, d._flags, d._ic, d._fl,
                d._was_down, d.mode,
                d._layers, c.girdles, c.motion, c.next_motion, c.blend_from, c.blend_to, c.rate,
                c.next_rate, c.size, velocity, legs["leg_scalars"], legs["leg_direction"],
                legs["plane_leg"], legs["plane_upper"], legs["plane_distal"],
                legs["to_touchdown"], stance)
