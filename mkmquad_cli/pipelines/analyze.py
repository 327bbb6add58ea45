"""`analyze`: the main job — ingest, detect, classify, figures and a one-page report."""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..core.gait_types import GaitAnalysis
from ..core.limbs import LimbMap
from ..core.source import Source
from ..core.text import md_escape, md_unescape
from ..detect.params import SupportParams
from ..detect.support import mean_duration_s
from ..gait.params import GaitParams
from ..io.atomic import atomic_write
from ..io.jsonutil import dumps
from ..io.stride_table import write_stride_table
from ..io.support_table import write_support_table
from .classify import classify_detection
from .detect import Detection, run_detect
from .info import describe

FIGURES = {
    "detector_view.png": "Detector view: foot height and speed per limb, thresholds, supports",
    "footfall.png": "Footfall diagram (stance filled), bouts along the top",
    "gait_graph.png": "Hildebrand gait graph: one point per steady stride",
    "support_strip.png": "Support-pattern strip",
    "joint_angles.png": "Joint angles per bout against % of stride, mean ± SD",
}


@dataclass
class Analysis:
    source: Source
    detection: Detection
    gait: GaitAnalysis
    outdir: Path


def run_analyze(source: Source, limb_map: LimbMap, outdir: str | Path,
                support_params: SupportParams = SupportParams(),
                gait_params: GaitParams = GaitParams(),
                progress: Callable[[str], None] = lambda step: None) -> Analysis:
    """Detect, classify, draw and report into ``outdir`` (created if needed)."""
    from ..gait.angles import bout_angle_curves, curves_frame
    from ..plot import detector_view, footfall_diagram, gait_graph, joint_angle_plot, support_strip

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    progress("detecting supports")
    det = run_detect(source, limb_map, support_params)
    progress("classifying gaits")
    ga = classify_detection(det, gait_params)
    sup = det.support
    intervals = {k: v.stance for k, v in sup.limbs.items()}
    progress("writing tables")
    write_support_table(intervals, sup.fps, out / "supports.csv")
    write_stride_table(ga, out / "strides.csv")
    _write_json(out / "detect.json", sup.to_dict())
    _write_json(out / "classify.json", ga.to_dict(source.points.source))
    progress("drawing figures")
    detector_view(sup, out / "detector_view.png")
    footfall_diagram(intervals, sup.fps, out / "footfall.png", ga)
    gait_graph(ga, out / "gait_graph.png")
    support_strip(intervals, sup.fps, sup.frames, out / "support_strip.png")
    curves = bout_angle_curves(source.points, limb_map, ga)
    joint_angle_plot(curves, out / "joint_angles.png")
    with atomic_write(out / "joint_angles.csv", newline="") as f:
        curves_frame(curves).to_csv(f, index=False)
    progress("writing the report")
    analysis = Analysis(source, det, ga, out)
    md = report_markdown(analysis)
    with atomic_write(out / "report.md") as f:
        f.write(md)
    with atomic_write(out / "report.html") as f:
        f.write(report_html(analysis, md))
    return analysis


def _write_json(path: Path, obj) -> None:
    with atomic_write(path) as f:
        f.write(dumps(obj) + "\n")


def _fmt(v, spec=".3g", none="–"):
    return none if v is None else format(v, spec)


