"""``mkmquad synth``: synthetic quadruped motions with known footfalls."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .common import handle_errors, print_json
from .options import JsonOpt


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
    period: Annotated[float | None, typer.Option("--period", help="Stride period in seconds "
                                                 "(default: the gait's own for the size).",
                                                 min=0.0)] = None,
    offset: Annotated[str, typer.Option("--offset", help="Time of frame 0 in the footfall "
                                        "timeline, in frames [0, 1), or 'random' (from --seed): "
                                        "footfalls then fall between samples.")] = "0",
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
                         slope_deg=slope, floor=floor, seed=seed, period_s=period,
                         subframe_offset=offset if offset == "random" else float(offset))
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


synth = handle_errors(synth)
