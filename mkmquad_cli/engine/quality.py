"""Foot contact quality measured from the output, as an animator would on the written BVH
(docs/engine.md, "Quality measured from the output").

Nothing here reads the runtime's plan (its support states): a foot is *down* when its tip is
within CONTACT_LEGLEN leg lengths of the terrain under it, whatever the automaton says. Over
the frames asked for, per foot, then the worst foot:

- ``slide_leglen``: over every run of consecutive down frames, the largest ground-plane (x, z)
  distance of the tip from where the run began (leg lengths);
- ``skating_frames``: frames down, after a down frame, with a ground-plane move of more than
  SKATE_LEGLEN_PER_FRAME leg lengths since it;
- ``pop_leglen_s``: the largest change of the tip's velocity between consecutive frames
  (second difference / frame time, leg lengths per second): a jump of position is a huge one;
- ``penetration_leglen``: the deepest the tip goes under the terrain (leg lengths);
- ``clamped_frames``: leg-frames whose stance foot the leg could not reach (from the runtime).

`quality` measures a whole crowd in one pass of numpy (`crowd_figures`: arrays (F, 3, 4, C),
the transitions' windows as frame masks), with the figures `foot_figures` gives for one
character (the per-character reference; tests/unit/engine/test_quality.py compares them).
`tests/bvh_measure.py` computes the same figures from the BVH with a reader and forward
kinematics of its own; the tests compare them.
"""

from __future__ import annotations

import numpy as np

from ..core.workspace import Workspace
from . import kernel as _kernel

CONTACT_LEGLEN = 0.02
SKATE_LEGLEN_PER_FRAME = 0.001
#: Done-when limits (issue 19): no foot slides more than 1% of its leg while down.
SLIDE_LIMIT_LEGLEN = 0.01


def foot_figures(tips: np.ndarray, legs: np.ndarray, ground, dt: float,
                 frames: np.ndarray | None = None) -> dict:
    """Figures of one character's feet ``tips`` (F, 4, 3) with leg lengths ``legs`` (4,) over
    the terrain ``ground(x, z)``, on the frames of the mask ``frames`` (all by default)."""
    f = len(tips)
    frames = np.ones(f, bool) if frames is None else np.asarray(frames, bool)
    p = tips / legs[None, :, None]  # leg lengths
    h = (tips[..., 1] - ground(tips[..., 0], tips[..., 2])) / legs  # (F, 4)
    down = h <= CONTACT_LEGLEN
    # index of the first frame of the current down run, per frame and foot
    idx = np.arange(f)[:, None]
    begins = down & ~np.vstack([np.zeros((1, 4), bool), down[:-1]])
    start = np.maximum.accumulate(np.where(begins, idx, 0), axis=0)
    anchor = np.take_along_axis(p[..., [0, 2]], start[..., None], axis=0)
    slide = np.sqrt(np.square(p[..., [0, 2]] - anchor).sum(axis=-1))  # (not hypot: SIMD)
    slide = np.where(down & frames[:, None], slide, 0.0)
    step = np.zeros((f, 4))
    step[1:] = np.sqrt(np.square(np.diff(p[..., [0, 2]], axis=0)).sum(axis=-1))
    both = down.copy()
    both[0] = False
    both[1:] &= down[:-1]
    skating = both & (step > SKATE_LEGLEN_PER_FRAME) & frames[:, None]
    jump = np.zeros((f, 4))
    if f > 2:
        jump[1:-1] = np.linalg.norm(p[2:] - 2 * p[1:-1] + p[:-2], axis=-1) / dt
    jump[~frames] = 0.0
    below = np.where(frames[:, None], -h, 0.0)
    return {"slide_leglen": float(slide.max(initial=0.0)),
            "skating_frames": int(skating.sum()),
            "pop_leglen_s": float(jump.max(initial=0.0)),
            "penetration_leglen": max(float(below.max(initial=0.0)), 0.0) + 0.0}


#: The figures of `foot_figures` and `crowd_figures`, and their types.
FIGURES = {"slide_leglen": float, "skating_frames": int, "pop_leglen_s": float,
           "penetration_leglen": float}
