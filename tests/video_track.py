"""A video-derived 2-D track made here, with the video it comes from: a synthetic trot (gait.synth)
filmed from the side by a camera that pans with the animal (posts on the ground go by), and the
keypoints in that video's pixels as a marker table under the video's own stem (``trot.csv``
beside ``trot.mp4``), as a tracker writes them. For the viewer's test and its screenshot in
docs (the DeepLabCut horse's video has no licence to be shown there).

Run:  python tests/video_track.py OUTDIR   (writes OUTDIR/trot.mp4 and OUTDIR/trot.csv)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 640, 360


def write_video_track(folder: str | Path, strides: int = 6, fps: float = 30.0) -> tuple[Path, Path]:
    import cv2

    from mkmquad_cli.gait.synth import SynthSpec, write_synth
    from mkmquad_cli.io.tracks import TrackOptions
    from mkmquad_cli.pipelines.load import load
    from mkmquad_cli.plot.overlay import video_writer

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    bvh = folder / "trot_source.bvh"
    write_synth(SynthSpec(gait="trot", strides=strides, fps=fps, noise_deg=0.3, units="cm"), bvh)
    pts = load(bvh, TrackOptions(), None).points
    bvh.unlink()
    bvh.with_suffix(".truth.json").unlink(missing_ok=True)
    pos = pts.positions  # (F, P, 3), y up, travelling along +x
    body = pos[:, :, 0].mean(axis=1)
    size = np.ptp(pos[0, :, 0])
    scale = 0.55 * WIDTH / size  # pixels per cm
    pan = np.convolve(np.pad(body, 7, mode="edge"), np.ones(15) / 15, mode="valid")
    ground_y = 0.86 * HEIGHT
    px = (pos[:, :, 0] - pan[:, None]) * scale + WIDTH / 2
    py = ground_y - pos[:, :, 1] * scale
    parents = pts.parents
    video = folder / "trot.mp4"
    with video_writer(video, fps, (WIDTH, HEIGHT)) as out:
        for f in range(pts.n_frames):
            img = np.empty((HEIGHT, WIDTH, 3), np.uint8)
            img[: int(ground_y)] = (235, 215, 190)  # sky (BGR)
            img[int(ground_y):] = (90, 140, 110)  # grass
            first = int(np.floor((pan[f] - WIDTH / 2 / scale) / 40.0)) - 1
            for k in range(first, first + int(WIDTH / scale / 40.0) + 3):  # a post every 40 cm
                x = int(round((k * 40.0 - pan[f]) * scale + WIDTH / 2))
                if -10 <= x <= WIDTH + 10:
                    cv2.rectangle(img, (x - 3, int(ground_y - 45)), (x + 3, int(ground_y + 4)),
                                  (60, 80, 120), -1)
            p = np.stack([px[f], py[f]], axis=1).round().astype(int)
            for i, par in enumerate(parents):
                if par >= 0:
                    cv2.line(img, tuple(p[par]), tuple(p[i]), (40, 60, 95), 7, cv2.LINE_AA)
            cv2.ellipse(img, tuple((p[0] + p[3]) // 2), (int(0.5 * np.hypot(*(p[3] - p[0]))) + 6,
                        13), float(np.degrees(np.arctan2(*(p[3] - p[0])[::-1]))), 0, 360,
                        (40, 60, 95), -1, cv2.LINE_AA)
            out.write(img)
    table = folder / "trot.csv"
    cols = {"frame": np.arange(pts.n_frames)}
    for j, name in enumerate(pts.names):
        cols[f"{name}_x"] = np.round(px[:, j], 2)
        cols[f"{name}_y"] = np.round(py[:, j], 2)
    header = ",".join(cols)
    rows = np.column_stack(list(cols.values()))
    np.savetxt(table, rows, delimiter=",", header=header, comments="", fmt="%.6g")
    return table, video


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    print(*write_video_track(sys.argv[1]))
