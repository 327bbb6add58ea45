"""Issue 27's yardsticks for the engine driven by speed, on every body (tests/drive_measure.py
measures the written BVH files): a speed ramp from Fr 0.1 to 4 and back, classified.

Run:  python benchmarks/drive_yardsticks.py [--bodies cat,dog,horse,bear,elephant,sauropod]
      [--out /tmp/ramps] [--stops] [--curves]

Per body (the presets of `mkmquad body`): the bouts `classify` reads on the BVH against the
model's sequence for its class, the Froude numbers of its gait changes (the root's speed at the
middle of each change, from the last stride of the old gait to the first of the new; the
body's standing hip height as the engine was given it), lambda/h over Alexander's 2.3 Fr^0.3
(median and range over the steady strides), the duty factor's rises within a gait on the way
up, strides whose lags leave their gait's band, and the planted paws' slide (leg lengths).
With --stops, a stop from Fr 0.15 and Fr 1 per body: the time to stand on four planted paws and
the braking against a steady run's accelerations (the real dog's of sample_data); with --curves,
a circle of radius 3 trunk lengths at Fr 1 and a figure-eight at Fr 0.15: the heading's largest
error and the planted paws' slide (test_drive_yardsticks.py holds both to the issue's bounds).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from drive_measure import (  # noqa: E402
    curve_report,
    curve_scene,
    ramp_report,
    ramp_scene,
    steady_run_g,
    stop_report,
    stop_scene,
    stop_times,
)
from testdata import DOG_SAMPLE  # noqa: E402

from mkmquad_cli.engine.scenario import read_scenario  # noqa: E402
from mkmquad_cli.pipelines.animate import animate  # noqa: E402
from mkmquad_cli.pipelines.animate_output import write_outputs  # noqa: E402

#: The bodies: the presets of `mkmquad body` (gait/body.py, data/bodies.toml).
PRESETS = ("cat", "dog", "horse", "bear", "elephant", "sauropod")
#: What classify must read on the ramp, per class (the model's own sequence: docs/locomotion.md).
SEQUENCE = {"mammal": ("walk", "trot", "gallop", "trot", "walk"),
            "ungulate": ("walk", "trot", "gallop", "trot", "walk"),
            "graviportal": ("walk", "amble", "walk")}


def run(name: str, out: Path) -> dict:
    """One body's ramp (Fr 0.1 to 4 and back, or to its class's top), written and measured."""
    spec, path = _preset(name, out)
    cls, hip = spec.locomotion_class, spec.hip_height
    text, duration = ramp_scene(path, hip, cls)
    bvh = _scene(out, f"{name}_ramp", text)
    r = ramp_report(bvh, hip, 1.0)
    ratio = np.array(r.stride_ratio)
    ok = r.sequence_ok(SEQUENCE[cls])
    verdict = "the model's sequence" if ok else "NOT the model's sequence"
    print(f"{name} ({cls}, hip {hip:.3f} m, {duration:.0f} s): bouts {' -> '.join(r.bouts)} "
          f"({verdict})")
    print("   changes: " + ", ".join(f"{a}->{b} at Fr {fr:.2f}" for a, b, fr in r.changes))
    if len(ratio):
        print(f"   lambda/h over 2.3 Fr^0.3: median {np.median(ratio):.2f} "
              f"({ratio.min():.2f}-{ratio.max():.2f}), {np.mean(np.abs(ratio - 1) <= 0.25):.0%} "
              f"within +-25% of {len(ratio)} steady strides")
    print(f"   duty rises on the way up: {len(r.duty_rises)}; lags out of band: "
          f"{len(r.lags_out)}; slide {r.slide:.4f} leg lengths")
    return {"body": name, "sequence_ok": ok, "changes": r.changes, "slide": r.slide}


def _scene(out: Path, name: str, text: str) -> Path:
    scene = out / f"{name}.toml"
    scene.write_text(text)
    bvh = out / f"{name}.bvh"
    write_outputs(animate(read_scenario(scene)), bvh)
    return bvh


def _preset(name: str, out: Path):
    from mkmquad_cli.gait.body import preset, write_body

    spec = preset(name)
    path = out / f"{name}.toml"
    write_body(spec, path)
    return spec, path


def stops(name: str, out: Path) -> None:
    """A stop from Fr 0.15 and Fr 1 at each of `stop_times` (across a stride): time to stand
    (the worst and the range), braking, against the real dog's run."""
    from mkmquad_cli.gait.locomotion import speed_at

    spec, path = _preset(name, out)
    bound = steady_run_g(DOG_SAMPLE, slice(50, 370))
    for fr in (0.15, 1.0):
        v = float(speed_at(fr, spec.hip_height))
        rs = [stop_report(_scene(out, f"{name}_stop{fr}_{at:.2f}", stop_scene(path, v, at)), at)
              for at in stop_times()]
        stand = [r.stand_s for r in rs]
        print(f"{name} stop from Fr {fr}: stands on four planted paws after {max(stand):.2f} s "
              f"at worst, {min(stand):.2f}-{max(stand):.2f} over {len(rs)} stop times across "
              f"a stride (bound 1 s); brakes at {max(r.brake_g for r in rs):.2f} g (the real "
              f"dog's steady run: {bound:.2f} g); its own steady run "
              f"{max(r.steady_g for r in rs):.1e} g")


def curves(name: str, out: Path) -> None:
    """A circle at Fr 1 and a figure-eight at Fr 0.15, radius 3 trunk lengths."""
    from mkmquad_cli.gait.locomotion import speed_at

    spec, path = _preset(name, out)
    for fr, eight in ((1.0, False), (0.15, True)):
        text, turns, omega = curve_scene(path, float(speed_at(fr, spec.hip_height)),
                                         3 * spec.trunk_length, eight)
        err, m = curve_report(_scene(out, f"{name}_curve{fr}", text), turns, omega)
        print(f"{name} {'figure-eight' if eight else 'circle'} at Fr {fr}: heading within "
              f"{err:.2f} deg (bound 5), slide {100 * m['slide']:.2f}% of a leg (bound 1%), "
              f"{m['skating_frames']} skating frames")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bodies", default=",".join(PRESETS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/drive_yardsticks"))
    ap.add_argument("--stops", action="store_true", help="the stops instead of the ramps")
    ap.add_argument("--curves", action="store_true", help="the curves instead of the ramps")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    for body in a.bodies.split(","):
        if a.stops or a.curves:
            if a.stops:
                stops(body, a.out)
            if a.curves:
                curves(body, a.out)
        else:
            run(body, a.out)


if __name__ == "__main__":
    main()
