"""``mkmquad detect`` and ``mkmquad synth``."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated

import typer

from ..core.errors import MkmquadError
from ..detect.params import SupportParams
from ..io.support_table import write_support_table
from ..pipelines.detect import format_support_text, repairs_summary, run_detect
from .common import (
    CalibrateOpt,
    ColumnsOpt,
    DimsOpt,
    FormatOpt,
    FpsOpt,
    InputFile,
    JsonOpt,
    LikelihoodOpt,
    LimbFileOpt,
    LimbOpt,
    UnitsOpt,
    UpOpt,
    handle_errors,
    limb_map_for,
    load_input,
    print_json,
    track_options,
)


def support_params(height: float | None, speed: float | None, treadmill: float | None,
                   pattern: str | None) -> SupportParams:
    """The detector's parameters from the command-line options (detect, encode)."""
    params = SupportParams(treadmill_speed=treadmill, pattern_override=pattern)
    if height is not None:
        params = params.with_heights(height)
    if speed is not None:
        params = params.with_speeds(speed)
    return params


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
    height: Annotated[float | None, typer.Option("--height", help="Height threshold to enter a "
                                                 "support, in leg lengths (exit = 1.6x).",
                                                 min=0.0, max=1.0)] = None,
    speed: Annotated[float | None, typer.Option("--speed", help="Speed threshold to enter a "
                                                "support, in leg lengths per second (exit = "
                                                "1.67x); fixed, not scaled by the body speed.",
                                                min=0.0, max=10.0)] = None,
    treadmill: Annotated[float | None, typer.Option("--treadmill", help="Belt speed, in the "
                                                    "file's units per second (default: detect "
                                                    "in-place motion).", min=0.0)] = None,
    pattern: Annotated[str | None, typer.Option("--pattern", help="Override the foot posture: "
                                                "plantigrade, digitigrade or unguligrade.")] = None,
    repair: Annotated[bool, typer.Option("--repair/--no-repair", help="Pose tracks: undo "
                                         "left/right identity swaps and drop labels put on the "
                                         "other leg's point, before detecting.")] = True,
    video: VideoOpt = None,
    overlay: OverlayOpt = None,
    fps: FpsOpt = None,
    units: UnitsOpt = None,
    up: UpOpt = None,
    columns: ColumnsOpt = None,
    dims: DimsOpt = None,
    min_likelihood: LikelihoodOpt = 0.6,
    calibrate: CalibrateOpt = None,
    fmt: FormatOpt = None,
    limb: LimbOpt = None,
    limbs: LimbFileOpt = None,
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
    src = load_input(file, track_options(fps, units, up, columns, dims, min_likelihood, calibrate), fmt)
    lm = limb_map_for(src, limb, limbs)
    det = run_detect(src, lm, support_params(height, speed, treadmill, pattern), auto=auto,
                     repair=repair)
    if output is not None:
        write_support_table({k: v.stance for k, v in det.support.limbs.items()},
                            det.support.fps, output)
    if plot is not None:
        from ..plot import detector_view

        detector_view(det.support, plot)
    _overlay(video, overlay, det)
    if json_out:
        out = det.support.to_dict()
        if det.auto is not None:
            out["auto"] = det.auto
        if det.repairs is not None:
            out["repairs"] = repairs_summary(det.repairs)
        print_json(out)
    else:
        typer.echo(format_support_text(det))


