"""Foot roles (wrist/ankle, phalanx joint, extremity) and the posture pattern judged on
locomotion stance: plantigrade, digitigrade or unguligrade (MISSION.md §2)."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..core import intervals as iv


@dataclass(frozen=True)
class FootRoles:
    """Which chain points are the wrist/ankle, the phalanx joint and the extremity."""

    wrist: int | None
    phalanx: int | None
    extremity: int
    basis: str  # names | position


_PHALANX = re.compile(r"phalan|toe|digit|fetlock|pastern|mcp|mtp|finger|claw", re.I)


_WRIST = re.compile(r"wrist|carp|hand|ankle|hock|tars|foot|heel", re.I)


def foot_roles(chain: tuple[str, ...], fore: bool) -> FootRoles:
    """Wrist/ankle and phalanx joints of a leg chain (indices into ``chain``).

    Names decide where they speak (``*Hand``/``*Foot`` are the carpus/tarsus in BVH naming; a
    horse's fore "knee" is its carpus; "fetlock"/"toe"/"phalanx" the digits' joint). Otherwise a
    five-point chain is read as shoulder, elbow, wrist, phalanx, extremity; shorter chains have
    no phalanx joint.
    """
    n = len(chain)
    ext = n - 1
    wrist = phalanx = None
    for i in range(n - 2, 0, -1) if n > 1 else []:
        name = chain[i]
        if phalanx is None and wrist is None and _PHALANX.search(name):
            phalanx = i
        elif wrist is None and (_WRIST.search(name) or (fore and "knee" in name.lower())):
            wrist = i
    if wrist is not None or phalanx is not None:
        return FootRoles(wrist, phalanx, ext, "names")
    if n >= 5:
        return FootRoles(n - 3, n - 2, ext, "position")
    if n == 4:
        return FootRoles(n - 2, None, ext, "position")
    return FootRoles(None, None, ext, "position")


def judge_posture(limbs, locomotion, roles, fp, feet, ground, params, limb_map):
    """The pattern from the foot joints' heights on locomotion stance frames; ``fp``: every
    limb's foot points (`FootPoints`), ``feet``: the rows of each limb in it."""
    feet_h = fp.along(ground.normal)  # (M, F) heights above the plane, before the levels
    warnings = []
    h_thr = params.height_enter_leglen
    per_pair = {}
    basis_pair = {}
    for pair, ks in (("fore", ("LF", "RF")), ("hind", ("LH", "RH"))):
        down = {"wrist": [], "phalanx": []}
        basis = None
        frames_total = 0
        for k in ks:
            ls = limbs[k]
            r = roles[k]
            chain = limb_map.limbs[k].chain
            frames = iv.frames(*locomotion[k])
            frames_total += len(frames)
            # heights of every foot point (wrist, phalanx, extremity) on locomotion frames
            hs_all = (np.take(feet_h[feet[k]], frames, axis=1) - ground.levels[k]) / ls.leg_length
            column = {i: c for c, i in enumerate(x for x in (r.wrist, r.phalanx, r.extremity)
                                                 if x is not None)}
            for role in ("wrist", "phalanx"):
                idx = getattr(r, role)
                if idx is None:
                    continue
                hs = hs_all[column[idx]]
                hs = hs[np.isfinite(hs)]
                if len(hs):
                    frac = float(np.mean(hs < h_thr))
                    ls.contact_fraction[chain[idx]] = frac
                    down[role].append(frac)
            he = hs_all[column[r.extremity]]
            he = he[np.isfinite(he)]
            if len(he):
                ls.contact_fraction[chain[-1]] = float(np.mean(he < h_thr))
        r0 = roles[ks[0]]
        if frames_total == 0:
            per_pair[pair], basis_pair[pair] = "unknown", "no sustained locomotion"
            continue
        wrist_down = _mean_or_none(down["wrist"])
        phal_down = _mean_or_none(down["phalanx"])
        f = params.posture_down_fraction
        if r0.phalanx is not None and phal_down is not None:
            basis = "wrist_and_phalanx"
            if wrist_down is not None and wrist_down >= f and phal_down >= f:
                per_pair[pair] = "plantigrade"
            elif phal_down >= f:
                per_pair[pair] = "digitigrade"
            else:
                per_pair[pair] = "unguligrade"
        elif r0.wrist is not None and wrist_down is not None:
            basis = "extremity_as_digits"
            per_pair[pair] = "plantigrade" if wrist_down >= f else "digitigrade"
        else:
            basis = "no_joint_above_extremity"
            per_pair[pair] = "unknown"
        basis_pair[pair] = basis
    fore, hind = per_pair["fore"], per_pair["hind"]
    if params.pattern_override:
        return params.pattern_override, "user", fore, hind, warnings
    known = [p for p in (fore, hind) if p != "unknown"]
    if not known:
        reason = basis_pair["fore"] if basis_pair["fore"] == basis_pair["hind"] else (
            f"{basis_pair['fore']} / {basis_pair['hind']}")
        return "unknown", reason, fore, hind, warnings
    if len(known) == 2 and fore != hind:
        warnings.append(f"fore legs look {fore}, hind legs {hind}: the pattern is taken from the "
                        "hind legs (pass --pattern to choose)")
        return hind, basis_pair["hind"], fore, hind, warnings
    pair = "fore" if fore != "unknown" else "hind"
    return known[0], basis_pair[pair], fore, hind, warnings


def _mean_or_none(v):
    return float(np.mean(v)) if v else None
