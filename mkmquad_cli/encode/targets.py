"""Reconstruction targets: the original body of a normalized motion, or a BVH skeleton, and
the generic skeleton of a source."""

from __future__ import annotations

from ..core.limbs import LIMBS, LimbMap
from ..core.motion import Motion
from ..core.normalized import NormalizedMotion
from .generic_skeleton import (
    EncodeError,
    GenericSkeleton,
    generic_from_roles,
    generic_skeleton,
    skeleton_lengths,
)
from .reconstruct import Target


def source_generic(motion: Motion, limb_map: LimbMap) -> GenericSkeleton:
    sk = motion.skeleton
    return generic_skeleton(sk.names, sk.parents, skeleton_lengths(sk.offsets), limb_map,
                            motion.source)


def original_target(nm: NormalizedMotion) -> Target:
    """The source body stored in the file."""
    sk = nm.skeleton
    if sk is None:
        raise EncodeError("this file has no source skeleton; give a target (--skeleton or "
                          "--morphology)", nm.source)
    joints = {k: nm.morphology[k]["joints"] for k in LIMBS}
    gs = generic_from_roles(sk.names, sk.parents, skeleton_lengths(sk.offsets), joints, nm.spine,
                            nm.source)
    return Target.of(sk, gs)


def skeleton_target(motion: Motion, limb_map: LimbMap) -> Target:
    """A BVH body to retarget onto; joints the source cannot drive keep their mean pose in
    this motion."""
    return Target.of(motion.skeleton, source_generic(motion, limb_map), motion.values)