def report_markdown(a: Analysis) -> str:
    pts = a.source.points
    info = describe(a.source, a.detection.limb_map)
    sup, ga = a.detection.support, a.gait
    name = md_escape(Path(pts.source).name)  # names from data are data (core/text.py)
    units = md_escape(pts.units)
    lines = [
        f"# Gait analysis: {name}",
        "",
        f"- **File**: {name} ({info['format']}, {pts.dims}-D, {pts.n_frames} frames at "
        f"{pts.fps:.5g} fps = {pts.duration_s:.2f} s, units {units})",
        f"- **Gait**: {ga.gait or 'none classified'}; {len(ga.bouts)} bout(s), "
        f"{len(ga.transitions)} transition(s), {sum(s.steady for s in ga.strides)} steady of "
        f"{len(ga.strides)} strides",
        f"- **Foot posture**: {sup.pattern} (fore {sup.pattern_fore}, hind {sup.pattern_hind}; "
        f"{sup.pattern_basis.replace('_', ' ')})",
        f"- **Ground**: plane tilted {sup.ground.tilt_deg:.2f}°; treadmill: {sup.treadmill['mode']}",
        "",
        "## Bouts",
        "",
        "| # | frames | gait | strides | β (%) | D (%) | speed | automaton match |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, b in enumerate(ga.bouts):
        lines.append(f"| {i} | {b.start}–{b.end} | {b.gait} | {b.strides} | "
                     f"{_fmt(b.mean_beta, '.0f')} | {_fmt(b.mean_limb_phase, '.0f')} | "
                     f"{_fmt(b.mean_speed)} {units}/s | {_fmt(b.automaton_match, '.2f')} |")
    if not ga.bouts:
        lines.append("| – | – | no bout of two steady strides | – | – | – | – | – |")
    for t in ga.transitions:
        lines += ["", f"**Transition** {t['from']} → {t['to']} between frames {t['start']} and "
                  f"{t['end']} ({t['start'] / pts.fps:.2f}–{t['end'] / pts.fps:.2f} s)."]
    lines += ["", "## Supports per limb", "",
              "| limb | point | supports | mean stance (s) | duty factor |", "|---|---|---|---|---|"]
    for k, ls in sup.limbs.items():
        mean = mean_duration_s(ls.stance, sup.fps)
        lines.append(f"| {k} | {md_escape(ls.point)} | {len(ls.stance)} | {_fmt(mean)} | "
                     f"{_fmt(ls.duty_factor, '.2f')} |")
    lines += ["", "## Figures", ""]
    for fname, caption in FIGURES.items():
        lines += [f"![{caption}]({fname})", "", f"*{caption}.*", ""]
    warnings = info["warnings"] + sup.warnings + ga.warnings
    if warnings:
        lines += ["## Warnings", ""] + [f"- {md_escape(w)}" for w in warnings] + [""]
    lines += ["## Method", "",
              "Supports: lowest foot point under a height threshold above a fitted ground plane "
              "and slower than a speed threshold (fractions of the leg length), with hysteresis "
              "and contact refinement. Gaits: Howell's nine gaits and pronk from footfall timing "
              "(Hildebrand's limb phase D and hind duty factor β, pair phases, leads), stride by "
              "stride from LH touchdowns; a bout is at least two steady strides of one gait. "
              "Made with mkmquad.", ""]
    return "\n".join(lines)


def report_html(a: Analysis, md: str) -> str:
    """The report as one self-contained HTML page (figures embedded).

    Only the figures this module wrote are embedded, read from the paths it chose (`FIGURES`):
    an image line that is not one of them is text, whatever the Markdown says."""
    body = []
    in_table = False
    figures = {f"![{caption}]({fname})": fname for fname, caption in FIGURES.items()}
    for line in md.splitlines():
        if line.startswith("|"):
            cells = [_inline(c.strip()) for c in re.split(r"(?<!\\)\|", line.strip("|"))]
            if set("".join(cells)) <= set("-–: "):
                continue
            if not in_table:
                body.append("<table>")
                in_table = True
                body.append("<tr>" + "".join(f"<th>{c}</th>" for c in cells) + "</tr>")
            else:
                body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
            continue
        if in_table:
            body.append("</table>")
            in_table = False
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(md_unescape(line[2:]))}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(md_unescape(line[3:]))}</h2>")
        elif line in figures:
            data = base64.b64encode((a.outdir / figures[line]).read_bytes()).decode()
            alt = html.escape(FIGURES[figures[line]])
            body.append(f'<img alt="{alt}" src="data:image/png;base64,{data}">')
        elif line.startswith("- "):
            body.append(f"<p>• {_inline(line[2:])}</p>")
        elif line.strip():
            body.append(f"<p>{_inline(line)}</p>")
    if in_table:
        body.append("</table>")
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;color:#222}"
             "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;"
             "padding:.2em .6em}img{max-width:100%;margin:.5em 0}")
    title = html.escape(Path(a.source.points.source).name)
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{title}</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def _inline(text: str) -> str:
    """Bold, italics and code of the report's own Markdown; an escaped character (all text from
    data is escaped, core/text.py) is set aside first, so it is never read as syntax."""
    kept: list[str] = []

    def keep(m):
        kept.append(m.group(1))
        return f"\0{len(kept) - 1}\0"

    t = html.escape(re.sub(r"\\(.)", keep, text.replace("\0", "")), quote=False)
    t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"\*(.+?)\*", r"<i>\1</i>", t)
    t = re.sub(r"`(.+?)`", r"<code>\1</code>", t)
    return re.sub("\0(\\d+)\0", lambda m: html.escape(kept[int(m.group(1))]), t)
