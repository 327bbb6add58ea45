"""``mkmquad animate``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..core.errors import MkmquadError
from .common import handle_errors, print_json
from .options import JsonOpt


def animate(
    scenario: Annotated[Path, typer.Argument(help="The scenario (TOML; docs/engine.md).",
                                             show_default=False)],
    output: Annotated[Path, typer.Option("-o", "--output", help="BVH to write (one per "
                                         "character: NAME added to the stem when there are "
                                         "several).", show_default=False)],
    video: Annotated[Path | None, typer.Option("--video", help="Also render the scene: .mp4 "
                                               "or .avi (side view, feet coloured in support)."
                                               )] = None,
    metrics_out: Annotated[Path | None, typer.Option("--metrics", help="Write the run's "
                                                     "figures (step timing, real-time factor, "
                                                     "foot slide, clamped legs, transitions) "
                                                     "as JSON.")] = None,
    json_out: JsonOpt = False,
):
    """Play a scenario through the real-time engine, offline, and record it.

    Characters (a BVH skeleton or a morphology file each) play S4D motions (mkmquad encode,
    cut --loop) on a terrain (flat, slope, height map), driven by timed commands: start (a
    second start plays a motion alongside), gait (through the planned transition states),
    priority (blends concurrent motions per body part), speed, stop. Feet are planted on the
    terrain during support, in each body's own posture; bodies follow the ground.

    Examples:

      mkmquad animate sample_data/scenarios/dog_slope.toml -o dog.bvh --video dog.mp4

      mkmquad animate sample_data/scenarios/herd.toml -o herd.bvh --metrics herd.json
    """
    import json

    from ..engine.scenario import read_scenario
    from ..io.atomic import atomic_write
    from ..pipelines.animate import animate as run
    from ..pipelines.animate import metrics, write_outputs

    if output.suffix.lower() != ".bvh":
        raise typer.BadParameter("-o must end in .bvh")
    if not scenario.exists():
        raise MkmquadError("no such file", scenario)
    sc = read_scenario(scenario)
    with typer.progressbar(length=sc.n_frames, label="animate", file=__import__("sys").stderr
                           ) as bar:
        an = run(sc, progress=lambda f: bar.update(1))
    paths = write_outputs(an, output)
    if video is not None:
        from ..plot.render import render

        render(an, video)
    report = metrics(an)
    report["outputs"] = [str(p) for p in paths]
    if metrics_out is not None:
        with atomic_write(metrics_out) as f:
            f.write(json.dumps(report, indent=2, sort_keys=True) + "\n")
    if json_out:
        print_json(report)
    else:
        typer.echo(f"{len(paths)} BVH file(s): {', '.join(str(p) for p in paths)}; "
                   f"{report['frames']} frames, mean step {report['step_ms']['mean']:.2f} ms "
                   f"({report['real_time_factor']:.1f}x real time), foot slide "
                   f"{report['foot_slide_leglen_max']:.3g} leg lengths, "
                   f"{len(report['transitions'])} gait change(s)")


animate = handle_errors(animate)
