"""Retargeting with constraints: a normalized motion on a new body, feet planted on the ground.

On a body with other proportions the free reconstruction lets stance feet drift (the girdles move
differently). The support constraints stored in the file fix that, analytically:

0. **Travel** scales by leg length (`travel_rule`): the root's path is stored in body sizes and
   the timing is kept, so a body twice the size travels twice as far in the same time; the
   factor and its basis are reported. On the source's own body nothing is changed at all.
1. **Footprints.** Each support phase of each leg gets one footprint, on the ground (the source's
   fitted plane, scaled), placed so that the stance wrist/ankle stands where the free one stood
   on average over the phase (the upper leg, which must reach it throughout, is asked the least).
2. **Posture rule** (the target's pattern decides what lies on the ground). From the footprint
   backwards along the foot's direction (the free foot's, on the ground, constant over the phase):
   plantigrade — phalanges and metapodial flat; digitigrade — phalanges flat, metapodial raised;
   unguligrade — both raised. A raised segment keeps its source pitch (median over the phase),
   but at least enough for its upper joint to stand ``RAISED_MIN_LEGLEN`` leg lengths above the
   ground. The whole distal part is fixed during the phase, so no joint of a stance foot slides.
3. **Body height** (MKM's h_root = min(h_original, h_reach)): where a stance wrist/ankle is out of
   reach of its shoulder/hip, the body is lowered by the smallest amount that makes every stance
   leg reach (smoothed, never raised).
4. **Swing.** The correction (constrained − free) of the wrist, phalanx and extremity fades out
   over the first half of the swing and in over the second (smoothstep), so the foot leaves and
   reaches its footprints without a jump and swings as in the source in between.
5. The elbow/knee comes from the two-sphere method in the stored half-plane; a leg that still
   cannot reach is clamped (`legs.two_sphere`) and counted.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d
from scipy.spatial.transform import Rotation

from ..core.intervals import run_list
from ..core.limbs import LIMBS
from ..core.normalized import STANCE, NormalizedMotion
from ..core.units import UNIT_TO_M
from .joint_rotations import to_world
from .leg_geometry import components, cross, inner, two_sphere, unit, wrist_from_scalars
from .leg_placement import LegPose, side_normal
from .patterns import PATTERNS
from .reconstruct import Reconstruction, Target, reconstruct, same_body

#: A raised joint of a stance foot stands at least this high (leg lengths) above the ground.
RAISED_MIN_LEGLEN = 0.08
#: Margin kept when lowering the body so that a stance leg reaches (fraction of its length).
REACH_MARGIN = 0.002
#: Smoothing of the body lowering (seconds).
LOWERING_SMOOTH_S = 0.05


def retarget(nm: NormalizedMotion, target: Target, pattern: str | None = None,
             units: str | None = None, body_pattern: str | None = None) -> Reconstruction:
    """``nm`` on ``target`` with planted feet and ``pattern`` (the user's choice; else
    ``body_pattern``, the posture the target shows in its own motion; else the source's).

    On the source's own body (`own_body`), unless another posture is asked for, this is the
    plain reconstruction (the identity, to rounding). ``units``: the target's length unit, for
    the travel report."""
    source_pattern = nm.pattern.get("pattern")
    if own_body(nm, target) and pattern in (None, source_pattern):
        out = reconstruct(nm, target)
        rule = travel_rule(nm, target.generic.body_size, nm.units, 1.0)
        rule.update(factor=1.0, basis="the source's own body")
        out.notes = ["the source's own body: rebuilt as it is (no constraint needed; "
                     f"travel factor 1, {rule['speed']:.4g} {rule['speed_unit']} kept)"]
        out.pattern, out.travel = source_pattern, rule
        return out
    pattern = pattern or body_pattern or source_pattern
    if pattern not in PATTERNS:
        pattern = "digitigrade"
    gt = target.generic
    scale = gt.body_size
    ground = _Ground(nm, scale)
    free = reconstruct(nm, target, channels=False)
    stance = {k: run_list(nm.support[:, j] == STANCE) for j, k in enumerate(LIMBS)}
    nm = replace(nm, arrays=dict(nm.arrays))
    rule = travel_rule(nm, scale, units, leg_sweep(free, gt, stance, ground))
    if rule["sweep"] != 1.0:
        root = nm.root_position
        along = root - _dot(root, ground.up)[:, None] * ground.up
        nm.arrays["root_position"] = root + (rule["sweep"] - 1.0) * (along - along[:1])
        free = reconstruct(nm, target, channels=False)
    feet = {k: _stance_feet(free, gt.legs[k], stance[k], ground, pattern) for k in LIMBS}
    raise_fore, raise_hind = _girdle_heights(nm, free, gt, ground, feet)
    _lift_body(nm, free, gt, ground, raise_fore, raise_hind, scale)
    free = reconstruct(nm, target, channels=False)
    drop = _lowering(free, gt, feet, ground.up, nm.fps)
    if np.any(drop > 0):
        nm.arrays["root_position"] = nm.root_position - drop[:, None] * ground.up / scale
        free = reconstruct(nm, target, channels=False)
    targets = {k: _with_swing(free, gt.legs[k], feet[k], ground) for k in LIMBS}

    signs: dict = {}

    def override(k, shoulder, rb, frames):
        pos, fixed = targets[k]
        return _leg_pose(k, shoulder, rb, nm.slice(frames), gt.legs[k],
                         ({j: p[frames] for j, p in pos.items()}, fixed[frames]), signs)

    out = reconstruct(nm, target, legs_override=override)
    out.notes.append(travel_note(rule))
    out.notes.append(f"feet planted on {sum(len(v) for v in stance.values())} support phases, "
                     f"posture {pattern}; "
                     f"girdles raised by {raise_fore:.3g} (fore) and {raise_hind:.3g} (hind), "
                     "then the body lowered by up to "
                     f"{float(drop.max()):.3g} to reach the footprints (target units)")
    out.lowering = drop
    out.pattern, out.travel = pattern, rule
    limited = {k: int(np.count_nonzero(v)) for k, v in out.swing_limited.items()}
    if any(limited.values()):
        out.notes.append("swing corrections pulled back within reach on "
                         + ", ".join(f"{k} {v}" for k, v in limited.items()) + " frames")
    return out


def own_body(nm: NormalizedMotion, target: Target) -> bool:
    """Whether ``target`` is the body the motion was captured on: the same joints in the same
    roles and the same bone lengths (within 1e-9 body sizes)."""
    sk = nm.skeleton
    tk = target.skeleton
    if sk is None or tuple(sk.names) != tuple(tk.names) or not same_body(nm, target):
        return False
    if not np.array_equal(sk.parents, tk.parents):
        return False
    lengths = np.linalg.norm(sk.offsets, axis=1), np.linalg.norm(tk.offsets, axis=1)
    return bool(np.abs(lengths[0] - lengths[1]).max() <= 1e-9 * nm.body_size)


def travel_rule(nm: NormalizedMotion, target_size: float, units: str | None,
                sweep: float) -> dict:
    """The travel-scaling rule: **by leg length, times the target's leg sweep**.

    The root's path is stored in body sizes (B, the mean shoulder/hip-extremity leg length) and
    the timing is kept frame for frame, so on a body of size B' the motion first travels B'/B
    times as far in the same time (the same speed in body sizes per second, stride length in
    leg lengths, duty factors and phases). That is then multiplied by ``sweep`` (`leg_sweep`,
    1 for the source's proportions): a body whose legs, at the source's leg angles, sweep less
    under it than the source's (no moving scapula, a shorter upper leg) covers less ground per
    stride. Returned with its figures: the factor (target length per source length, unit for
    unit when both units are known), the source's mean ground speed of the root (units/s), the
    target's, the speed in body sizes per second and the Froude number's factor (v'^2/L' over
    v^2/L: factor^2 / (B'/B))."""
    root = nm.root_position * nm.body_size
    up = _unit_rows(np.asarray(nm.ground.get("up", [0.0, 1.0, 0.0]), float))
    step = np.diff(root, axis=0)
    step = step - _dot(step, up)[:, None] * up
    duration = (nm.n_frames - 1) / nm.fps if nm.n_frames > 1 else 0.0
    speed = float(np.linalg.norm(step, axis=1).sum() / duration) if duration > 0 else 0.0
    ratio = target_size / nm.body_size
    src_m, tgt_m = UNIT_TO_M.get(nm.units), UNIT_TO_M.get(units or "")
    to_src = 1.0 if (units == nm.units or src_m is None or tgt_m is None) else tgt_m / src_m
    factor = ratio * sweep
    return {"factor": float(factor * to_src),
            "basis": "leg length (body size ratio) x the target's leg sweep",
            "leg_length_ratio": float(ratio * to_src), "sweep": float(sweep),
            "source_body_size": nm.body_size, "source_units": nm.units,
            "target_body_size": float(target_size), "target_units": units or "unknown",
            "speed": speed, "speed_unit": f"{nm.units}/s",
            "target_speed": speed * factor, "target_speed_unit": f"{units or 'units'}/s",
            "body_sizes_per_s": speed * sweep / nm.body_size,
            "froude_factor": float(sweep * sweep * ratio * to_src)}


def leg_sweep(free: Reconstruction, gt, stance, ground) -> float:
    """How far the target's wrists/ankles sweep under their shoulders/hips, against how far the
    shoulders/hips travel, over the support phases of the free reconstruction (the source's leg
    angles on the target's legs): the median over phases, within [0.25, 4]. The wrist is what
    the posture rule fixes in support (the whole distal part stands still), so the upper leg
    must reach it all through the phase: a body whose upper legs sweep less (no moving scapula,
    a digitigrade source whose wrist rolls forward over its paw) travels less per stride."""
    x = free.positions
    ratios = []
    for k in LIMBS:
        leg = gt.legs[k]
        sh, tip = x[:, leg.joints[0]], x[:, leg.joints[2]]
        for a, b in stance[k]:
            if b - a < 3:
                continue
            body = _flat(sh[b - 1] - sh[a], ground.up)
            if body > 0.05 * leg.full:
                ratios.append(_flat((tip[a] - sh[a]) - (tip[b - 1] - sh[b - 1]), ground.up)
                              / body)
    return float(np.clip(np.median(ratios), 0.25, 4.0)) if len(ratios) >= 2 else 1.0


def travel_note(rule: dict) -> str:
    return (f"travel scaled by {rule['factor']:.4g} ({rule['basis']}: body size "
            f"{rule['target_body_size']:.4g} {rule['target_units']} / "
            f"{rule['source_body_size']:.4g} {rule['source_units']}); speed "
            f"{rule['speed']:.4g} {rule['speed_unit']} -> {rule['target_speed']:.4g} "
            f"{rule['target_speed_unit']}, {rule['body_sizes_per_s']:.3g} body sizes/s; "
            f"leg-length ratio {rule['leg_length_ratio']:.4g} x leg sweep {rule['sweep']:.3g}; "
            f"Froude number x{rule['froude_factor']:.3g})")


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis of stored-layout vectors (..., 3)."""
    return np.sum(a * b, axis=-1)


def _unit_rows(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _flat(v: np.ndarray, up: np.ndarray) -> float:
    return float(np.linalg.norm(v - inner(v, up) * up))


def _girdle_heights(nm: NormalizedMotion, free: Reconstruction, gt, ground, feet):
    """How far to raise the target's fore and hind girdles (medians over support frames) so
    that each stands above its stance wrists/ankles as the source's did, in upper-leg lengths:
    the girdle height that transfers between morphologies is the upper leg's share above the
    wrist, since the distal part's height follows the target's own posture."""
    src_ground = _Ground(nm, 1.0)
    rb = nm.body_matrices()
    spine_index = {n: i for i, n in enumerate(nm.spine)}

    rbc = np.ascontiguousarray(rb.transpose(1, 2, 0))  # (3, 3, F)

    def world(v):  # stored (F, 3) body-frame vectors -> world (3, F)
        return to_world(rbc, components(v))

    out = {"F": [], "H": []}
    for j, k in enumerate(LIMBS):
        seg = [v for key, v in nm.morphology[k].items() if key != "joints"]
        src_upper, src_distal = (seg[0] + seg[1]) / nm.body_size, (seg[2] + seg[3]) / nm.body_size
        rel = nm.spine_points[:, spine_index[nm.spine_attach[k]]] + nm.girdle_offsets[:, j]
        shoulder = components(nm.root_position) + world(rel)
        s = components(np.minimum(nm.leg_scalars[:, j], 1.0))
        wrist, _, _ = wrist_from_scalars(shoulder, world(nm.leg_direction[:, j]),
                                         world(nm.plane_leg[:, j]), src_upper, src_distal, s)
        share = (src_ground.height(shoulder.T) - src_ground.height(wrist.T)) / src_upper
        leg = gt.legs[k]
        sh_free = ground.height(free.positions[:, leg.joints[0]])
        for a, b, wrist_t, _, _ in feet[k]:
            want = ground.height(wrist_t) + share[a:b] * leg.upper
            out[k[1]].append(want - sh_free[a:b])
    med = {g: float(np.median(np.concatenate(v))) if v else 0.0 for g, v in out.items()}
    return med["F"], med["H"]


def _lift_body(nm, free, gt, ground, raise_fore: float, raise_hind: float, scale: float):
    """Raise the hind girdle by translating the body and the fore girdle by pitching it about
    the hind girdle (in place, on ``nm``'s arrays)."""
    x = free.positions
    hind = 0.5 * (x[:, gt.legs["LH"].joints[0]] + x[:, gt.legs["RH"].joints[0]])
    fore = 0.5 * (x[:, gt.legs["LF"].joints[0]] + x[:, gt.legs["RF"].joints[0]])
    trunk = float(np.median(np.linalg.norm(fore - hind, axis=1)))
    rb = nm.body_matrices()
    angle = float(np.arcsin(np.clip((raise_fore - raise_hind) / max(trunk, 1e-12), -0.5, 0.5)))
    turn = Rotation.from_rotvec(rb[:, :, 2] * angle)  # about the body's right axis: nose up
    root = nm.root_position * scale
    root = hind + turn.apply(root - hind) + raise_hind * ground.up
    nm.arrays["root_position"] = root / scale
    nm.arrays["body_rotation"] = (turn * Rotation.from_matrix(rb)).as_quat(canonical=False)


class _Ground:
    """The source's ground plane, scaled to the target (y-up encoding axes)."""

    def __init__(self, nm: NormalizedMotion, scale: float):
        g = nm.ground
        self.up = _unit_rows(np.asarray(g.get("up", [0.0, 1.0, 0.0]), float))
        self.horizontal = np.asarray(g.get("horizontal", [[1.0, 0, 0], [0, 0, 1.0]]), float)
        self.slope = np.asarray(g.get("slope", [0.0, 0.0]), float)
        self.level = float(g.get("level", 0.0)) * scale
        if self.horizontal.shape != (2, 3) or self.slope.shape != (2,):
            self.horizontal = np.array([[1.0, 0, 0], [0, 0, 1.0]])
            self.slope = np.zeros(2)

    def height(self, p: np.ndarray) -> np.ndarray:
        """Height of points above the plane (along up; the plane is not vertical)."""
        return p @ self.up - (p @ self.horizontal.T) @ self.slope - self.level

    def project(self, p: np.ndarray) -> np.ndarray:
        """The point of the plane straight below (along up) ``p``."""
        return p - self.height(p)[..., None] * self.up

    def flat(self, v: np.ndarray) -> np.ndarray:
        """Unit direction of ``v`` along the ground (its slope included)."""
        h = v - _dot(v, self.up)[..., None] * self.up
        along = (h @ self.horizontal.T) @ self.slope
        return _unit_rows(h + along[..., None] * self.up)


def _stance_feet(free: Reconstruction, leg, phases, ground: _Ground, pattern: str):
    """Per support phase: the fixed extremity, phalanx and wrist positions."""
    x = free.positions
    j_sh, _, j_w, j_ph, j_x = leg.joints
    m, p = leg.lengths[2], leg.lengths[3]
    lift = RAISED_MIN_LEGLEN * leg.full
    out = []
    for a, b in phases:
        wrist_f = x[a:b, j_w]
        direction = ground.flat(np.mean(x[a:b, j_x] - wrist_f, axis=0))
        if not np.all(np.isfinite(direction)) or not np.any(direction):
            direction = ground.flat(np.mean(x[a:b, j_x] - x[a:b, j_sh], axis=0))
        # The segments' plane: along the ground, and its perpendicular in the vertical plane
        # (on a slope "flat" means along the slope).
        up = unit(ground.up - inner(ground.up, direction) * direction)[0]
        if j_ph is None:  # one rigid distal segment
            pitch = _pitch(x[a:b, j_x] - wrist_f, up, m, lift, raised=pattern != "plantigrade")
            wrist = -m * (np.cos(pitch) * direction - np.sin(pitch) * up)
            phal = None
        else:
            ph_f = x[a:b, j_ph]
            beta = _pitch(x[a:b, j_x] - ph_f, up, p, lift, raised=pattern == "unguligrade")
            phal = -p * (np.cos(beta) * direction - np.sin(beta) * up)
            lift_w = max(lift - p * np.sin(beta), 0.0) if pattern == "unguligrade" else lift
            alpha = _pitch(ph_f - wrist_f, up, m, lift_w, raised=pattern != "plantigrade")
            wrist = phal - m * (np.cos(alpha) * direction - np.sin(alpha) * up)
        # The footprint: the foot put down where the free wrist/ankle stood on average, so
        # that the upper leg, which must reach it all through the phase, is asked the least.
        tip = ground.project(np.mean(wrist_f, axis=0) - wrist)
        out.append((a, b, tip + wrist, None if phal is None else tip + phal, tip))
    return out


def _pitch(seg: np.ndarray, up: np.ndarray, length: float, lift: float, raised: bool) -> float:
    """A stance segment's angle below the horizontal: 0 when it lies flat; when raised, its
    source pitch (median) but at least the angle that lifts its top by ``lift``."""
    if not raised:
        return 0.0
    d = _unit_rows(seg)
    source = float(np.median(np.arcsin(np.clip(-(d @ up), -1.0, 1.0))))
    least = float(np.arcsin(min(1.0, lift / length))) if length > 0 else 0.0
    return float(np.clip(max(source, least), 0.0, np.pi / 2))


def _lowering(free: Reconstruction, gt, feet, up: np.ndarray, fps: float) -> np.ndarray:
    """Per frame, how far the body must come down for every stance wrist to be in reach."""
    n = len(free.positions)
    need = np.zeros(n)
    for k in LIMBS:
        leg = gt.legs[k]
        reach = leg.upper * (1.0 - REACH_MARGIN)
        sh = free.positions[:, leg.joints[0]]
        for a, b, wrist, _, _ in feet[k]:
            v = sh[a:b] - wrist
            vu = v @ up
            horiz2 = np.maximum(_dot(v, v) - vu * vu, 0.0)
            ok = horiz2 <= reach * reach
            delta = vu - np.sqrt(np.maximum(reach * reach - horiz2, 0.0))
            delta = np.where(ok, np.maximum(delta, 0.0), 0.0)
            need[a:b] = np.maximum(need[a:b], delta)
    if not np.any(need > 0):
        return need
    width = max(1, int(round(LOWERING_SMOOTH_S * fps)))
    held = maximum_filter1d(need, size=2 * width + 1, mode="nearest")
    return np.maximum(gaussian_filter1d(held, width / 2.0, mode="nearest"), need)


def _with_swing(free: Reconstruction, leg, phases, ground: _Ground):
    """Target wrist, phalanx and extremity for every frame: fixed in support; in swing the free
    positions plus a correction that fades out from the last support over the first half of
    the swing and fades in toward the next one over the second half (smoothstep weights), so
    that the foot leaves and reaches its footprints without a jump and swings like the source
    in between; a swinging foot is kept above the ground."""
    x = free.positions
    j_w, j_ph, j_x = leg.joints[2], leg.joints[3], leg.joints[4]
    joints = [j_w, j_x] + ([j_ph] if j_ph is not None else [])
    n = len(x)
    fixed_mask = np.zeros(n, bool)
    corr = {j: np.zeros((n, 3)) for j in joints}
    for a, b, wrist, phal, tip in phases:
        fixed = {j_w: wrist, j_x: tip}
        if j_ph is not None:
            fixed[j_ph] = phal
        for j in joints:
            corr[j][a:b] = fixed[j] - x[a:b, j]
        fixed_mask[a:b] = True
    w_prev, i_prev, w_next, i_next = _swing_weights(fixed_mask)
    out = {}
    for j in joints:
        c = corr[j]
        blend = w_prev[:, None] * c[i_prev] + w_next[:, None] * c[i_next]
        out[j] = x[:, j] + np.where(fixed_mask[:, None], c, blend)
    below = np.minimum.reduce([np.minimum(ground.height(out[j]), 0.0) for j in joints])
    if np.any(below < 0):
        lift = np.where(fixed_mask, 0.0, -below)[:, None] * ground.up
        for j in joints:
            out[j] = out[j] + lift
    return out, fixed_mask


def _swing_weights(fixed: np.ndarray):
    """Per frame: weight and frame of the last fixed frame before it and of the next one after
    it (smoothstep over each half of the gap; 0 where there is none)."""
    n = len(fixed)
    frames = np.arange(n)
    idx = np.where(fixed, frames, -1)
    prev = np.maximum.accumulate(idx)
    nxt = np.where(fixed, frames, n)
    nxt = np.minimum.accumulate(nxt[::-1])[::-1]
    has_prev, has_next = prev >= 0, nxt < n
    gap = np.where(has_prev & has_next, nxt - prev, 0)
    # Without a neighbour on one side, the half-gap is the distance to the other side.
    half = np.where(gap > 0, gap / 2.0, np.where(has_prev, frames - prev, nxt - frames) + 1.0)
    half = np.maximum(half, 1.0)

    def smooth(v):
        v = np.clip(v, 0.0, 1.0)
        return v * v * (3.0 - 2.0 * v)

    w_prev = np.where(has_prev, smooth(1.0 - (frames - prev) / half), 0.0)
    w_next = np.where(has_next, smooth(1.0 - (nxt - frames) / half), 0.0)
    return w_prev, np.clip(prev, 0, n - 1), w_next, np.clip(nxt, 0, n - 1)


def _leg_pose(k, shoulder, rb, nm: NormalizedMotion, leg, targets, signs: dict) -> LegPose:
    """The leg through the target wrist/phalanx/extremity, from the realized shoulder/hip
    (component-major: shoulder (3, F), rb (3, 3, F); the targets are stored-layout (F, 3))."""
    pos, fixed = targets
    j_w, j_ph, j_x = leg.joints[2], leg.joints[3], leg.joints[4]
    li = LIMBS.index(k)
    wrist, tip = components(pos[j_w]), components(pos[j_x])
    # Keep every segment at its length: the wrist within reach of the shoulder, the extremity
    # within reach of the wrist (swing corrections may ask for a little more).
    v, d = unit(wrist - shoulder)
    out_of_reach = d > leg.upper * (1 + 1e-9)
    wrist = np.where(out_of_reach, shoulder + v * leg.upper, wrist)
    u, dd = unit(tip - wrist)
    far = dd > leg.distal * (1 + 1e-9)
    if leg.joints[3] is None:
        tip = wrist + u * leg.distal  # rigid distal segment
    else:
        tip = np.where(far, wrist + u * leg.distal, tip)
    plane_upper = to_world(rb, components(nm.plane_upper[:, li]))
    elbow, c1 = two_sphere(shoulder, wrist, leg.lengths[0], leg.lengths[1], plane_upper)
    phalanx = None
    left = -rb[:, 2]
    if j_ph is not None:
        hint = components(pos[j_ph]) - wrist
        phalanx, c2 = two_sphere(wrist, tip, leg.lengths[2], leg.lengths[3], hint)
        c1 = c1 | c2
        distal_normal = cross(unit(tip - wrist)[0], unit(phalanx - wrist)[0])
    else:
        distal_normal = cross(unit(tip - shoulder)[0], unit(wrist - shoulder)[0])
    upper_normal = cross(unit(wrist - shoulder)[0], unit(elbow - shoulder)[0])
    # In support an unreachable footprint is a clamp; in swing the correction is only a
    # preference, and pulling the wrist/ankle back in reach is the rule, counted apart.
    return LegPose(elbow, wrist, phalanx, tip, side_normal(upper_normal, left, signs, (k, "upper")),
                   side_normal(distal_normal, left, signs, (k, "distal")),
                   c1 | ((out_of_reach | far) & fixed), limited=(out_of_reach | far) & ~fixed)
