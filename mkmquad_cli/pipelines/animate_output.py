"""What `mkmquad animate` writes of a run: one BVH per character, and the metrics measured on
what was written (docs/engine.md, "Quality measured from the output")."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..core.errors import MkmquadError
from ..core.limbs import LIMBS
from ..core.motion import Motion
from ..encode.joint_rotations import continuous_euler, euler_from_quaternions
from ..engine.terrain import terrain_from
from .animate import Animation


def character_motion(an: Animation, c: int) -> Motion:
    """Character ``c``'s recorded pose as a BVH motion on its own skeleton, from the step's
    local joint rotations (`engine.pose`): the root's position and rotation and every leg
    joint's rotation as the step computed them, every other joint (trunk, head, tail, a
    scapula) in its reference pose; the Euler angles continuous from frame to frame."""
    return Motion(an.targets[c].skeleton, _channel_values(an, [c])[0], 1.0 / an.scenario.fps,
                  source=str(an.scenario.source))


def _channel_values(an: Animation, chars: list[int]) -> np.ndarray:
    """The BVH channels (len(chars), F, channels) of characters that share one target."""
    plan = _channel_plan(an.targets[chars[0]])
    n, f = len(chars), an.frames
    values = np.empty((n, f, an.targets[chars[0]].skeleton.n_channels))
    values[:, :, plan.constant_cols] = plan.constant_values
    root = an.root[:, :, chars][:, plan.root_axes]  # (F, axes, n)
    rotations = an.rotations[..., chars]  # (the characters first: one copy of theirs)
    values[:, :, plan.root_cols] = root.transpose(2, 0, 1)
    for seq, slots, cols in plan.driven:
        q = rotations[:, :, slots]  # (F, 4, S, n)
        q = np.ascontiguousarray(q.transpose(1, 0, 2, 3))
        angles = continuous_euler(euler_from_quaternions(q, seq), seq)  # (F, S, n, 3)
        values[:, :, cols] = angles.transpose(2, 0, 1, 3).reshape(n, f, -1)
    return values


@dataclass(frozen=True)
class _ChannelPlan:
    """Where a skeleton's BVH channels come from: the root's position channels (columns and
    axes), per rotation order the driven joints' slots and columns (three per slot, in the
    order's axes), and the constant channels (offsets, reference rotations) with values."""

    root_cols: np.ndarray
    root_axes: np.ndarray
    driven: tuple
    constant_cols: np.ndarray
    constant_values: np.ndarray


@lru_cache(maxsize=256)
def _channel_plan(target) -> _ChannelPlan:
    from scipy.spatial.transform import Rotation

    from ..encode.joint_rotations import rotation_sequence
    from ..engine.pose import constant_locals, driven

    sk = target.skeleton
    slots, constant = driven(target), constant_locals(target)
    root_cols, root_axes, const_cols, const_vals, by_seq = [], [], [], [], {}
    for i in range(len(sk)):
        start = sk.channel_start[i]
        for k, ch in enumerate(sk.channels[i]):
            if ch.endswith("position"):
                axis = "XYZ".index(ch[0].upper())
                if i == 0:
                    root_cols.append(start + k)
                    root_axes.append(axis)
                else:
                    const_cols.append(start + k)
                    const_vals.append(sk.offsets[i, axis])
        seq, cols = rotation_sequence(sk, i)
        if not cols:
            continue
        if i in slots:
            entry = by_seq.setdefault(seq, ([], []))
            entry[0].append(slots[i])
            entry[1].extend(cols)
        else:
            const_cols.extend(cols)
            const_vals.extend(Rotation.from_matrix(constant[i]).as_euler(seq, degrees=True))
    return _ChannelPlan(np.array(root_cols, int), np.array(root_axes, int),
                        tuple((seq, np.array(s, int), np.array(c, int))
                              for seq, (s, c) in by_seq.items()),
                        np.array(const_cols, int), np.array(const_vals, float))


