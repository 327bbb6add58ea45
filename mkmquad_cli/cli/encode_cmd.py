"""``mkmquad encode``, ``mkmquad reconstruct`` and ``mkmquad cut``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import typer

from ..core.errors import MkmquadError
from ..detect.params import SupportParams
from ..encode.patterns import PATTERNS
from ..pipelines.load import InputOptions, limb_map_of, open_input
from .common import handle_errors, print_json
from .options import DETECTION, INPUTS, InputFile, JsonOpt, takes


def _encode(file: Path, inputs: InputOptions, detection: SupportParams):
    from ..pipelines.detect import STEPS as DETECT_STEPS
    from ..pipelines.detect import run_detect
    from ..pipelines.encode import STEPS, encode_source
    from .habits import steps

    with steps(1 + DETECT_STEPS + STEPS, "encoding") as hook:
        hook("reading")
        src = open_input(file, inputs)
        det = run_detect(src, limb_map_of(src, inputs), detection, progress=hook)
        return src, det, encode_source(src, det, detection.pattern_override, progress=hook)


def _summary(nm, path: Path) -> dict:
    from ..core.limbs import LIMBS

    sup = nm.support
    return {"file": str(path), "frames": nm.n_frames, "fps": nm.fps, "body_size": nm.body_size,
            "units": nm.units, "pattern": nm.pattern.get("pattern"),
            "stance_fraction": {k: float(np.mean(sup[:, j] == 1)) for j, k in enumerate(LIMBS)},
            "spine_points": len(nm.spine), "loop": nm.loop}


@takes(INPUTS, DETECTION)
def encode(
    file: InputFile,
    output: Annotated[Path, typer.Option("-o", "--output", help="The S4D file to write.",
                                         show_default=False)],
    json_out: JsonOpt = False,
    inputs: InputOptions = InputOptions(),
    detection: SupportParams = SupportParams(),
):
    """Encode a motion on the normalized quadruped skeleton and write it as S4D.

    The motion no longer depends on the animal it was captured on: root trajectory and spine
    spline divided by the body size, per leg the scalars s1 s2 s3 and the half-planes of the
    elbow, wrist and phalanx joints; plus the support phases and foot posture found as `detect`
    finds them (same options). Needs 3-D data with full leg chains (a BVH). The format is
    specified in docs/s4d.md.

    Examples:

      mkmquad encode sample_data/dog_D1_009_pace_trot.bvh -o dog.s4d

      mkmquad encode horse.bvh -o horse.s4d --pattern unguligrade --json
    """
    from ..io.s4d import write_s4d

    _, _, nm = _encode(file, inputs, detection)
    write_s4d(nm, output)
    summary = _summary(nm, output)
    if json_out:
        print_json(summary)
    else:
        typer.echo(f"{output}: {nm.n_frames} frames at {nm.fps:.4g} fps, body size "
                   f"{nm.body_size:.4g} {nm.units}, posture {summary['pattern']}, "
                   f"{len(nm.spine)} spine points")


def reconstruct(
    file: Annotated[Path, typer.Argument(help="An S4D file (mkmquad encode).",
                                         show_default=False)],
    output: Annotated[Path, typer.Option("-o", "--output", help="The BVH file to write.",
                                         show_default=False)],
    skeleton: Annotated[Path | None, typer.Option("--skeleton", help="Target body: a BVH file "
                                                  "(its skeleton; its own motion gives the "
                                                  "pose of joints the source lacks).")] = None,
    morphology: Annotated[Path | None, typer.Option("--morphology", help="Target body from "
                                                    "segment lengths (TOML, see docs/encode.md)."
                                                    )] = None,
    pattern: Annotated[Literal[PATTERNS] | None, typer.Option(
        "--pattern", help="The target's foot posture (default: its own).")] = None,
    limb: Annotated[list[str] | None, typer.Option("--limb", help="Name a limb of the TARGET "
                                                   "skeleton (--skeleton): LF=LeftHand_end. "
                                                   "Repeat for each limb.")] = None,
    limbs: Annotated[Path | None, typer.Option("--limbs", help="TOML limb mapping of the "
                                               "TARGET skeleton ([limbs] LF = \"...\"); "
                                               "needed when its names and geometry disagree "
                                               "on sides.")] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="Stick figures of the source and "
                                              "the result, side by side (.png/.svg/.pdf).")]
    = None,
    json_out: JsonOpt = False,
):
    """Rebuild a BVH from an S4D file, on the original body or a new one, analytically.

    Without a target the original skeleton is rebuilt (exact to rounding), and so is a
    --skeleton that is the source's own body. With another --skeleton or --morphology the
    motion is retargeted: feet planted on their footprints during support, the target's foot
    posture (its own, or --pattern) deciding which distal segments lie on the ground, the body
    height adapted so the legs reach. Travel scales by leg length times the target's leg sweep
    (docs/encode.md); the factor, its basis and the speeds are printed. The target's limbs are
    the ones `mkmquad info` reports for it; a target whose joint names contradict its geometry
    on sides is refused unless --limbs/--limb name its four limbs. Clamped legs are counted.

    Examples:

      mkmquad reconstruct dog.s4d -o dog_again.bvh

      mkmquad reconstruct dog.s4d --morphology horse.toml -o dog_as_horse.bvh --plot sticks.png
    """
    from ..encode.morphology import read_morphology
    from ..encode.reconstruct import reconstruct as rebuild
    from ..encode.retarget import retarget
    from ..encode.targets import original_target
    from ..io.bvh import write_bvh
    from ..io.s4d import read_s4d
    from ..pipelines.bodies import body_from_bvh

    if skeleton is not None and morphology is not None:
        raise typer.BadParameter("give --skeleton or --morphology, not both")
    if not file.exists():
        raise MkmquadError("no such file", file)
    nm = read_s4d(file)
    if skeleton is None and morphology is None:
        target = original_target(nm)
        result = rebuild(nm, target, threads=os.cpu_count() or 1)
    else:
        if (limb or limbs) and skeleton is None:
            raise typer.BadParameter("--limb/--limbs name the limbs of a --skeleton target")
        if skeleton is not None:
            explicit, method = _target_limbs(limb, limbs)
            body = body_from_bvh(skeleton, explicit, method)
        else:
            body = read_morphology(morphology)
        target = body.target
        result = retarget(nm, target, pattern, body.units, body.pattern)
    write_bvh(result.motion, output)
    target_lm = None if skeleton is None and morphology is None else body.limb_map
    if plot is not None:
        _stick_plot(nm, target, result, plot)
    report = {"file": str(file), "output": str(output), "frames": nm.n_frames,
              "body_size": target.generic.body_size, "pattern": result.pattern,
              "clamped_frames": result.clamped, "travel": result.travel,
              "target_limbs": None if target_lm is None else target_lm.to_dict(),
              "notes": result.notes}
    if json_out:
        print_json(report)
    else:
        typer.echo(f"{output}: {nm.n_frames} frames on body size "
                   f"{target.generic.body_size:.4g}; clamped frames "
                   + ", ".join(f"{k} {v}" for k, v in result.clamped.items()))
        for note in result.notes:
            typer.echo(f"note: {note}")


def _target_limbs(limb, limbs):
    from ..io.limb_file import parse_limb_options, read_limb_file

    explicit: dict = {}
    method = "option"
    if limbs is not None:
        explicit.update(read_limb_file(limbs))
        method = "file"
    if limb:
        explicit.update(parse_limb_options(limb))
    return explicit or None, method


def _stick_plot(nm, target, result, path: Path) -> None:
    from ..encode.reconstruct import reconstruct as rebuild
    from ..encode.targets import original_target
    from ..plot.sticks import stick_figures

    def legs(g):
        return {k: [j for j in g.legs[k].joints if j is not None] for k in g.legs}

    bodies = []
    if nm.skeleton is not None:
        src = original_target(nm)
        bodies.append(("source", rebuild(nm, src).positions, src.skeleton.parents,
                       legs(src.generic)))
    bodies.append(("result", result.positions, target.skeleton.parents, legs(target.generic)))
    n = nm.n_frames
    start = n // 3
    frames = np.unique(np.linspace(start, min(n - 1, start + max(12, int(nm.fps * 0.6))), 12)
                       .astype(int))
    stick_figures(bodies, path, frames, nm.support)


@takes(INPUTS, DETECTION)
def cut(
    file: InputFile,
    output: Annotated[Path, typer.Option("-o", "--output", help="Write .s4d (normalized) or "
                                         ".bvh (on the original body).", show_default=False)],
    bout: Annotated[int, typer.Option("--bout", help="Bout number, as `mkmquad classify` lists "
                                      "them (from 0).", min=0)] = 0,
    loop: Annotated[bool, typer.Option("--loop", help="Make it a seamless cycle: whole strides, "
                                       "ends matched in posture and velocity, heading drift "
                                       "removed, the displacement per cycle stored.")] = False,
    json_out: JsonOpt = False,
    inputs: InputOptions = InputOptions(),
    detection: SupportParams = SupportParams(),
):
    """Cut one bout found by `classify` (a trot, a gallop) out of a motion, optionally as a loop.

    With --loop, the run of whole strides of the bout whose first and last postures match best
    (at least two strides when the bout has them) is made seamless.

    Examples:

      mkmquad cut sample_data/dog_D1_009_pace_trot.bvh --bout 1 --loop -o trot_loop.s4d

      mkmquad cut gallop.bvh --bout 0 --loop -o gallop_loop.bvh
    """
    from ..encode.cut import bout_cycle
    from ..encode.cut import cut as cut_motion
    from ..encode.reconstruct import reconstruct as rebuild
    from ..encode.targets import original_target
    from ..gait.params import GaitParams
    from ..io.bvh import write_bvh
    from ..io.s4d import write_s4d
    from ..pipelines.classify import classify_detection

    suffix = output.suffix.lower()
    if suffix not in (".s4d", ".bvh"):
        raise typer.BadParameter("-o must end in .s4d or .bvh")
    src, det, nm = _encode(file, inputs, detection)
    ga = classify_detection(det, GaitParams())
    if not ga.bouts:
        raise MkmquadError("classify finds no bout (two or more steady strides of one gait)",
                           file)
    if bout >= len(ga.bouts):
        raise MkmquadError(f"there are {len(ga.bouts)} bouts (0-{len(ga.bouts) - 1}); "
                           f"no bout {bout}", file)
    b = ga.bouts[bout]
    start, end = b.start, b.end
    if loop:  # the whole strides of the bout whose ends match best
        start, end = bout_cycle(nm, ga, bout)
    piece = cut_motion(nm, start, end, loop=loop)
    if suffix == ".s4d":
        write_s4d(piece, output)
    else:
        write_bvh(rebuild(piece, original_target(piece)).motion, output)
    strides = sum(1 for s in ga.strides if start <= s.start < end)
    report = {"file": str(file), "output": str(output), "bout": bout, "gait": b.gait,
              "start": start, "end": end, "strides": strides, "loop": piece.loop}
    if json_out:
        print_json(report)
    else:
        typer.echo(f"{output}: bout {bout} ({b.gait}), {strides} strides, frames "
                   f"{start}-{end}" + (", looped" if loop else ""))


encode = handle_errors(encode)
reconstruct = handle_errors(reconstruct)
cut = handle_errors(cut)
