"""``mkmquad detect`` (supports and posture) and ``mkmquad track`` (2-D tracks from the video)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..detect.params import SupportParams
from ..pipelines.load import InputOptions, limb_map_of, open_input
from ..pipelines.track import REFILL_BELOW
from .common import announce, handle_errors, print_json
from .habits import note, progress, steps
from .options import DETECTION, INPUTS, InputFile, JsonOpt, takes

VideoOpt = Annotated[Path | None, typer.Option("--video", help="The video the 2-D tracks "
                                               "come from (for --overlay).")]
OverlayOpt = Annotated[Path | None, typer.Option("--overlay", help="Write the video with the "
                                                 "points, support states and footfall strip "
                                                 "drawn: .mp4 or .avi.")]



# The detection pipeline (and scipy under it) is imported when a command runs, not when the CLI
# starts: `mkmquad --help` and `mkmquad info` never load it (tests/unit/test_startup.py).
def run_detect(*args, **kwargs):
    from ..pipelines.detect import run_detect as run

    return run(*args, **kwargs)


def repairs_summary(*args, **kwargs):
    from ..pipelines.detect import repairs_summary as summary

    return summary(*args, **kwargs)


def format_support_text(*args, **kwargs):
    from ..pipelines.detect import format_support_text as fmt

    return fmt(*args, **kwargs)


def draw_overlay(video, overlay, det, bouts=None) -> None:
    if overlay is None and video is None:
        return
    if overlay is None or video is None:
        raise typer.BadParameter("--video and --overlay go together")
    from ..plot.overlay import write_overlay

    n = write_overlay(video, det.points, det.limb_map, det.support, overlay, bouts)
    note(f"wrote {overlay} ({n} frames)")



@takes(INPUTS, DETECTION)
def detect(
    file: InputFile,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write one row per support "
                                                "phase (limb, start_frame, end_frame, start_s, "
                                                "end_s) to this CSV.")] = None,
    json_out: JsonOpt = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the detector view (foot "
                                              "height and speed per limb with the thresholds and "
                                              "supports): .png, .svg or .pdf.")] = None,
    auto: Annotated[bool, typer.Option("--auto", help="Propose the thresholds from the "
                                       "distributions of foot speed and height, and say which.")]
    = False,
    repair: Annotated[bool, typer.Option("--repair/--no-repair", help="Pose tracks: undo "
                                         "left/right identity swaps and drop labels put on the "
                                         "other leg's point, before detecting.")] = True,
    video: VideoOpt = None,
    overlay: OverlayOpt = None,
    inputs: InputOptions = InputOptions(),
    detection: SupportParams = SupportParams(),
):
    """Find the support (stance) phases of each limb and the foot posture pattern.

    A foot is in support when its lowest point is under a height threshold above the ground
    (fitted to the data, with each foot's own contact level) and slower than a speed
    threshold. Thresholds are fractions of the leg length, so the defaults fit a dog in cm,
    a horse in m or pixels, at any frame rate. Missing or low-confidence samples are unknown.

    Examples:

      mkmquad detect sample_data/dog_D1_009_pace_trot.bvh --plot view.png

      mkmquad detect walk.h5 --fps 15 -o supports.csv --json

      mkmquad detect horse.txt --columns Head,Withers,Sacrum,FL,FR,HL,HR --fps 60 --units m
      --up z --auto
    """
    from ..pipelines.detect import STEPS

    with steps(1 + STEPS, "detecting") as hook:
        hook("reading")
        src = open_input(file, inputs)
        said = announce(src.points)
        det = run_detect(src, limb_map_of(src, inputs), detection, auto=auto, repair=repair,
                         progress=hook)
    if output is not None:
        from ..io.support_table import write_support_table  # pandas: only when writing

        write_support_table({k: v.stance for k, v in det.support.limbs.items()},
                            det.support.fps, output, src.points.meta.get("individual"),
                            events=det.support.events())
    if plot is not None:
        from ..plot import detector_view

        detector_view(det.support, plot)
    draw_overlay(video, overlay, det)
    if json_out:
        out = det.support.to_dict()
        if det.auto is not None:
            out["auto"] = det.auto
        if det.repairs is not None:
            out["repairs"] = repairs_summary(det.repairs)
        print_json({**out, **said})
    else:
        typer.echo(format_support_text(det))


detect = handle_errors(detect)


@takes(INPUTS)
def track(
    video: Annotated[Path, typer.Argument(help="The video (any format OpenCV reads).",
                                          show_default=False)],
    output: Annotated[Path, typer.Option("-o", "--output", help="Tracks out: .csv, .parquet or "
                                         ".npy (columns frame, time, <point>_x, <point>_y, "
                                         "<point>_conf), or .nc (movement's poses dataset).",
                                         show_default=False)],
    init_from: Annotated[Path | None, typer.Option("--init-from", help="A pose file "
                                                   "(DeepLabCut .h5/.csv, SLEAP, table) whose "
                                                   "confident samples are kept and whose others "
                                                   "are refilled from the video.")] = None,
    keyframes: Annotated[Path | None, typer.Option("--keyframes", help="Keyframes (frame, point, "
                                                   "x, y) as .csv or .toml; the frames between "
                                                   "them are filled from the video.")] = None,
    refill_below: Annotated[float, typer.Option("--refill-below", help="Samples of "
                                                "--init-from under this confidence are refilled "
                                                "from the video (--min-likelihood is what "
                                                "--repair judges on, as detect reads).",
                                                min=0.0, max=1.0)] = REFILL_BELOW,
    max_gap: Annotated[int, typer.Option("--max-gap", help="Longest gap (frames) filled by "
                                         "optical flow; longer ones are interpolated.", min=1)]
    = 8,
    repair: Annotated[bool, typer.Option("--repair", help="With --init-from: first undo the "
                                         "left/right identity swaps of the legs' points and drop "
                                         "labels put on the other leg's point (they are then "
                                         "refilled like the low-likelihood samples).")] = False,
    json_out: JsonOpt = False,
    inputs: InputOptions = InputOptions(),
):
    """Fill 2-D tracks from the video: between two trusted positions of a point, pyramidal
    Lucas-Kanade optical flow forwards from the first and backwards from the second, blended by
    distance, a shape-preserving interpolation where the two disagree; every filled sample gets
    a confidence.

    Examples:

      mkmquad track walk.avi --init-from "walk DLC_model.h5" -o repaired.csv

      mkmquad track walk.avi --init-from "walk DLC_model.h5" --repair -o repaired.csv

      mkmquad track walk.avi --keyframes clicks.csv -o tracks.csv
    """
    from ..detect.track import video_info
    from ..io.points_table import write_points
    from ..pipelines.track import refill_tracks

    if (init_from is None) == (keyframes is None):  # usage errors, before reading anything
        raise typer.BadParameter("give one of --init-from and --keyframes")
    if repair and init_from is None:
        raise typer.BadParameter("--repair works on a pose file: give --init-from")
    n = video_info(video)[0]
    with progress(n, "tracking") as bar:
        result = refill_tracks(video, inputs, init_from, keyframes, refill_below, max_gap, repair,
                               progress=lambda i: bar.update(1))
    filled, report, repairs = result.points, result.report, result.repairs
    write_points(filled, output)
    if json_out:
        out = report.to_dict()
        if repairs is not None:
            out["repairs"] = repairs_summary(repairs)
        print_json(out)
    else:
        if repairs is not None:
            r = repairs_summary(repairs)
            typer.echo(f"repaired: {r['swaps']} left/right swaps undone, {r['dropped']} "
                       "doubled labels dropped (refilled below); --json lists them")
        typer.echo(f"filled {report.filled} samples: {report.by_flow} by optical flow, "
                   f"{report.by_pose} kept from the pose file where one flow direction "
                   f"confirmed it, {report.by_line} by interpolation where the flow disagreed, "
                   f"{report.too_long} in gaps longer than {max_gap} frames; wrote {output}")


track = handle_errors(track)