def write_outputs(an: Animation, output: Path) -> list[Path]:
    """One BVH per character, at `output_paths`; or, for a ``.glb``, the whole crowd in that
    one glTF binary (`animate_gltf`; the metrics then measure the BVH motions of the same
    rotations)."""
    if output.suffix.lower() == ".glb":
        from .animate_gltf import write_gltf

        an.gltf_units = write_gltf(an, output)
        motions = [None] * len(an.names)
        for chars in _by_body(an):
            for c, motion in zip(chars, _group_motions(an, chars), strict=True):
                motions[c] = motion
        an.written.extend(motions)
        return [output]
    from ..io.atomic import atomic_files
    from ..io.bvh import bvh_text_header
    from ..io.bvh_text import bvh_chunks, rows_text

    where = output_paths(an.names, output)
    paths = {}
    with atomic_files() as write:  # (the files appear together, flushed by one sync)
        for chars in _by_body(an):  # characters of one body: their channels and text at once
            hierarchy = bvh_text_header(an.targets[chars[0]].skeleton)
            motions = _group_motions(an, chars)
            f = an.frames
            text = rows_text(np.concatenate([m.values for m in motions])) if f else None
            for i, (c, motion) in enumerate(zip(chars, motions, strict=True)):
                path = where[c]
                write(path, bvh_chunks(motion, hierarchy, None if text is None else
                                       text[i * f:(i + 1) * f]))
                paths[c] = (path, motion)
    an.written.extend(paths[c][1] for c in range(len(an.names)))
    return [paths[c][0] for c in range(len(an.names))]


#: Characters whose channels are computed and formatted together: at most 64, and their
#: channel values at most GROUP_BYTES. A group's arrays (the values, their copies, the Euler
#: angles, the text) are freed before the next group's: under glibc's mmap threshold (32 MB at
#: most) the next group reuses them from the heap, where larger ones are fresh pages for every
#: group, which the kernel clears (64 characters of 600 frames, ~30 MB a group: the page
#: clearing was 40% of a 1,000-character animate's CPU, 23% at 8 a group; the write 3.2 -> 2.3 s).
GROUP = 64
GROUP_BYTES = 4 << 20


def _group_motions(an: Animation, chars: list[int]) -> list[Motion]:
    """The BVH motions of characters that share one target (`_channel_values`)."""
    values = _channel_values(an, chars)
    return [Motion(an.targets[c].skeleton, values[i], 1.0 / an.scenario.fps,
                   source=str(an.scenario.source)) for i, c in enumerate(chars)]