def synth(
    output: Annotated[Path, typer.Option("-o", "--output", help="BVH to write; the ground truth "
                                         "goes beside it as <name>.truth.json.",
                                         show_default=False)],
    gait: Annotated[str, typer.Option("--gait", help="walk, amble, pace, trot, canter, "
                                      "transverse_gallop, rotary_gallop, half_bound, bound, "
                                      "pronk.")] = "walk",
    posture: Annotated[str, typer.Option("--posture", help="plantigrade, digitigrade or "
                                         "unguligrade skeleton.")] = "digitigrade",
    fps: Annotated[float, typer.Option("--fps", min=1.0, max=2000.0)] = 120.0,
    units: Annotated[str, typer.Option("--units", help="m, cm or mm.")] = "m",
    leg: Annotated[float, typer.Option("--leg", help="Fore leg length in metres (the animal's "
                                       "size).", min=0.01, max=10.0)] = 0.5,
    speed: Annotated[float | None, typer.Option("--speed", help="Body speed in units per second "
                                                "(default: the gait's own).", min=0.0)] = None,
    strides: Annotated[int, typer.Option("--strides", min=1, max=10000)] = 6,
    noise: Annotated[float, typer.Option("--noise", help="Std of the band-limited noise added "
                                         "to every joint angle, degrees.", min=0.0, max=20.0)]
    = 0.0,
    heading: Annotated[float, typer.Option("--heading", help="Direction of travel, degrees "
                                           "about the up axis.")] = 0.0,
    slope: Annotated[float, typer.Option("--slope", help="Ground tilt along the direction of "
                                         "travel, degrees.", min=-45.0, max=45.0)] = 0.0,
    floor: Annotated[float, typer.Option("--floor", help="Ground height, in units.")] = 0.0,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    json_out: JsonOpt = False,
):
    """Generate a synthetic quadruped BVH with known footfalls, and its ground truth.

    Every gait of the vocabulary, three foot postures, any frame rate, units, size and speed,
    optional noise: the motions the tests score the toolkit on, and a way to check it on your
    own terms. Stance feet do not slide.

    Example:

      mkmquad synth --gait rotary_gallop --posture digitigrade --fps 240 -o gallop.bvh
    """
    from ..gait.synth import SynthSpec, write_synth

    try:
        spec = SynthSpec(gait=gait, posture=posture, fps=fps, units=units, leg_length_m=leg,
                         speed=speed, strides=strides, noise_deg=noise, heading_deg=heading,
                         slope_deg=slope, floor=floor, seed=seed)
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    truth = write_synth(spec, output)
    if json_out:
        import json

        print_json(json.loads(truth.to_json()))
    else:
        typer.echo(f"wrote {output} ({truth.frames} frames, {truth.gait}, {truth.posture}, "
                   f"period {truth.period_s:.3f} s, speed {truth.speed:.3g} {truth.units}/s) and "
                   f"its truth beside it")


detect = handle_errors(detect)
synth = handle_errors(synth)


VideoOpt = Annotated[Path | None, typer.Option("--video", help="The video the 2-D tracks "
                                               "come from (for --overlay).")]
OverlayOpt = Annotated[Path | None, typer.Option("--overlay", help="Write the video with the "
                                                 "points, support states and footfall strip "
                                                 "drawn: .mp4 or .avi.")]


def _overlay(video, overlay, det, bouts=None) -> None:
    if overlay is None and video is None:
        return
    if overlay is None or video is None:
        raise typer.BadParameter("--video and --overlay go together")
    from ..plot.overlay import write_overlay

    n = write_overlay(video, det.points, det.limb_map, det.support, overlay, bouts)
    typer.echo(f"wrote {overlay} ({n} frames)", err=True)


@dataclass
class _Footfalls:
    intervals: dict
    fps: float
    frames: int
    gait: object
    detection: object = None


def _footfalls(file: Path, options, fmt, limb, limbs, params, fps, need_motion=False):
    """Supports and gaits of a motion/track file, or of a support table (classify and plot)."""
    from ..gait.params import GaitParams
    from ..io.support_table import looks_like_support_table, read_support_table
    from ..pipelines.classify import classify_detection, classify_table

    params = params or GaitParams()
    if looks_like_support_table(file):
        if need_motion:
            raise typer.BadParameter("the detector view needs the motion file, not a table")
        intervals, table_fps = read_support_table(file)
        rate = fps or table_fps
        if not rate:
            raise typer.BadParameter("the support table has no times: pass --fps")
        n = max((b for ivs in intervals.values() for _, b in ivs), default=0)
        return _Footfalls(intervals, rate, n, classify_table(intervals, rate, params))
    src = load_input(file, options, fmt)
    det = run_detect(src, limb_map_for(src, limb, limbs))
    sup = det.support
    return _Footfalls({k: v.stance for k, v in sup.limbs.items()}, sup.fps, sup.frames,
                      classify_detection(det, params), det)


