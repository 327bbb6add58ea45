"""Despiking of pose tracks and smoothed velocities (Savitzky-Golay derivatives), row by row.

The Savitzky-Golay first derivative of a local quadratic is written here in numpy
(`savgol_deriv_coeffs`, `savgol_deriv`: the same numbers as scipy.signal's ``savgol_coeffs`` and
``savgol_filter(..., mode="interp")``, tested against them): importing scipy.signal costs ~2.3 s
of CPU (it pulls scipy.stats, scipy.spatial, scipy.interpolate), paid by every detect, classify
and analyze for three lines of least squares.
"""

from __future__ import annotations

import numpy as np

from .foot_points import BLOCK_FRAMES


def savgol_deriv_coeffs(window: int, delta: float) -> np.ndarray:
    """The taps of the Savitzky-Golay first derivative (polynomial order 2, odd ``window``) at
    the window's centre, in dot order (``coeffs @ x[i - h:i + h + 1]``): by symmetry the
    quadratic term drops out and the tap at offset k is k / (Σ k²) / delta."""
    h = window // 2
    k = np.arange(-h, h + 1, dtype=float)
    return k / (k @ k) / delta


def savgol_deriv(x: np.ndarray, window: int, delta: float) -> np.ndarray:
    """The Savitzky-Golay first derivative (order 2) of each row of ``x`` (rows, n), as
    ``scipy.signal.savgol_filter(x, window, 2, deriv=1, delta=delta, axis=-1)``: the taps inside,
    and at each end the derivative of the quadratic fitted to the first (last) ``window``
    samples, at the ``window // 2`` samples nearer the end ("interp" mode)."""
    n, h = x.shape[-1], window // 2
    coeffs = savgol_deriv_coeffs(window, delta)
    out = np.empty(x.shape)
    body = out[..., h:n - h]
    body[...] = 0.0
    term = np.empty(body.shape)
    for i, c in enumerate(coeffs):
        if i != h:  # the centre tap is zero
            body += np.multiply(x[..., i:i + n - 2 * h], c, out=term)
    t = np.arange(window, dtype=float)
    vander = np.stack([np.ones(window), t, t * t], axis=1)  # (window, 3)
    fit = np.linalg.pinv(vander)  # (3, window): least-squares coefficients of each end
    for ends, at in ((x[..., :window], np.arange(h)), (x[..., n - window:], np.arange(h + 1, window))):
        a = ends @ fit.T  # (rows, 3): c0 + c1 t + c2 t²
        d = (a[..., 1:2] + 2 * a[..., 2:3] * at) / delta
        if at[0] == 0:
            out[..., :h] = d
        else:
            out[..., n - h:] = d
    return out


def despike_tracks(pos: np.ndarray, conf: np.ndarray) -> np.ndarray:
    """Three-sample running median per coordinate: pose estimators jump for a single frame
    (a hoof taken for its neighbour), which would read as a burst of speed. NaNs stay NaN,
    and a sample clearly surer than both its neighbours (a keyframe between filled samples)
    is theirs to follow, not to be replaced by them."""
    from scipy.ndimage import median_filter

    out = pos.copy()
    finite = np.isfinite(pos)
    filled = np.where(finite, pos, 0.0)
    med = median_filter(filled, size=(3, 1, 1), mode="nearest")
    # only where the three samples are all known
    ok = finite & np.roll(finite, 1, 0) & np.roll(finite, -1, 0)
    c = np.nan_to_num(conf)
    neighbours = np.maximum(np.roll(c, 1, 0), np.roll(c, -1, 0))
    ok &= ~(c >= neighbours + 0.05)[:, :, None]
    out[ok] = med[ok]
    return out


def velocity_of(p: np.ndarray, fps: float, smooth_s: float) -> np.ndarray:
    """Savitzky-Golay derivative (units/s) of (F, columns) positions, column by column: gaps
    are bridged by interpolation for the filter, then restored as NaN."""
    return velocity_rows(p.T, fps, smooth_s).T


