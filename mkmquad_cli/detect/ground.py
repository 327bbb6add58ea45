"""The ground under the feet, estimated from the data (never assumed at height 0).

`fit_ground_plane` fits one plane (a line for 2-D side views) robustly through the feet's slow
samples (on the spot, the lowest of them), with a contact level per foot: markers sit at
different heights on fore and hind paws, and a walkway or a camera is seldom level. The result is
a small object with one job, heights above the ground, so that an uneven-terrain model can take
its place later.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Samples of each foot used for the first fit: its slowest this fraction of frames (a foot at
#: rest is slow; the robust fit sets aside the slow samples off the ground) ...
SLOW_FRACTION = 0.5
#: ... and, for an animal in place, among them its lowest this fraction of frames.
LOW_FRACTION = 0.3
#: Samples per foot used at most (evenly spread): plenty for a plane, cheap on long files.
MAX_SAMPLES_PER_FOOT = 4000
#: Residuals beyond this many robust standard deviations are dropped and the fit redone.
OUTLIER_SIGMA = 3.0
#: Along a direction where each foot's samples spread less than this (leg lengths, about four
#: standard deviations), the tilt is not estimated.
MIN_SPREAD_LEGLEN = 0.3


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` over the last axis of ``a`` (b a vector or a (dims, k) matrix), as one matrix
    product: measured on (200,000, 3) arrays, one thread, 3x faster than the equivalent einsum;
    a contiguous (frames, points, dims) array is multiplied flat (a stack of small products is
    2x slower)."""
    if a.ndim > 2 and a.flags.c_contiguous:
        return (a.reshape(-1, a.shape[-1]) @ b).reshape(a.shape[:-1] + b.shape[1:])
    return a @ b


@dataclass(frozen=True)
class PlaneGround:
    """``height = up·p − (slope·horizontal(p) + level[foot])``."""

    up: np.ndarray  # unit up vector in the data's coordinates
    horizontal: np.ndarray  # (k, dims) orthonormal axes spanning the ground, k = dims - 1
    slope: np.ndarray  # (k,) height gained per unit along each horizontal axis
    levels: dict[str, float]  # foot -> contact level (height of its marker when down)
    tilt_deg: float

    def height(self, positions: np.ndarray, foot: str) -> np.ndarray:
        """Height above this foot's contact level of ``positions`` (..., dims)."""
        return self.height_of(dot(positions, self.up), dot(positions, self.horizontal.T), foot)

    def height_of(self, raw: np.ndarray, across: np.ndarray, foot: str) -> np.ndarray:
        """`height` from precomputed ``raw = p·up`` and ``across = p·horizontal`` (cheap when
        the same points are measured against several fits)."""
        tilt = sum(across[..., i] * self.slope[i] for i in range(len(self.slope)))
        return raw - tilt - self.levels[foot]

    @property
    def normal(self) -> np.ndarray:
        """``n`` with ``height = p·n − level[foot]``: the up axis minus the slope's gradient."""
        return self.up - self.slope @ self.horizontal

    def along(self, vectors: np.ndarray) -> np.ndarray:
        """Components of ``vectors`` along the ground's horizontal axes (..., k)."""
        return dot(vectors, self.horizontal.T)

    def to_dict(self) -> dict:
        return {"model": "plane", "tilt_deg": self.tilt_deg, "slope": self.slope.tolist(),
                "levels": dict(self.levels)}


def horizontal_axes(up: np.ndarray) -> np.ndarray:
    """Orthonormal axes perpendicular to ``up`` (one in 2-D, two in 3-D)."""
    dims = len(up)
    if dims == 2:
        a = np.array([-up[1], up[0]])
        return (a if a[0] >= 0 else -a)[None, :]
    helper = np.eye(3)[int(np.argmin(np.abs(up)))]
    a = np.cross(up, helper)
    a /= np.linalg.norm(a)
    b = np.cross(up, a)
    return np.stack([a, b])