def classify(
    file: InputFile,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Write the stride table "
                                                "(one row per stride) to this CSV.")] = None,
    json_out: JsonOpt = False,
    reference: Annotated[str, typer.Option("--reference", help="Reference limb whose "
                                           "touchdowns start the strides.")] = "LH",
    video: VideoOpt = None,
    overlay: OverlayOpt = None,
    fps: FpsOpt = None,
    units: UnitsOpt = None,
    up: UpOpt = None,
    columns: ColumnsOpt = None,
    dims: DimsOpt = None,
    min_likelihood: LikelihoodOpt = 0.6,
    calibrate: CalibrateOpt = None,
    fmt: FormatOpt = None,
    limb: LimbOpt = None,
    limbs: LimbFileOpt = None,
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
    from ..pipelines.classify import format_gait_text

    if reference not in ("LF", "RF", "LH", "RH"):
        raise typer.BadParameter("--reference must be LF, RF, LH or RH")
    found = _footfalls(file, track_options(fps, units, up, columns, dims, min_likelihood,
                                           calibrate), fmt, limb, limbs,
                       GaitParams(reference=reference), fps)
    ga = found.gait
    if overlay is not None:
        if found.detection is None:
            raise typer.BadParameter("--overlay needs the track file, not a support table")
        _overlay(video, overlay, found.detection,
                 {(b.start, b.end): b.gait.replace("_", " ") for b in ga.bouts})

    if output is not None:
        from ..io.stride_table import write_stride_table

        write_stride_table(ga, output)
    if json_out:
        print_json(ga.to_dict(str(file)))
    else:
        typer.echo(format_gait_text(ga, str(file)))


classify = handle_errors(classify)


def plot(
    file: InputFile,
    output: Annotated[Path, typer.Option("-o", "--output", help="Figure file: .png, .svg or .pdf.",
                                         show_default=False)],
    kind: Annotated[str, typer.Option("--kind", help="footfall (bars per limb over time), "
                                      "gaitgraph (Hildebrand: hind duty factor vs limb phase), "
                                      "strip (support-pattern strip) or detector (detector "
                                      "view).")] = "footfall",
    order: Annotated[str, typer.Option("--order", help="Limb order of the footfall diagram, top "
                                       "to bottom.")] = "LH,LF,RF,RH",
    fps: FpsOpt = None,
    units: UnitsOpt = None,
    up: UpOpt = None,
    columns: ColumnsOpt = None,
    dims: DimsOpt = None,
    min_likelihood: LikelihoodOpt = 0.6,
    calibrate: CalibrateOpt = None,
    fmt: FormatOpt = None,
    limb: LimbOpt = None,
    limbs: LimbFileOpt = None,
):
    """Draw a gait diagram: footfall diagram, Hildebrand gait graph, support-pattern strip or
    the detector view. Accepts what classify accepts (a file, or a support table).

    Examples:

      mkmquad plot sample_data/dog_D1_009_pace_trot.bvh --kind gaitgraph -o graph.svg

      mkmquad plot supports.csv --kind footfall --order LF,RF,LH,RH -o footfall.pdf
    """
    from ..plot import detector_view, footfall_diagram, gait_graph, support_strip

    kinds = ("footfall", "gaitgraph", "strip", "detector")
    if kind not in kinds:
        raise typer.BadParameter(f"--kind must be one of {', '.join(kinds)}")
    limb_order = tuple(x.strip() for x in order.split(","))
    if sorted(limb_order) != sorted(("LF", "RF", "LH", "RH")):
        raise typer.BadParameter("--order must list LF, RF, LH and RH once each")
    f = _footfalls(file, track_options(fps, units, up, columns, dims, min_likelihood, calibrate), fmt,
                   limb, limbs, None, fps, need_motion=(kind == "detector"))
    intervals, rate, n, ga, det = f.intervals, f.fps, f.frames, f.gait, f.detection
    if kind == "footfall":
        footfall_diagram(intervals, rate, output, ga, order=limb_order)
    elif kind == "gaitgraph":
        gait_graph(ga, output)
    elif kind == "strip":
        support_strip(intervals, rate, n, output)
    else:
        detector_view(det.support, output)
    typer.echo(f"wrote {output}", err=True)


