"""The ground each girdle meets (docs/engine.md, "Terrain").

An animal on a slope, a flight of stairs or a bumpy field carries its trunk along the ground its
feet meet: the girdles keep their height over the ground under them, so the trunk pitches with
a slope and rolls with a side slope, and the legs keep their own posture. Per leg, the ground
under its girdle joint is the terrain there averaged over the leg's reach along the body's
heading (a triangle of half-width GROUND_WINDOW leg lengths: weights ¼, ½, ¼), followed by a
critically damped follower (GROUND_OMEGA): a step of a stair is met as the slope of its flight,
without a jump. The place stage then brings each girdle to its ground (the hind one and the
root by translation, the fore one by a pitch about it, `Adaptation._lower_rigidly`), rolls the
trunk by the difference of its left and right grounds, and each foot's stance stands on its
leg's ground (the contacts measure the motion's heights from it).
"""

from __future__ import annotations

import numpy as np

from ..core.workspace import apply, count

#: Half-width of the window the ground under a girdle is averaged over, along the heading (leg
#: lengths): the feet land within about this of their girdle.
GROUND_WINDOW = 0.3
#: The girdles' ground follows the averaged terrain as a critically damped follower of this
#: angular frequency (rad/s).
GROUND_OMEGA = 15.0
#: The trunk rolls at most to this sine (the terrain's side slope under the girdles).
MAX_ROLL_SIN = 0.5


class Ground:
    """The girdles' ground, for `runtime.Crowd` (its terrain, girdles, `_window`, `_width`,
    `_ground`, `_ground_v`, `_heading` and `_dt`; `Adaptation._lower_rigidly`)."""

    def _girdle_grounds(self, ws, girdles: np.ndarray, body: np.ndarray) -> np.ndarray:
        """The terrain under each girdle joint (``girdles`` (3, 4, C), world, only x and z read)
        averaged along the body's heading (its forward axis on the ground plane, into
        ``_heading`` (2, C)): ¼ at −w, ½ at the joint, ¼ at +w, w = GROUND_WINDOW leg lengths;
        and its slope along the heading, (T(+w) − T(−w)) / 2w: (2, 4, C), ground and slope."""
        shape = girdles.shape[1:]
        c = shape[1]
        f = self._heading  # the forward axis on the ground plane, unit
        f[0] = body[0, 0]
        f[1] = body[2, 0]
        n = np.multiply(f[0], f[0], out=ws("n", (c,)))
        n += np.multiply(f[1], f[1], out=ws("n2", (c,)))
        np.sqrt(n, out=n)
        np.maximum(n, 1e-300, out=n)
        f /= n
        out = ws("ground", (2,) + shape)
        np.multiply(self.terrain(girdles[0], girdles[2], ws=ws.sub("terrain")), 0.5, out=out[0])
        out[1] = 0.0
        for sign in (-1.0, 1.0):
            x = apply(np.multiply, self._window, f[0], ws("dx", shape))
            x *= sign
            x += girdles[0]
            z = apply(np.multiply, self._window, f[1], ws("dz", shape))
            z *= sign
            z += girdles[2]
            h = self.terrain(x, z, ws=ws.sub("terrain"))
            if sign > 0:
                out[1] += h
            else:
                out[1] -= h
            h *= 0.25
            out[0] += h
        out[1] /= self._window
        out[1] *= 0.5
        return out

    def _follow_ground(self, ws, ground: np.ndarray, moved: np.ndarray) -> np.ndarray:
        """The girdles' ground and slope (2, 4, C) followed by a critically damped follower of
        their value and rate, x'' = ω²(ground − x) + 2ω(rate − x') (ω = GROUND_OMEGA,
        semi-implicit Euler), from where they were (the first step: at the ground): the
        ground's rate is its slope times the body's speed along its heading (``moved``, the
        root's move this step), so that a body climbing a slope does not trail below its
        ground (a follower of the value alone lags 2·rate/ω: 2.3 cm at a trot up 12 deg); the
        slope's rate is taken as 0. In place on the crowd's state (``_ground``,
        ``_ground_v``)."""
        x, v, dt = self._ground, self._ground_v, self._dt
        if dt <= 0.0:
            np.copyto(x, ground)
            v.fill(0.0)
            return x
        w = GROUND_OMEGA
        c = moved.shape[1]
        speed = np.multiply(moved[0], self._heading[0], out=ws("speed", (c,)))
        speed += np.multiply(moved[2], self._heading[1], out=ws("speed_z", (c,)))
        speed /= dt
        a = np.subtract(ground, x, out=ws("a", x.shape))
        a *= w * w
        rate = ws("rate", x.shape)  # (ground's rate, 0) − x'
        apply(np.multiply, ground[1], speed, rate[0])
        rate[1] = 0.0
        rate -= v
        rate *= 2.0 * w
        a += rate
        a *= dt
        v += a
        x += np.multiply(v, dt, out=a)
        return x

    def _tilt(self, ws, root, body, girdles, ground, base) -> None:
        """The body (root, frame, girdles, in place) tilted with the girdles' ``ground`` (4,
        C): rolled by its side slope (`_roll_rigidly`), then its fore girdle brought to its
        ground by a pitch about the hind one (whose ground, ``base``, the root already stands
        over)."""
        c = root.shape[1]
        # (each only where a character needs it: the identity turn keeps every value, to
        # rounding; the compiled twin decides per character)
        if count(np.not_equal(self._side_slope(ws, ground), 0.0, out=ws("rolls", (c,), bool))):
            self._roll_rigidly(ws.sub("roll"), root, body, girdles, ground)
        drop = ws("drop", (2, c))  # (−(fore − base), 0)
        np.add(ground[0], ground[1], out=drop[0])
        drop[0] *= 0.5
        drop[0] -= base
        np.negative(drop[0], out=drop[0])
        drop[1] = 0.0
        if count(np.not_equal(drop[0], 0.0, out=ws("pitches", (c,), bool))):
            self._lower_rigidly(ws.sub("pitch"), root, body, girdles, drop)

    def _tip_ground(self, ws, ext, shoulder) -> np.ndarray:
        """The ground each foot's motion stands on under its tip (4, C): its stance ground
        (``_stance_ground``: its girdle's ground plus its stance height) carried to the tip
        along its girdle's ground slope, + ((tip − girdle joint) · heading) · slope."""
        shape = ext.shape[1:]
        along = np.subtract(ext[0], shoulder[0], out=ws("along", shape))
        apply(np.multiply, along, self._heading[0], along)
        d = np.subtract(ext[2], shoulder[2], out=ws("d", shape))
        apply(np.multiply, d, self._heading[1], d)
        along += d
        along *= self._ground[1]
        return np.add(self._stance_ground, along, out=ws("base", shape))

    def _side_slope(self, ws, ground) -> np.ndarray:
        """½ Σ over the girdles of (left − right ground) / their width (C,)."""
        c = ground.shape[1]
        sin = np.subtract(ground[0], ground[1], out=ws("side_slope", (c,)))
        sin /= self._width[0]
        side = np.subtract(ground[2], ground[3], out=ws("side_hind", (c,)))
        side /= self._width[1]
        sin += side
        sin *= 0.5
        return sin

    def _roll_rigidly(self, ws, root, body, girdles, ground) -> None:
        """The body rolled rigidly about its forward axis through its girdles' middle (in
        place), by the side slope of the girdles' ``ground`` (4, C): sin = ½ Σ over the girdles
        of (left − right) / their width, clipped to ±MAX_ROLL_SIN (positive raises the left
        side); the girdles put back on the body."""
        c = root.shape[1]
        sin = np.clip(self._side_slope(ws, ground), -MAX_ROLL_SIN, MAX_ROLL_SIN,
                      out=ws("sin", (c,)))
        pivot = np.add(girdles[:, 0], girdles[:, 1], out=ws("pivot", (3, c)))
        pivot += girdles[:, 2]
        pivot += girdles[:, 3]
        pivot *= 0.25
        axis = ws("axis", (3, c))
        axis[...] = body[:, 0]
        self._turn_body(ws, root, body, girdles, pivot, axis, sin)