#: Feet-frames (frames × 4 × characters) `crowd_figures` takes per pass: its arrays (reused
#: from pass to pass) stay in the cache.
CHUNK = 1 << 14


def crowd_figures(tips: np.ndarray, legs: np.ndarray, ground, dt: float,
                  chars=(), windows: np.ndarray | None = None,
                  chunk: int = CHUNK, kernel="auto", heights: np.ndarray | None = None
                  ) -> tuple[dict, dict]:
    """`foot_figures` of every character of a crowd at once, feet ``tips`` (F, 3, 4, C) and
    leg lengths ``legs`` (4, C), and of the windows ``windows`` (F, T) (frame masks) of the
    characters ``chars`` (T,): per figure of FIGURES an array (C,) over all frames and one
    (T,) over the windows. The same arithmetic as `foot_figures` in the same order (the pop's
    root and division by ``dt`` taken of the largest squared second difference: monotonic, so
    the same maximum), in passes over a few characters at a time (``chunk`` feet-frames).
    With the compiled engine (``kernel``: `engine.kernel.load()` by default, None for numpy)
    and a terrain it knows, its twin (kernel_c/quality.c) computes the same bits. ``heights``
    (F, 4, C), when given, is the terrain's height under every tip (the run's own: the engine's
    contacts know it, `FootContacts.tip_ground`), used instead of looking ``ground`` up: the
    same figures where it is the same terrain (the caller's promise; a test checks the
    engine's)."""
    f, c = tips.shape[0], tips.shape[-1]
    chars = np.asarray(chars, np.int64).reshape(-1)
    windows = np.zeros((f, 0), bool) if windows is None else np.asarray(windows, bool)
    whole = {k: np.zeros(c) for k in FIGURES}
    part = {k: np.zeros(len(chars)) for k in FIGURES}
    if f == 0:
        return whole, part
    kernel = _kernel.load() if kernel == "auto" else kernel
    # (a module built before quality.c has no twin)
    spec = None if getattr(kernel, "quality", None) is None else _kernel.terrain_spec(ground)
    if heights is not None:
        heights = np.ascontiguousarray(heights, float)
        if heights.shape != (f, 4, c):
            raise ValueError(f"heights must be of shape {(f, 4, c)}, not {heights.shape}")
    if spec is not None:
        return _compiled(kernel, spec, tips, legs, dt, chars, windows, heights)
    order = np.argsort(chars, kind="stable")
    step = max(1, chunk // max(4 * f, 1))
    ws = Workspace()
    for a in range(0, c, step):
        b = min(a + step, c)
        mine = order[slice(*np.searchsorted(chars[order], [a, b]))]
        w, p = _pass(tips[..., a:b], legs[:, a:b], ground, dt, chars[mine] - a,
                     windows[:, mine], ws, None if heights is None else heights[..., a:b])
        for k in FIGURES:
            whole[k][a:b] = w[k]
            part[k][mine] = p[k]
    return whole, part


def _compiled(kernel, spec, tips, legs, dt, chars, windows, heights=None
              ) -> tuple[dict, dict]:
    """`crowd_figures` by the compiled twin: the transitions sorted by character."""
    f, c = tips.shape[0], tips.shape[-1]
    order = np.argsort(chars, kind="stable")
    first = np.searchsorted(chars[order], np.arange(c + 1)).astype(np.int64)
    whole, part = np.zeros((len(FIGURES), c)), np.zeros((len(FIGURES), len(chars)))
    kernel.quality((np.ascontiguousarray(tips, float), np.ascontiguousarray(legs, float), first,
                    np.ascontiguousarray(windows[:, order]), whole, part)
                   + (() if heights is None else (heights,)), f, c, len(chars),
                   float(dt), (CONTACT_LEGLEN, SKATE_LEGLEN_PER_FRAME), spec)
    out = np.empty_like(part)
    out[:, order] = part
    return dict(zip(FIGURES, whole, strict=True)), dict(zip(FIGURES, out, strict=True))


def _pass(tips, legs, ground, dt, chars, windows, ws: Workspace, heights=None
          ) -> tuple[dict, dict]:
    """`crowd_figures` of a few characters (tips (F, 3, 4, n)) and of their windows: each
    figure per frame and foot, its worst foot per frame, then over the frames."""
    f, n = tips.shape[0], tips.shape[-1]
    shape, legs = (f, 4, n), np.ascontiguousarray(legs)
    p = np.divide(tips, legs, out=ws("p", tips.shape))  # leg lengths
    under = ground(tips[:, 0], tips[:, 2], ws.sub("ground")) if heights is None else heights
    h = np.subtract(tips[:, 1], under, out=ws("h", shape))
    h /= legs
    down = np.less_equal(h, CONTACT_LEGLEN, out=ws("down", shape, bool))
    # the first frame of the current down run, per frame and foot, and the tip there (x and z:
    # indices into the flat p)
    begins = ws("begins", shape, bool)
    begins[:1] = down[:1]
    np.greater(down[1:], down[:-1], out=begins[1:])
    at = np.multiply(begins, np.arange(f)[:, None, None], out=ws("at", shape, np.int64))
    np.maximum.accumulate(at, axis=0, out=at)
    at *= 12 * n
    at += np.arange(4 * n).reshape(4, n)
    flat, x, z = p.reshape(-1), p[:, 0], p[:, 2]
    dx = np.subtract(x, np.take(flat, at, out=ws("dx", shape)), out=ws("dx", shape))
    at += 8 * n
    dz = np.subtract(z, np.take(flat, at, out=ws("dz", shape)), out=ws("dz", shape))
    slide = _ground_length(dx, dz)
    np.copyto(slide, 0.0, where=np.logical_not(down, out=begins))
    # down on a frame and on the one before, and moved more than the threshold: frames 1 …
    moved = _ground_length(np.subtract(x[1:], x[:-1], out=ws("mx", (f - 1, 4, n))),
                           np.subtract(z[1:], z[:-1], out=ws("mz", (f - 1, 4, n))))
    skating = np.greater(moved, SKATE_LEGLEN_PER_FRAME, out=ws("skating", (f - 1, 4, n), bool))
    skating &= down[1:]
    skating &= down[:-1]
    # |p[2:] - 2 p[1:-1] + p[:-2]|² (the squares summed in numpy's order), frames 1 … F - 2;
    # its root / dt is taken of the maxima (both are monotonic: the same maxima)
    d = np.multiply(2, p[1:-1], out=ws("d", (max(f - 2, 0),) + p.shape[1:]))
    np.subtract(p[2:], d, out=d)
    d += p[:-2]
    d *= d
    jump2 = np.add(d[:, 0], d[:, 1], out=ws("jump2", d[:, 0].shape))
    jump2 += d[:, 2]
    # per frame, the worst foot; then over all frames and over each window
    per_frame = {"slide_leglen": (slide.max(axis=1, initial=0.0), 0),
                 "skating_frames": (skating.sum(axis=1), 1),
                 "pop_leglen_s": (jump2.max(axis=1, initial=0.0), 1),
                 "penetration_leglen": (np.negative(h.min(axis=1)), 0)}
    whole, part = {}, {}
    for k, (worst, first) in per_frame.items():
        w = windows[first:first + len(worst)]
        if FIGURES[k] is int:
            whole[k], part[k] = worst.sum(axis=0), (worst[:, chars] * w).sum(axis=0)
        else:
            whole[k] = worst.max(axis=0, initial=0.0)
            part[k] = np.where(w, worst[:, chars], 0.0).max(axis=0, initial=0.0)
    for out in (whole, part):  # as foot_figures: never below 0, never -0.0
        out["pop_leglen_s"] = np.sqrt(out["pop_leglen_s"]) / dt
        out["penetration_leglen"] = np.maximum(out["penetration_leglen"], 0.0) + 0.0
    return whole, part


def _ground_length(dx: np.ndarray, dz: np.ndarray) -> np.ndarray:
    """√(dx² + dz²) in place in ``dx`` (``dz`` overwritten): not np.hypot, which numpy runs as
    SIMD code on AVX-512 CPUs (its last bit is not the C library's); the C pass does the same
    + × √, so both give the same bits on every CPU."""
    dx *= dx
    dz *= dz
    dx += dz
    return np.sqrt(dx, out=dx)


#: The figures of a character's (or window's) report, in its order.
REPORTED = (*FIGURES, "clamped_frames")


def _columns(figures: dict) -> list[list]:
    """`crowd_figures`' arrays (and clamped_frames) as lists of Python numbers."""
    kinds = {**FIGURES, "clamped_frames": int}
    return [list(map(kinds[k], figures[k].tolist())) for k in REPORTED]


def _reports(columns: list[list]) -> list[dict]:
    """Each character's (or window's) figures as the report gives them (FIGURES' order, then
    clamped_frames), from `_columns`."""
    return [{"slide_leglen": slide, "skating_frames": skating, "pop_leglen_s": pop,
             "penetration_leglen": penetration, "clamped_frames": clamped}
            for slide, skating, pop, penetration, clamped in zip(*columns, strict=True)]


def _by_character(names, transitions) -> tuple[np.ndarray, list]:
    """Each character's transitions (a transition names a character; a name several
    characters may share), characters in order, each one's in the order given: their
    characters (T,) and the transitions (T)."""
    position = dict(zip(names, range(len(names)), strict=True))
    if len(position) == len(names):  # one character a name (the usual): looked up at once
        who = np.array([position.get(tr["character"], -1) for tr in transitions], np.int64)
        k = np.flatnonzero(who >= 0)
        chars = who[k]
    else:
        index: dict = {}
        for c, name in enumerate(names):
            index.setdefault(name, []).append(c)
        pairs = [(c, k) for k, tr in enumerate(transitions)
                 for c in index.get(tr["character"], ())]
        chars = np.array([c for c, _ in pairs], np.int64)
        k = np.array([k for _, k in pairs], np.int64)
    by_char = np.argsort(chars, kind="stable")
    return chars[by_char], [transitions[i] for i in k[by_char].tolist()]


def quality(tips: np.ndarray, legs: np.ndarray, ground, dt: float, clamped: np.ndarray,
            names, transitions=(), settle_s: float = 0.5, kernel="auto",
            heights: np.ndarray | None = None) -> dict:
    """Per character (tips (F, 3, 4, C), legs (4, C), clamped (F, 4, C)) the figures over the
    whole run and over each of its transitions (from the command to the end of the change
    plus ``settle_s``); ``worst`` over everything. One pass over the crowd (`crowd_figures`,
    compiled or, with ``kernel=None``, numpy): the figures of `foot_figures` character by
    character. ``heights`` (F, 4, C): the terrain under every tip, if the caller has it
    (`crowd_figures`)."""
    f = tips.shape[0]
    t = np.arange(f) * dt
    out = {"contact_leglen": CONTACT_LEGLEN, "skate_leglen_per_frame": SKATE_LEGLEN_PER_FRAME,
           "characters": {}, "transitions": []}
    chars, trs = _by_character(names, transitions)
    ends = (np.array([tr["switch_s"] for tr in trs], float)
            + np.array([tr["blend_s"] for tr in trs], float) + settle_s)
    windows = ((t[:, None] >= np.array([tr["at_s"] for tr in trs], float) - 1e-9)
               & (t[:, None] <= ends + 1e-9))  # (F, T)
    whole, part = crowd_figures(tips, legs, ground, dt, chars, windows, kernel=kernel,
                                heights=heights)
    per_frame = clamped.sum(axis=1)  # (F, C) legs clamped
    whole["clamped_frames"] = per_frame.sum(axis=0)
    part["clamped_frames"] = np.einsum("ft,ft->t", per_frame[:, chars], windows)
    # the report: a dict per character and per transition (its Python is most of the cost at
    # one character, half at 10,000)
    columns = _columns(whole)
    out["characters"] = dict(zip(names, _reports(columns), strict=True))
    out["transitions"] = [{"character": tr["character"], "from": tr["from_gait"],
                           "to": tr["to_gait"], "from_s": tr["at_s"], "to_s": end, **report}
                          for tr, end, report in zip(trs, ends.tolist(),
                                                     _reports(_columns(part)), strict=True)]
    figs = out["characters"]
    if len(figs) == len(names):  # one character a name: each figure's worst is its column's
        out["worst"] = {k: max(col) for k, col in zip(REPORTED, columns, strict=True)} \
            if figs else {}
    else:
        out["worst"] = {k: max(fg[k] for fg in figs.values()) for k in REPORTED}
    return out