def velocity_rows(p: np.ndarray, fps: float, smooth_s: float) -> np.ndarray:
    """`velocity_of` of (rows, F) series, row by row (contiguous rows: the fast layout)."""
    n = p.shape[-1]
    if n < 3:
        return np.full(p.shape, np.nan)
    gaps = ~np.isfinite(p.sum(axis=-1))  # a row with any gap (NaN-propagating sum)
    filled = np.array(p) if gaps.any() else np.ascontiguousarray(p)  # (gaps filled in a copy)
    if gaps.any():
        t = np.arange(n)
        for c in np.flatnonzero(gaps):
            ok = np.isfinite(p[c])
            if ok.sum() >= 2:
                filled[c] = np.interp(t, t[ok], p[c, ok])
    window = max(3, int(round(smooth_s * fps)) | 1)
    window = min(window, n if n % 2 else n - 1)
    if window == 3:  # Savitzky-Golay (3, 2) is the central difference: no filter call needed
        out = np.empty(p.shape)
        np.subtract(filled[:, 2:], filled[:, :-2], out=out[:, 1:-1])
        out[:, 1:-1] *= fps / 2
        out[:, 0] = (-3 * filled[:, 0] + 4 * filled[:, 1] - filled[:, 2]) * (fps / 2)
        out[:, -1] = (3 * filled[:, -1] - 4 * filled[:, -2] + filled[:, -3]) * (fps / 2)
    else:
        out = savgol_deriv(filled, window, 1.0 / fps)
    if gaps.any():
        out[gaps] = np.where(np.isfinite(p[gaps]), out[gaps], np.nan)
    return out


def picked_velocity(coords: np.ndarray, columns: np.ndarray, picked: np.ndarray, fps: float,
                     smooth_s: float, complete: bool | None = None) -> np.ndarray:
    """``velocity_of`` of every point of ``coords`` (M, dims, F), taken at ``columns`` (c, F):
    the velocity of the point chosen in each frame (each foot's lowest), (c, dims, F).
    ``picked`` (c, dims, F) holds the chosen points' coordinates; ``complete``: whether
    ``coords`` has no gap (checked here when not given).

    The Savitzky-Golay derivative is a fixed linear filter inside the signal, so on complete
    data it runs on the chosen series themselves, and only the few frames where the choice
    changes within the filter's window are redone from the points they need (an hour of
    capture would otherwise filter every foot point in full); the edges, where the filter fits
    its end windows, and data with gaps take the full path."""
    m, dims, n = coords.shape
    window = min(max(3, int(round(smooth_s * fps)) | 1), n if n % 2 else n - 1)
    half = window // 2
    if complete is None:
        complete = bool(np.isfinite(coords.sum()))

    def filtered(part):  # (M, dims, f) -> the full filter of every point, same shape
        return velocity_rows(part.reshape(m * dims, -1), fps, smooth_s).reshape(part.shape)

    def chosen_of(full, cols):  # (M, dims, f), (c, f) -> (c, dims, f)
        return np.moveaxis(full[cols, :, np.arange(cols.shape[1])], 1, 2)

    if n < 2 * window or not complete:
        return np.ascontiguousarray(chosen_of(filtered(coords), columns))
    coeffs = savgol_deriv_coeffs(window, 1.0 / fps)
    taps = [i for i in range(window) if i != half]  # the centre tap of a derivative is zero
    inner = n - 2 * half
    out = np.empty(picked.shape)
    body = out[..., half:n - half]
    term = np.empty(picked.shape[:-1] + (min(inner, BLOCK_FRAMES),))
    for a in range(0, inner, BLOCK_FRAMES):  # block by block: the term stays in cache
        b = min(a + BLOCK_FRAMES, inner)
        part, t = body[..., a:b], term[..., :b - a]
        np.multiply(picked[..., taps[0] + a:taps[0] + b], coeffs[taps[0]], out=part)
        for i in taps[1:]:
            part += np.multiply(picked[..., i + a:i + b], coeffs[i], out=t)
    chosen = columns[:, half:n - half]  # (c, inner)
    mixed = np.zeros(chosen.shape, bool)
    for i in taps:
        mixed |= columns[:, i:i + inner] != chosen
    j, f = np.divmod(np.flatnonzero(mixed), inner)  # (flat: faster than nonzero's pairs)
    col = chosen[j, f]
    exact = np.zeros((len(f), dims))
    for i in taps:
        exact += coords[col, :, f + i] * coeffs[i]
    body[j, :, f] = exact
    for edge in (slice(0, window), slice(n - window, n)):  # the filter's own end fits
        ends = chosen_of(filtered(coords[..., edge]), columns[:, edge])  # (c, dims, window)
        keep = slice(0, half) if edge.start == 0 else slice(window - half, window)
        out[..., edge][..., keep] = ends[..., keep]
    return out