def widths(girdles: np.ndarray) -> np.ndarray:
    """Each girdle's width (2, C: fore, hind): the distance of its left and right joints in the
    rest pose (``girdles`` (3, 4, C), body frame), at least 1e-9."""
    fore = np.linalg.norm(girdles[:, 0] - girdles[:, 1], axis=0)
    hind = np.linalg.norm(girdles[:, 2] - girdles[:, 3], axis=0)
    return np.maximum(np.stack([fore, hind]), 1e-9)




#: A slope steeper than this is beyond a body (degrees): the trunk pitches with the ground at
#: most to a sine of 0.5 (`Adaptation._lower_rigidly`), and its own stance takes some of that.
MAX_SLOPE_DEG = 25.0
#: A height map whose rise within the reach of a girdle's ground (GROUND_WINDOW leg lengths)
#: is more than this many leg lengths is beyond the body's legs: its feet may not reach.
MAX_STEP_LEGLEN = 0.5


def beyond_reach(terrain, name: str, leg: float,
                 rises: dict | None = None) -> tuple[list[str], list[str]]:
    """What of ``terrain`` a body of leg length ``leg`` (``name``'s) cannot walk: (errors,
    warnings). A `Slope` steeper than MAX_SLOPE_DEG is an error (the trunk would not follow
    it: the legs would pass through the ground or hang off it); a `HeightMap` rising more than
    MAX_STEP_LEGLEN leg lengths within GROUND_WINDOW leg lengths, a warning (its feet may not
    reach). ``rises`` (a dict kept across the calls on one terrain) keeps the map's rise per
    window: a crowd's bodies share a few windows, and one window's filters take ~1.5 ms on a
    200 x 200 map."""
    from .terrain import HeightMap, Slope

    if isinstance(terrain, Slope):
        if abs(terrain.slope_deg) > MAX_SLOPE_DEG:
            return [f"a slope of {terrain.slope_deg:g} deg is beyond what {name} can walk "
                    f"(at most {MAX_SLOPE_DEG:g} deg: the trunk pitches with the ground up to "
                    "30 deg, its own stance takes some of it)"], []
        return [], []
    if not isinstance(terrain, HeightMap):
        return [], []
    reach = GROUND_WINDOW * leg
    size = 2 * max(1, int(round(reach / terrain.cell))) + 1
    rises = {} if rises is None else rises
    if size not in rises:
        rises[size] = _map_rise(terrain, size)
    rise = rises[size]
    if rise > MAX_STEP_LEGLEN * leg:
        return [], [f"terrain: a rise of {rise:.3g} within {reach:.3g} ({rise / leg:.2f} of "
                    f"{name}'s leg length, at most {MAX_STEP_LEGLEN:g}): its feet may not "
                    "reach"]
    return [], []


def _map_rise(terrain, size: int) -> float:
    """The largest rise of a `HeightMap` within a window of ``size`` × ``size`` cells."""
    from scipy.ndimage import maximum_filter, minimum_filter

    h = np.asarray(terrain.heights, float)
    return float((maximum_filter(h, size) - minimum_filter(h, size)).max())