def fit_ground_plane(samples: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
                     up: np.ndarray, leg_length: float, select: bool = True,
                     in_place: bool = False) -> PlaneGround:
    """Fit from ``samples[foot] = (height (F,), across (F, dims - 1), speed (F,))`` of each
    foot's lowest point: its coordinate along ``up``, its coordinates along
    ``horizontal_axes(up)`` (as `PlaneGround.height_of` takes them) and its speed.

    With ``select`` the fit uses each foot's slow samples (a guess at which are down), not its
    lowest along the up axis: on a slope those are the downhill end of the walk. An animal
    ``in_place`` (on a treadmill, or a loop on the spot) does not travel along a slope, and there
    a foot may turn back in the air more slowly than it slides on the belt: its lowest samples
    among the slow ones are fitted. Without ``select``, every sample given (the supports found
    by a first detection). Either way the fit is robust: samples far from the plane are set
    aside and the fit redone.
    """
    up = np.asarray(up, float)
    axes = horizontal_axes(up)
    feet = list(samples)
    picked = {}
    for foot in feet:
        h, across, speed = samples[foot]
        stride = max(1, len(h) // (5 * MAX_SAMPLES_PER_FOOT))  # enough for the quantiles
        h, across, speed = h[::stride], across[::stride], speed[::stride]
        ok = np.flatnonzero(np.isfinite(h) & np.isfinite(speed))  # (a NaN coordinate: NaN h)
        if len(ok) < 3:
            continue
        h, across, s = h[ok], across[ok], speed[ok]
        if select:
            pick = s <= np.quantile(s, SLOW_FRACTION)
            if in_place:
                low = h <= np.quantile(h, LOW_FRACTION)
                pick = low & pick if (low & pick).sum() >= 3 else low
            h, across = h[pick], across[pick]
        picked[foot] = (h, across)
    return _fit_plane(picked, feet, up, axes, leg_length)


def _fit_plane(samples: dict[str, tuple[np.ndarray, np.ndarray]], feet: list[str],
               up: np.ndarray, axes: np.ndarray, leg_length: float) -> PlaneGround:
    """The plane and each foot's level through ``samples[foot] = (height, across)``, robustly
    (outliers dropped and the fit redone); ``feet``: every foot, those without samples too."""
    rows, heights, which = [], [], []
    for k, foot in enumerate(feet):
        if foot not in samples or not len(samples[foot][0]):
            continue
        h, across = samples[foot]
        step = max(1, len(h) // MAX_SAMPLES_PER_FOOT)
        rows.append(across[::step])
        heights.append(h[::step])
        which.append(np.full(len(heights[-1]), k))
    if not rows:
        return PlaneGround(up, axes, np.zeros(len(axes)), {f: 0.0 for f in feet}, 0.0)
    across = np.concatenate(rows)
    h = np.concatenate(heights)
    foot_idx = np.concatenate(which)
    # A tilt is only measurable along directions in which each foot's own samples spread: across
    # feet, a level difference between left and right feet looks exactly like a lateral tilt.
    centred = across.copy()
    present = [int(w[0]) for w in which]  # the feet with samples, each one block of rows
    ends = np.cumsum([len(r) for r in rows])
    blocks = [slice(e - len(r), e) for e, r in zip(ends, rows, strict=True)]
    means = np.zeros((len(feet), across.shape[1]))
    for k, own, r in zip(present, blocks, rows, strict=True):
        means[k] = r.mean(axis=0)
        centred[own] -= means[k]
    dirs = _spread_dirs(centred, leg_length)
    # Coordinates along the measurable directions, about each foot's mean (the levels absorb
    # the offsets: a well-conditioned system however far the walk is from the origin).
    proj = centred @ dirs.T
    keep = np.ones(len(h), bool)
    onehot = np.eye(len(feet))[foot_idx]
    design = np.concatenate([proj, onehot], axis=1)
    for _ in range(3):
        coef = _least_squares(design[keep], h[keep])
        resid = h - design @ coef
        # Outliers lie far from the bulk of the residuals, which a least-squares fit pulled by
        # them does not centre on zero: judged about the residuals' median. The floor keeps
        # noiseless data (a synthetic or retargeted motion with its feet exactly on a plane)
        # from calling rounding errors outliers and dropping a whole foot.
        centre = np.median(resid[keep])
        sigma = 1.4826 * np.median(np.abs(resid[keep] - centre)) + 1e-6 * leg_length
        new_keep = np.abs(resid - centre) <= OUTLIER_SIGMA * sigma
        for own in blocks:  # a foot never loses all its samples (its level would become
            if not new_keep[own].any():  # meaningless): keep its better half
                r = np.abs(resid[own] - centre)
                new_keep[own] = r <= np.median(r)
        if new_keep.sum() < design.shape[1] + 1 or np.array_equal(new_keep, keep) or \
                not _spreads(proj[new_keep], foot_idx[new_keep], len(feet), leg_length):
            break
        keep = new_keep
    d = len(dirs)
    slope = coef[:d] @ dirs if d else np.zeros(len(axes))
    levels_coef = coef[d:] - means @ slope  # back from each foot's mean to the origin
    levels = {foot: 0.0 for foot in feet}
    for k in present:
        levels[feet[k]] = float(levels_coef[k])
    missing = [f for f in feet if feet.index(f) not in present]
    if missing and present:
        fallback = float(np.median([levels[feet[k]] for k in present]))
        for f in missing:
            levels[f] = fallback
    tilt = float(np.degrees(np.arctan(np.linalg.norm(slope))))
    return PlaneGround(up, axes, slope, levels, tilt)


def _spread_dirs(centred: np.ndarray, leg_length: float) -> np.ndarray:
    """The horizontal directions (rows) along which ``centred`` (each foot's samples about its
    own mean) spread at least ``MIN_SPREAD_LEGLEN`` (about four standard deviations)."""
    evals, evecs = np.linalg.eigh(centred.T @ centred / max(len(centred), 1))
    return evecs[:, 4 * np.sqrt(np.maximum(evals, 0)) >= MIN_SPREAD_LEGLEN * leg_length].T


def _spreads(proj: np.ndarray, foot_idx: np.ndarray, n_feet: int, leg_length: float) -> bool:
    """Whether samples kept by the robust fit (``proj``: along the fitted directions) still
    spread along every one of them, each foot about its own kept mean. The outlier band is
    tight on a noiseless motion (a retargeted one): when most of a foot's samples are one
    standing pose, the band can keep only those, and a tilt along which they do not spread is
    then undetermined (normal equations singular to rounding, solved to any plane at all)."""
    if not proj.shape[1]:
        return True
    counts = np.bincount(foot_idx, minlength=n_feet)
    means = np.zeros((n_feet, proj.shape[1]))
    np.add.at(means, foot_idx, proj)
    means /= np.maximum(counts, 1)[:, None]
    return len(_spread_dirs(proj - means[foot_idx], leg_length)) == proj.shape[1]


def _least_squares(design: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Least-squares coefficients by the normal equations (a few unknowns, thousands of rows:
    several times cheaper than the SVD of ``lstsq``, and the columns are centred); ``lstsq``
    where they are singular or nearly so (a foot without samples leaves its column empty;
    samples that do not spread along a fitted tilt leave it undetermined: `solve` would then
    return any tilt without raising, where ``lstsq`` leaves that direction level)."""
    normal = design.T @ design
    if np.linalg.cond(normal) < 1e12:
        coef = np.linalg.solve(normal, design.T @ h)
        if np.isfinite(coef).all():
            return coef
    return np.linalg.lstsq(design, h, rcond=None)[0]
