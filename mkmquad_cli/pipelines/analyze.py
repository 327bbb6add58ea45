"""`analyze`: the main job — ingest, detect, classify, figures and a report (HTML with the
interactive viewer inside, Markdown, PDF) with its numbers in one JSON document."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core import intervals as iv
from ..core.gait_types import GaitAnalysis
from ..core.limbs import LIMBS, LimbMap
from ..core.source import Source
from ..detect.params import SupportParams
from ..gait.params import GaitParams
from ..io.atomic import atomic_write
from ..io.jsonutil import dumps
from ..io.stride_table import with_individual, write_stride_table
from ..io.support_table import write_support_table
from .classify import classify_detection
from .detect import Detection, run_detect
from .info import describe

REPORT_FORMATS = ("html", "md", "pdf")
#: The most ``progress`` calls `run_analyze` makes (a bar's length): detection's, classifying,
#: the tables, six figures, the report, the viewer, the PDF.
STEPS = 2 + 1 + 1 + 6 + 1 + 1 + 1


@dataclass
class Analysis:
    source: Source
    detection: Detection
    gait: GaitAnalysis
    outdir: Path
    doc: dict = field(default_factory=dict)  # every number of the report (report.json)
    written: list[str] = field(default_factory=list)


def run_analyze(source: Source, limb_map: LimbMap, outdir: str | Path,
                support_params: SupportParams = SupportParams(),
                gait_params: GaitParams = GaitParams(),
                progress: Callable[[str], None] = lambda step: None,
                formats: tuple[str, ...] = ("html", "md"),
                video: str | Path | bool | None = None) -> Analysis:
    """Detect, classify, draw and report into ``outdir`` (created if needed); ``formats`` picks
    the report pages among html, md and pdf (report.json is always written). ``progress`` is
    called with the name of each step as it starts (at most `STEPS` calls). ``video``: the
    video under a 2-D track in its pixels, for the HTML viewer (default: the one beside the
    track file, `viewer.video_of`; False: none); one named is checked first (`check_video`)."""
    from .report import html_page, markdown, pdf_report
    from .report_numbers import report_document
    from .viewer import check_video, viewer_section

    bad = [f for f in formats if f not in REPORT_FORMATS]
    if bad:
        raise ValueError(f"report format must be one of {', '.join(REPORT_FORMATS)}: {bad[0]}")
    if video not in (None, False):
        check_video(video, source.points, formats)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    det = run_detect(source, limb_map, support_params, progress=progress)
    progress("classifying gaits")
    ga = classify_detection(det, gait_params)
    sup = det.support
    progress("writing tables")
    who = source.points.meta.get("individual")  # one animal of a multi-animal file
    write_support_table({k: v.stance for k, v in sup.limbs.items()}, sup.fps, out / "supports.csv",
                        who, events=sup.events())
    write_stride_table(ga, out / "strides.csv", units=source.points.units, individual=who)
    info = describe(source, limb_map)
    # what was read and what assumed (fps, up, units, individual), in every JSON file written
    said = {"fps_assumed": bool(info.get("fps_assumed")),
            "assumptions": info.get("assumptions", {})}
    _write_json(out / "detect.json", {**sup.to_dict(), **said})
    _write_json(out / "classify.json",
                {**with_individual(ga.to_dict(source.points.source), who), **said})
    a = Analysis(source, det, ga, out)
    figures, omitted, maps = draw_figures(a, progress)
    a.doc = {**report_document(source, info, sup, ga, figures, omitted), **said}
    progress("writing the report")
    _write_json(out / "report.json", a.doc)
    a.written = ["report.json"]
    if "md" in formats:
        with atomic_write(out / "report.md") as f:
            f.write(markdown(a.doc))
        a.written.append("report.md")
    if "html" in formats:
        progress("the viewer")
        viewer = viewer_section(source, limb_map, sup, ga, a.doc, video)
        with atomic_write(out / "report.html") as f:
            f.write(html_page(a.doc, out, viewer, maps))
        a.written.append("report.html")
    if "pdf" in formats:
        progress("the PDF")
        pdf_report(a.doc, out, out / "report.pdf")
        a.written.append("report.pdf")
    return a


def _write_json(path: Path, obj) -> None:
    with atomic_write(path) as f:
        f.write(dumps(obj) + "\n")


def draw_figures(a: Analysis, progress) -> tuple[dict, dict, dict]:
    """Every figure that has something to show: {file: caption}, the ones left out
    {file: why}, and the clickable points of the gait graph {file: [(stride, x, y)]}."""
    from ..gait.angles import CURVE_COLUMNS, anatomical_names, bout_angle_curves, curves_rows
    from ..io.csv_safe import write_rows
    from ..plot import detector_view, footfall_diagram, gait_graph, joint_angle_plot, support_strip

    sup, ga, out, lm = a.detection.support, a.gait, a.outdir, a.detection.limb_map
    stance = {k: v.stance for k, v in sup.limbs.items()}
    unknown = {k: v.unknown for k, v in sup.limbs.items()}
    figures, omitted, maps = {}, {}, {}
    progress("figure: detector view")
    detector_view(sup, out / "detector_view.png")
    figures["detector_view.png"] = ("Detector view: per limb, the foot's height above its contact "
                                    "level and its speed, the thresholds, the supports shaded")
    progress("figure: footfall diagram")
    footfall_diagram(stance, sup.fps, out / "footfall.png", ga, unknown=unknown)
    figures["footfall.png"] = ("Footfall diagram: stance filled per limb, bouts along the top, "
                               "transitions banded, strides numbered as in the table")
    progress("figure: gait graph")
    if any(s.limb_phase is not None and s.duty_hind is not None for s in ga.strides):
        maps["gait_graph.png"] = gait_graph(ga, out / "gait_graph.png")
        figures["gait_graph.png"] = ("Hildebrand gait graph: hind duty factor against limb phase, "
                                     "one point per stride (filled steady, open unsteady), "
                                     "numbered as in the table; click one to play it")
    else:
        omitted["gait_graph.png"] = "no stride has both a hind duty factor and a limb phase."
    progress("figure: support strip")
    support_strip(stance, sup.fps, sup.frames, out / "support_strip.png")
    figures["support_strip.png"] = ("Support-pattern strip: the feet down frame by frame, states "
                                    "grouped by the number of feet down, with the share of each")
    progress("figure: joint angles")
    curves = bout_angle_curves(a.source.points, lm, ga)
    names = {k: anatomical_names(lm.limbs[k].chain, k) for k in LIMBS}
    with atomic_write(out / "joint_angles.csv", newline="") as f:
        write_rows(f, CURVE_COLUMNS, curves_rows(curves))
    if not ga.bouts:
        omitted["joint_angles.png"] = "no bout: joint angles are averaged over a bout's strides."
    elif not any(len(lm.limbs[k].chain) >= 3 for k in LIMBS):
        omitted["joint_angles.png"] = ("each leg is a single marker (a hoof or paw), so there is "
                                       "no joint whose angle could be measured.")
    elif joint_angle_plot(curves, out / "joint_angles.png", ga, names):
        figures["joint_angles.png"] = ("Joint angles per bout against % of stride, mean ± SD, "
                                       "stance shaded")
    else:
        omitted["joint_angles.png"] = "no stride of a bout has every leg point tracked."
    progress("figure: stick figures")
    why = _sticks(a, out / "sticks.png")
    if why:
        omitted["sticks.png"] = why
    else:
        figures["sticks.png"] = ("Stick figures: the first stride of each bout seen from the side, "
                                 "feet in support filled")
    return figures, omitted, maps


def support_mask(support, n: int) -> np.ndarray:
    """(frames, 4) int8: 1 where the limb (LF RF LH RH) is in support."""
    out = np.zeros((n, len(LIMBS)), np.int8)
    for j, k in enumerate(LIMBS):
        arr = np.asarray(support.limbs[k].stance, np.int64).reshape(-1, 2)
        out[:, j] = iv.cover(arr[:, 0], arr[:, 1], n)
    return out


def _sticks(a: Analysis, path: Path) -> str | None:
    """Draw the first stride of each bout (at most four) as side-view stick figures; returns
    why not when there is nothing to draw."""
    from ..plot.sticks import stick_figures

    pts, ga = a.source.points, a.gait
    if pts.parents is None:
        return "the input has no skeleton (markers or keypoints only): no bones to draw."
    if pts.dims != 3:
        return "stick figures are drawn from 3-D positions."
    if not ga.bouts:
        return "no bout to show a stride of."
    legs = {k: [pts.index[n] for n in a.detection.limb_map.limbs[k].chain] for k in LIMBS}
    sup = support_mask(a.detection.support, pts.n_frames)
    bodies, frames = [], []
    for b_i, b in enumerate(ga.bouts[:4]):
        s = ga.strides[b.first_stride]
        bodies.append((f"bout {b_i}: {b.gait.replace('_', ' ')}, stride {b.first_stride} "
                       f"({s.start / ga.fps:.2f}–{s.end / ga.fps:.2f} s)", pts.positions,
                       pts.parents, legs))
        frames.append(np.unique(np.linspace(s.start, s.end, 8).astype(int)))
    stick_figures(bodies, path, frames, [sup] * len(bodies), units=pts.units, up=pts.up_vector(),
                  fps=ga.fps)
    return None