def analyze(
    file: InputFile,
    outdir: Annotated[Path, typer.Option("-o", "--output", help="Folder for the report, figures "
                                         "and tables (created if needed).", show_default=False)],
    fps: FpsOpt = None,
    units: UnitsOpt = None,
    up: UpOpt = None,
    columns: ColumnsOpt = None,
    dims: DimsOpt = None,
    min_likelihood: LikelihoodOpt = 0.6,
    calibrate: CalibrateOpt = None,
    fmt: FormatOpt = None,
    limb: LimbOpt = None,
    limbs: LimbFileOpt = None,
    treadmill: Annotated[float | None, typer.Option("--treadmill", help="Belt speed, units/s.",
                                                    min=0.0)] = None,
):
    """The main job: read a file, detect supports and posture, classify gaits stride by stride,
    draw the figures and write a one-page report (report.md and a self-contained
    report.html) with the tables (supports.csv, strides.csv) and JSON (detect.json,
    classify.json) beside it.

    Example:

      mkmquad analyze sample_data/dog_D1_009_pace_trot.bvh -o out/dog
    """
    from ..pipelines.analyze import run_analyze

    steps = ["reading", "detecting supports", "classifying gaits", "writing tables",
             "drawing figures", "writing the report"]
    with typer.progressbar(length=len(steps), label="analyzing", file=__import__("sys").stderr,
                           show_eta=False) as bar:
        src = load_input(file, track_options(fps, units, up, columns, dims, min_likelihood, calibrate), fmt)
        lm = limb_map_for(src, limb, limbs)
        bar.update(1)
        a = run_analyze(src, lm, outdir, SupportParams(treadmill_speed=treadmill),
                        progress=lambda step: bar.update(1))
    from ..pipelines.classify import format_gait_text

    typer.echo(format_gait_text(a.gait, str(file)))
    typer.echo(f"report: {outdir / 'report.html'} (and report.md, figures, tables)")


plot = handle_errors(plot)
analyze = handle_errors(analyze)


def batch(
    patterns: Annotated[list[str], typer.Argument(help="Files, folders or glob patterns "
                                                  "('data/**/*.bvh').", show_default=False)],
    output: Annotated[Path, typer.Option("-o", "--output", help="The table: .parquet or .csv; "
                                         "<name>_bouts, _errors and _timing tables and the "
                                         "per-file artefacts (<name>_files/) go beside it.",
                                         show_default=False)],
    do: Annotated[str, typer.Option("--do", help="detect (a row per support), classify or "
                                    "analyze (a row per stride, plus the bouts table), encode "
                                    "(an S4D file per input, a row per file).")]
    = "classify",
    workers: Annotated[int, typer.Option("--workers", help="Local processes (0 = one per core, "
                                         "1 = serial, no Dask).", min=0)] = 0,
    scheduler: Annotated[str | None, typer.Option("--scheduler", help="A running Dask "
                                                  "scheduler, tcp://HOST:PORT.")] = None,
    fps: FpsOpt = None,
    units: UnitsOpt = None,
    up: UpOpt = None,
    columns: ColumnsOpt = None,
    min_likelihood: LikelihoodOpt = 0.6,
    calibrate: CalibrateOpt = None,
    json_out: JsonOpt = False,
):
    """Run one pipeline over many files into one tidy table, on local processes or a Dask
    cluster. A bad file is recorded in the errors table and never stops the others; a batch
    started again skips the files already done (same content, same options) and ends with the
    same table as an uninterrupted run.

    Examples:

      mkmquad batch 'mocap/**/*.bvh' -o results.parquet --do classify

      mkmquad batch walkway/ -o supports.csv --do detect --fps 15 --workers 1

      mkmquad batch 'mocap/*.bvh' -o results.parquet --scheduler tcp://10.0.0.5:8786

      mkmquad batch mocap/ -o encoded.parquet --do encode   (S4D files under encoded_files/)
    """
    from ..pipelines.batch import TASKS, BatchOptions, expand, run_batch

    if do not in TASKS:
        raise typer.BadParameter(f"--do must be one of {', '.join(TASKS)}")
    files = expand(patterns)
    if not files:
        raise typer.BadParameter(f"no file matches {' '.join(patterns)}")
    opts = track_options(fps, units, up, columns, None, min_likelihood, calibrate)
    options = BatchOptions(task=do, fps=opts.fps, units=opts.units, up_axis=opts.up_axis,
                           columns=opts.columns, min_likelihood=opts.min_likelihood,
                           calibration=opts.calibration)
    import sys

    with typer.progressbar(length=len(files), label=f"{do}", file=sys.stderr) as bar:
        summary = run_batch(files, options, output, workers=workers, scheduler=scheduler,
                            progress=lambda r: bar.update(1))
        bar.update(summary.skipped)
    if json_out:
        from dataclasses import asdict

        print_json(asdict(summary))
    else:
        typer.echo(f"{summary.files} files: {summary.ok} ok, {summary.failed} failed "
                   f"({summary.skipped} already done); {summary.rows} rows; gaits (bouts): "
                   + (", ".join(f"{g} {n}" for g, n in summary.gaits.items()) or "none"))
        typer.echo(f"table: {output}")


