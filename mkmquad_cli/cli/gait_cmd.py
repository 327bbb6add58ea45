"""``mkmquad classify``, ``mkmquad plot`` and ``mkmquad analyze``: gaits, diagrams, the report."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Literal

import typer

from ..core.limbs import LIMBS
from ..detect.params import SupportParams
from ..io.registry import FORMATS
from ..pipelines.load import InputOptions, limb_map_of, open_input
from .common import announce, freeze_imports, handle_errors, print_json
from .detect_cmd import OverlayOpt, VideoOpt, draw_overlay
from .habits import detail, is_stream, note, steps
from .options import DETECTION, INPUTS, InputFile, JsonOpt, OptionSet, takes

PLOT_KINDS = ("footfall", "gaitgraph", "strip", "detector", "prints")


@takes(INPUTS, DETECTION)
def classify(
    file: InputFile,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write the stride table "
                                                "(one row per stride) to this CSV; - for "
                                                "standard output.")] = None,
    json_out: JsonOpt = False,
    reference: Annotated[Literal[LIMBS], typer.Option(
        "--reference", help="Reference limb whose touchdowns start the strides.")] = "LH",
    video: VideoOpt = None,
    overlay: OverlayOpt = None,
    inputs: InputOptions = InputOptions(),
    detection: SupportParams = SupportParams(),
):
    """Classify the gait stride by stride (Howell's nine gaits + pronk), then bouts and the
    transitions between them.

    Per stride: period, duty factor per limb, limb phase D, pair phases, leads, support states,
    beats, suspensions, speed and stride length where positions allow. A bout is at least two
    consecutive steady strides of one gait. Accepts everything detect accepts, or a support
    table written by `mkmquad detect -o` (limb, start_frame, end_frame, start_s, end_s).

    Examples:

      mkmquad classify sample_data/dog_D1_009_pace_trot.bvh

      mkmquad classify supports.csv --json
    """
    from ..gait.params import GaitParams
    from ..pipelines.classify import STEPS, footfalls, format_gait_text

    with steps(STEPS, "classifying") as hook:
        found = footfalls(file, inputs, detection, GaitParams(reference=reference),
                          progress=hook)
    said = announce(None if found.detection is None else found.detection.points)
    ga = found.gait
    if overlay is not None:
        if found.detection is None:
            raise typer.BadParameter("--overlay needs the track file, not a support table")
        draw_overlay(video, overlay, found.detection,
                 {(b.start, b.end): b.gait.replace("_", " ") for b in ga.bouts})

    pts = None if found.detection is None else found.detection.points
    who = None if pts is None else pts.meta.get("individual")
    units = None if pts is None else pts.units
    if is_stream(output):  # the stride table on standard output, and nothing else there
        from ..io.csv_safe import to_csv
        from ..io.stride_table import FLOAT_FORMAT, stride_frame

        to_csv(stride_frame(ga, who), sys.stdout, float_format=FLOAT_FORMAT)
        return
    if output is not None:
        from ..io.stride_table import write_stride_table

        write_stride_table(ga, output, units=units, individual=who)
    if json_out:
        from ..io.stride_table import with_individual

        print_json({**with_individual(ga.to_dict(str(file)), who), "units": units, **said})
    else:
        typer.echo(format_gait_text(ga, str(file), units))


classify = handle_errors(classify)


@takes(INPUTS, DETECTION)
def plot(
    file: InputFile,
    output: Annotated[Path, typer.Option("-o", "--output", help="Figure file: .png, .svg or .pdf.",
                                         show_default=False)],
    kind: Annotated[Literal[PLOT_KINDS], typer.Option("--kind", help="footfall (bars per limb over time), "
                                      "gaitgraph (Hildebrand: hind duty factor vs limb phase), "
                                      "strip (support-pattern strip), detector (detector "
                                      "view) or prints (footprints from above, stride and "
                                      "step lengths marked).")] = "footfall",
    order: Annotated[str, typer.Option("--order", help="Limb order of the footfall diagram, top "
                                       "to bottom.")] = "LH,LF,RF,RH",
    inputs: InputOptions = InputOptions(),
    detection: SupportParams = SupportParams(),
):
    """Draw a gait diagram: footfall diagram, Hildebrand gait graph, support-pattern strip,
    the detector view, or the footprints seen from above (prints: every paw's prints along the
    path, each stride length and step marked). Accepts what classify accepts (a file, or a
    support table; the detector view and the prints need the motion file).

    Examples:

      mkmquad plot sample_data/dog_D1_009_pace_trot.bvh --kind gaitgraph -o graph.svg

      mkmquad plot sample_data/dog_D1_009_pace_trot.bvh --kind prints -o prints.png

      mkmquad plot supports.csv --kind footfall --order LF,RF,LH,RH -o footfall.pdf
    """
    from ..plot import detector_view, footfall_diagram, gait_graph, support_strip

    limb_order = tuple(x.strip() for x in order.split(","))
    if sorted(limb_order) != sorted(("LF", "RF", "LH", "RH")):
        raise typer.BadParameter("--order must list LF, RF, LH and RH once each")
    from ..pipelines.classify import footfalls

    detail(f"reading {file} and finding its footfalls")
    f = footfalls(file, inputs, detection, need_motion=kind in ("detector", "prints"))
    detail(f"drawing the {kind} figure")
    intervals, rate, n, ga, det = f.intervals, f.fps, f.frames, f.gait, f.detection
    if kind == "footfall":
        footfall_diagram(intervals, rate, output, ga, order=limb_order)
    elif kind == "gaitgraph":
        gait_graph(ga, output)
    elif kind == "strip":
        support_strip(intervals, rate, n, output)
    elif kind == "prints":
        from ..pipelines.classify import footprints
        from ..plot.prints import footprint_plot

        prints, path_xy = footprints(det)
        footprint_plot(prints, path_xy, ga, output, units=det.points.units)
    else:
        detector_view(det.support, output)
    note(f"wrote {output}")


plot = handle_errors(plot)


#: analyze's own ``--format`` picks the report pages; the input format is ``--input-format``.
ANALYZE_INPUTS = OptionSet(INPUTS.target, tuple(
    (name, Annotated[Literal[FORMATS] | None, typer.Option(
        "--input-format", help="Force the input format.")], None) if name == "fmt"
    else (name, kind, default) for name, kind, default in INPUTS.options), INPUTS.build)


@takes(ANALYZE_INPUTS, DETECTION)
def analyze(
    file: InputFile,
    outdir: Annotated[Path, typer.Option("-o", "--output", help="Folder for the report, figures "
                                         "and tables (created if needed).", show_default=False)],
    report_formats: Annotated[list[str] | None, typer.Option(
        "--report-format", help="Report pages: html, md, pdf (repeat or comma-separate; "
        "default html and md).")] = None,
    old_formats: Annotated[list[str] | None, typer.Option(
        "--format", help="The input format, as in every other command (bvh, table, ...); the "
        "report page names given here (html, md, pdf) are still taken as --report-format, "
        "with a note.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the whole report's numbers "
                                           "(report.json) as one JSON document.")] = False,
    video: Annotated[Path | None, typer.Option(
        "--video", help="The video a 2-D track (in its pixels) was "
        "made from: the viewer draws the keypoints over its frames (default: the video beside "
        "the track file, DeepLabCut's naming or the file's own stem).")] = None,
    no_video: Annotated[bool, typer.Option("--no-video", help="The viewer draws no video "
                                           "frame, even with a video beside the track.")] = False,
    inputs: InputOptions = InputOptions(),
    detection: SupportParams = SupportParams(),
):
    """The main job: read a file, detect supports and posture, classify gaits stride by stride,
    draw the figures and write the report (report.html: self-contained, with an interactive
    viewer; report.md; report.pdf with --format pdf) with its numbers (report.json), the tables
    (supports.csv; strides.csv and its units, strides.units.json) and JSON (detect.json,
    classify.json) beside it.

    Examples:

      mkmquad analyze sample_data/dog_D1_009_pace_trot.bvh -o out/dog

      mkmquad analyze horse.txt --columns Head,Withers,Sacrum,FL,FR,HL,HR --fps 60 --units m
      --up z -o out/horse --report-format html,pdf --json
    """
    from dataclasses import replace

    # What analyze imports (it always draws), then out of the collector's sight.
    from ..pipelines import report, viewer  # noqa: F401
    from ..pipelines.analyze import REPORT_FORMATS, STEPS, run_analyze
    from ..plot import sticks  # noqa: F401

    freeze_imports()
    formats: list[str] = []
    for value in report_formats or []:
        for v in (x.strip().lower() for x in value.split(",") if x.strip()):
            if v not in REPORT_FORMATS:
                raise typer.BadParameter(f"--report-format {v}: a report is html, md or pdf")
            formats.append(v)
    for value in old_formats or []:
        for v in (x.strip().lower() for x in value.split(",") if x.strip()):
            if v in FORMATS and inputs.fmt in (None, v):
                inputs = replace(inputs, fmt=v)
            elif v in REPORT_FORMATS:
                note(f"mkmquad: note: --format {v} read as --report-format {v} (--format is the "
                     "input format, as in every command)")
                formats.append(v)
            else:
                raise typer.BadParameter(f"--format {v}: an input format ({', '.join(FORMATS)}); "
                                         "a report is html, md or pdf (--report-format)")
    formats = list(dict.fromkeys(formats)) or ["html", "md"]
    if video is not None and not video.is_file():
        from ..core.errors import MkmquadError

        raise MkmquadError("no such video file", video)
    with steps(1 + STEPS, "analyzing") as hook:
        hook("reading")
        src = open_input(file, inputs)
        announce(src.points)
        if video is not None:  # before the limbs: a wrong video is the first thing said
            from ..pipelines.viewer import check_video

            check_video(video, src.points, formats)
        lm = limb_map_of(src, inputs)
        a = run_analyze(src, lm, outdir, detection, formats=tuple(formats), progress=hook,
                        video=False if no_video else video)
    if json_out:
        print_json(a.doc)
        return
    from ..pipelines.classify import format_gait_text

    typer.echo(f"{a.doc['source']}: {a.doc['headline']}")
    typer.echo(format_gait_text(a.gait, str(file), src.points.units))
    note(f"report: {', '.join(str(outdir / w) for w in a.written)} (figures and tables beside "
         "it)")


analyze = handle_errors(analyze)