def _by_body(an: Animation) -> list[list[int]]:
    """The characters in groups sharing one target (at most GROUP, and GROUP_BYTES of channel
    values), in order of the first."""
    groups: dict[int, list[int]] = {}
    for c, t in enumerate(an.targets):
        groups.setdefault(id(t), []).append(c)
    out = []
    for g in groups.values():
        per_character = max(an.frames, 1) * an.targets[g[0]].skeleton.n_channels * 8
        k = int(np.clip(GROUP_BYTES // per_character, 1, GROUP))
        out += [g[i:i + k] for i in range(0, len(g), k)]
    return out


#: The longest file name written (a file system takes 255 bytes; the temp file beside it,
#: `io.atomic`, adds a pid and a random part).
MAX_NAME_BYTES = 200


def output_paths(names, output: Path) -> list[Path]:
    """Where each character's BVH goes: ``output`` itself for a single character, else
    ``<stem>_<name>.bvh`` beside it, the name made safe for a file name. Two characters whose
    names become one file name (``a/b`` and ``a_b``; ``Rex`` and ``rex`` on a file system
    that ignores case) are refused before anything runs: one motion would be lost."""
    if len(names) == 1 or output.suffix.lower() == ".glb":  # (a .glb holds the whole crowd)
        return [output]
    paths, seen = [], {}
    for name in names:
        path = output.with_name(f"{output.stem}_{_safe(name)}{output.suffix}")
        if len(path.name.encode()) > MAX_NAME_BYTES:
            raise MkmquadError(f"character {name[:40]!r}... makes a file name of "
                               f"{len(path.name.encode())} bytes (at most {MAX_NAME_BYTES}): "
                               "shorten it in the scenario", output)
        other = seen.setdefault(path.name.casefold(), name)
        if other != name:
            raise MkmquadError(f"characters {other!r} and {name!r} would both write "
                               f"{path.name}: rename one in the scenario", output)
        paths.append(path)
    return paths


def scene_files(sc) -> list[Path]:
    """Every file a scenario reads (itself, its height map, motions, skeletons and
    morphologies): none may be an output of its run."""
    files = [sc.source, sc.terrain.heightmap, *sc.motions.values()]
    files += [f for c in sc.characters for f in (c.skeleton, c.morphology)]
    return [Path(f) for f in files if f is not None]


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def metrics(an: Animation) -> dict:
    """Timing and quality figures of a run; the foot figures are measured from the output:
    the feet of the BVH files `write_outputs` wrote (their forward kinematics), else the
    runtime's posture; never from the runtime's support states (`engine.quality`)."""
    from ..engine.quality import quality

    legs = np.array([[t.generic.legs[k].full for k in LIMBS] for t in an.targets]).T  # (4, C)
    tips = an.joints["extremity"]
    terrain = terrain_from(an.scenario.terrain)
    joint_jump, pose = {}, {}
    if len(an.written) == len(an.names):  # the feet of the BVH files written, by their FK
        from ..core.kinematics import forward_kinematics
        from ..engine.pose_quality import pose_figures

        tips = np.empty_like(tips)
        for c, (motion, target) in enumerate(zip(an.written, an.targets, strict=True)):
            pos = forward_kinematics(motion.skeleton, motion.values)
            ends = [target.generic.legs[k].joints[4] for k in LIMBS]
            tips[:, :, :, c] = pos[:, ends].transpose(0, 2, 1)
            # every joint's largest change of velocity between frames (leg lengths/s)
            if len(pos) > 2:
                acc = np.linalg.norm(pos[2:] - 2 * pos[1:-1] + pos[:-2], axis=-1)
                acc *= an.scenario.fps / float(legs[:, c].mean())
                j = int(np.argmax(acc.max(axis=0)))
                joint_jump[an.names[c]] = {"leglen_s": float(acc[:, j].max()),
                                           "joint": motion.skeleton.names[j]}
            pose[an.names[c]] = pose_figures(motion.skeleton, motion.values, pos,
                                             target.generic, terrain, an.scenario.fps,
                                             an.moving[:, c])
    q = quality(tips, legs, terrain, 1.0 / an.scenario.fps, an.clamped, an.names,
                an.transitions)
    totals = {key: sum(p[key] for p in pose.values()) for key in (
        "rotation_flips", "euler_jumps", "floating_stances", "reversed_frames",
        "through_body_frames", "frozen_frames")}
    budget_ms = 1e3 / an.scenario.fps
    return {"frames": an.frames, "characters": len(an.names),
            "step_ms": {"mean": float(an.step_ms.mean()), "p95": float(np.percentile(
                an.step_ms, 95)), "max": float(an.step_ms.max())},
            "real_time_factor": float(budget_ms / max(an.step_ms.mean(), 1e-9)),
            "foot_slide_leglen_max": q["worst"].get("slide_leglen", 0.0),
            "pop_leglen_s_max": q["worst"].get("pop_leglen_s", 0.0),
            "clamped_leg_frames": int(an.clamped.sum()), "quality": q,
            "joint_jump_max": joint_jump, "pose": pose, **totals,
            "transitions": an.transitions, "motion_gaits": an.motion_gaits,
            # what the locomotion model read of each driven body, and what it assumed
            "bodies": an.bodies, "warnings": an.warnings}