batch = handle_errors(batch)



def _below(points, min_likelihood: float):
    """``points`` with the samples under ``min_likelihood`` missing (NaN)."""
    import numpy as np

    if points.confidence is None:
        return points
    pos = points.positions.copy()
    pos[points.confidence < min_likelihood] = np.nan
    return replace(points, positions=pos, meta={**points.meta, "min_likelihood": min_likelihood})


def track(
    video: Annotated[Path, typer.Argument(help="The video (any format OpenCV reads).",
                                          show_default=False)],
    output: Annotated[Path, typer.Option("-o", "--output", help="Tracks out: .csv, .parquet or "
                                         ".npy (columns frame, time, <point>_x, <point>_y, "
                                         "<point>_conf).", show_default=False)],
    init_from: Annotated[Path | None, typer.Option("--init-from", help="A pose file "
                                                   "(DeepLabCut .h5/.csv, SLEAP, table) whose "
                                                   "confident samples are kept and whose others "
                                                   "are refilled from the video.")] = None,
    keyframes: Annotated[Path | None, typer.Option("--keyframes", help="Keyframes (frame, point, "
                                                   "x, y) as .csv or .toml; the frames between "
                                                   "them are filled from the video.")] = None,
    min_likelihood: Annotated[float, typer.Option("--min-likelihood", help="Samples of "
                                                  "--init-from under this confidence are "
                                                  "refilled.", min=0.0, max=1.0)] = 0.9,
    max_gap: Annotated[int, typer.Option("--max-gap", help="Longest gap (frames) filled by "
                                         "optical flow; longer ones are interpolated.", min=1)]
    = 8,
    repair: Annotated[bool, typer.Option("--repair", help="With --init-from: first undo the "
                                         "left/right identity swaps of the legs' points and drop "
                                         "labels put on the other leg's point (they are then "
                                         "refilled like the low-likelihood samples).")] = False,
    json_out: JsonOpt = False,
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
    import numpy as np

    from ..detect.limb_map import find_limb_map
    from ..detect.swaps import repair_swaps
    from ..detect.track import TrackParams, fill_from_video, keyframe_points, video_info
    from ..io.points_table import write_points
    from ..io.tracks import DEFAULT_MIN_LIKELIHOOD, TrackOptions
    from ..pipelines.load import load

    if (init_from is None) == (keyframes is None):
        raise typer.BadParameter("give one of --init-from and --keyframes")
    if repair and init_from is None:
        raise typer.BadParameter("--repair works on a pose file: give --init-from")
    n, fps, width, height = video_info(video)
    candidates = raw = None
    if init_from is not None:
        # read once, every sample: the unsure ones (under --min-likelihood) are refilled, and
        # kept as the pose file put them where the flow confirms one
        raw = load(init_from, TrackOptions(fps=fps or None, min_likelihood=0.0)).points
        candidates = raw.positions
        pts = _below(raw, min_likelihood)
    else:
        pts = keyframe_points(keyframes, n, fps or 30.0, width, height)
    repairs = None
    try:
        lm = find_limb_map(pts)
        scale = lm.limbs["LF"].length
    except MkmquadError:
        if repair:
            raise
        scale = 0.25 * height  # no legs known: a quarter of the image height as body scale
    if repair:
        # Judged on every sample `detect` would read (not only the sure ones): a sure hoof
        # labelled as its unsure partner is a doubled label only while the partner is there.
        judged = _below(raw, DEFAULT_MIN_LIKELIHOOD)  # the samples detect reads by default
        fixed, repairs = repair_swaps(judged, lm)
        # the pose file's own samples as candidates, as repaired where they were judged
        was_judged = np.isfinite(judged.positions).all(axis=2)
        candidates = np.where((was_judged | np.isfinite(fixed.positions).all(axis=2))[..., None],
                              fixed.positions, raw.positions)
        pts = _below(fixed, min_likelihood)
    import sys

    with typer.progressbar(length=n, label="tracking", file=sys.stderr) as bar:
        filled, report = fill_from_video(video, pts, scale, TrackParams(max_gap_frames=max_gap),
                                         progress=lambda i: bar.update(1), candidates=candidates)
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
