"""The `detect` pipeline: a file in, supports and posture out (what the CLI and batch call)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..core.limbs import LimbMap
from ..core.points import Points
from ..core.source import Source
from ..detect.params import SupportParams
from ..detect.support import Support, detect_support, mean_duration_s
from ..detect.swaps import Repair, repair_swaps
from ..detect.thresholds import propose_thresholds

#: The most ``progress`` calls `run_detect` makes (a bar's length).
STEPS = 3


@dataclass
class Detection:
    support: Support
    limb_map: LimbMap
    auto: dict | None = None  # the semi-automatic proposal, when asked for
    points: Points | None = None  # what was detected on (pose tracks: after the repairs)
    repairs: list[Repair] | None = None  # pose tracks: left/right swaps undone, labels dropped


def _quiet(step: str) -> None:
    pass


def run_detect(source: Source, limb_map: LimbMap, params: SupportParams = SupportParams(),
               auto: bool = False, repair: bool = True,
               progress: Callable[[str], None] = _quiet) -> Detection:
    """Detect supports; with ``auto``, propose thresholds from the data and detect again.

    Pose-estimation tracks (points with a confidence) first have their left/right identity
    swaps undone and doubled labels dropped (`swaps.repair_swaps`), unless ``repair`` is off.

    Parameters
    ----------
    source : Source
        What `open_input` returned.
    limb_map : LimbMap
        The four legs (`find_limb_map`, `limb_map_of`).
    params : SupportParams
        The thresholds (fractions of the leg length, leg lengths per second).
    auto : bool
        Propose thresholds from the height and speed distributions and use them.
    repair : bool
        Undo left/right swaps of pose tracks first.
    progress : callable
        Called with the name of each step as it starts (`STEPS`: a bar's ticks; the CLI draws
        one on a terminal, a notebook passes nothing).

    Returns
    -------
    Detection
        ``.support`` (stance intervals per limb, posture pattern, ground), the limb map, the
        proposal (``auto``) and the repairs.
    """
    points, repairs = source.points, None
    if repair and points.confidence is not None:
        progress("repairing left/right swaps")
        points, repairs = repair_swaps(points, limb_map)
    progress("detecting supports")
    support = detect_support(points, limb_map, params)
    report = None
    if auto:
        progress("proposing thresholds")
        proposed, report = propose_thresholds(support)
        if report.get("chosen"):
            support = detect_support(points, limb_map, proposed)
    return Detection(support=support, limb_map=limb_map, auto=report, points=points,
                     repairs=repairs)


def repairs_summary(repairs: list[Repair]) -> dict:
    """Counts and the list of changes, for the text and JSON outputs."""
    return {"swaps": sum(r.action == "swap" for r in repairs),
            "dropped": sum(r.action == "drop" for r in repairs),
            "changes": [r.to_dict() for r in repairs]}


def format_support_text(det: Detection) -> str:
    sup = det.support
    lines = [f"{'limb':4}  {'point':24} {'supports':>8} {'mean stance (s)':>16} {'duty factor':>12}"]
    for k, ls in sup.limbs.items():
        mean = mean_duration_s(ls.stance, sup.fps)
        df = ls.duty_factor
        lines.append(f"{k:4}  {ls.point[:24]:24} {len(ls.stance):8d} "
                     f"{'-' if mean is None else f'{mean:.3f}':>16} "
                     f"{'-' if df is None else f'{df:.2f}':>12}")
    lines.append(f"pattern: {sup.pattern}  (fore {sup.pattern_fore}, hind {sup.pattern_hind}; "
                 f"basis: {sup.pattern_basis.replace('_', ' ')})")
    p = sup.params
    lines.append(f"thresholds: height {p.height_enter_leglen:.3g}/{p.height_exit_leglen:.3g} leg "
                 f"lengths, speed {p.speed_enter_leglen_s:.3g}/{p.speed_exit_leglen_s:.3g} leg "
                 "lengths/s (enter/exit)"
                 + (f", or {p.speed_enter_body:g}/{p.speed_exit_body:g} of the body speed"
                    if p.speed_enter_body else ""))
    if det.auto is not None:
        lines.append("auto: " + ("chose the thresholds above (" + det.auto["how"] + ")"
                                 if det.auto.get("chosen") else det.auto.get("reason", "")))
    g = sup.ground
    lines.append(f"ground: plane tilted {g.tilt_deg:.2f}°; treadmill: {sup.treadmill['mode']}")
    if det.repairs is not None:
        r = repairs_summary(det.repairs)
        lines.append(f"repaired (pose tracks): {r['swaps']} left/right swaps undone, "
                     f"{r['dropped']} doubled labels dropped (--json lists them; --no-repair "
                     "keeps the tracks as they are)")
    for w in sup.warnings:
        lines.append(f"warning: {w}")
    return "\n".join(lines)
