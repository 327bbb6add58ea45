"""The fuzz harness of issues 18 and 26, a seeded slice: hostile inputs of every kind (each
reader's file, a scene, a batch over a glob, a command writing onto its input, a direct call
into a compiled kernel) and class (`tests/fuzzcases.py`), each run through everything a user
would run on it (`tests/fuzzchecks.py`: read, limbs, detect, classify, encode, reconstruct;
animate; batch twice) and judged: a correct result (no internal error, no NaN or inf in an
output) or a one-line error, within 10 s, with no payload run. `benchmarks/fuzz.py` runs the
same for >= 10,000."""

from __future__ import annotations

import pytest
from fuzzcases import CLASSES, SPECIAL, run, seeds, stage_counts, summary
from tiers import FULL, cases, spread


def test_hostile_inputs_of_every_kind_through_every_pipeline(tmp_path):
    seed_files = seeds(tmp_path)
    results = run(seed_files, cases(360, fast=40), 18, tmp_path)
    fails = [r[:4] for r in results if r[2] == "FAIL"]
    assert not fails, summary(results) + "\n" + "\n".join(map(str, fails[:12]))
    assert {r[0] for r in results} == set(seed_files) | set(SPECIAL)
    if FULL:
        assert {r[1] for r in results} == {"seed", *CLASSES}
    # size bombs are refused, not read
    assert all(r[2] == "error" for r in results if r[1] == "bomb" and r[0] not in SPECIAL)
    # the pipelines ran, not only the readers: every seed to its last stage, and what
    # survives the damage
    last = {"bvh": "reconstruct", "s4d": "reconstruct", "table-header": "classify",
            "table": "classify", "scene": "outputs", "batch": "batch2", "overwrite": "command",
            "kernel": "kernel"}
    for kind, cls, outcome, _, stages, *_ in results:
        if cls == "seed":
            assert outcome == "ok" and stages[-1].startswith(last.get(kind, "classify")), (
                kind, stages)
    reached = stage_counts(results)
    for stage in ("detect", "classify", "encode", "reconstruct", "animate", "batch2", "command"):
        assert reached.get(stage, 0) > 0, (stage, reached)
    assert any(s.startswith("kernel ") for s in reached)


def test_truncated_c3d_files_end_cleanly(tmp_path):
    """ezc3d never returned on a C3D cut inside its parameter section (byte 518 of the first
    seed: found by this harness); every cut now ends in a read or a clean error, in its own
    process so that a hang is a failure, not a stuck test run."""
    import subprocess
    import sys

    from fuzzseeds import HERE

    pytest.importorskip("ezc3d", reason="the c3d extra is not installed")

    code = ("import sys\n"
            f"sys.path[:0] = [{str(HERE.parent)!r}, {str(HERE)!r}]\n"
            "from pathlib import Path\n"
            "import numpy as np\n"
            "from fuzzseeds import c3d_seed\n"
            "from mkmquad_cli.core.errors import MkmquadError\n"
            "from mkmquad_cli.io.c3d import read_c3d\n"
            f"tmp = Path({str(tmp_path)!r})\n"
            "pos = np.arange(120, dtype=float).reshape(10, 4, 3)\n"
            "data = c3d_seed(tmp, ['FL', 'FR', 'HL', 'HR'], pos)\n"
            "n = 0\n"
            f"for cut in {spread(range(0, 2000, 7), fast=60) + [518]!r}:\n"
            "    (tmp / 't.c3d').write_bytes(data[:cut])\n"
            "    try:\n"
            "        read_c3d(tmp / 't.c3d')\n"
            "    except MkmquadError:\n"
            "        n += 1\n"
            "print(n)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=240)
    assert res.returncode == 0, res.stderr[-500:]
    assert int(res.stdout) > 0.7 * len(spread(range(0, 2000, 7), fast=60))  # most cuts are
    # errors; none hangs


def test_the_sleap_file_on_which_sleap_io_never_returns_is_one_line():
    """benchmarks/fuzz.py's case 9,933 (seed 18, issue 18): that harness's SLEAP seed with five
    bytes flipped (240, 3936, 3968, 8187, 12668). sleap-io's load_file then asks for 10 GiB and
    fills it (~0.5 GB/s; it never returned in 120 s, by hand, at 8.8 GB). In its child with a
    memory budget and a deadline, the allocation fails at once: one line naming the file."""
    import time

    pytest.importorskip("sleap_io", reason="the sleap extra is not installed")
    from fuzzseeds import DATA

    from mkmquad_cli.core.errors import MkmquadError
    from mkmquad_cli.pipelines.load import InputOptions, open_input

    path = DATA / "fuzz" / "sleap_hangs_sleap_io.slp"
    t0 = time.monotonic()
    with pytest.raises(MkmquadError) as e:
        open_input(path, InputOptions(fps=30))
    assert time.monotonic() - t0 < 8  # under the parser's deadline: the budget stopped it
    assert str(e.value).startswith(f"{path}: unreadable SLEAP file: Unable to allocate 10.0 GiB")
    assert "\n" not in str(e.value)


def test_a_sleap_file_numbering_its_frames_past_max_frames_is_refused(tmp_path):
    """benchmarks/fuzz.py's case 4,299: a flipped frame number declared 12,976,133 frames (a
    467 MB array, 10 s). The frame count is checked against --max-frames before the array."""
    sio = pytest.importorskip("sleap_io", reason="the sleap extra is not installed")
    import numpy as np

    from mkmquad_cli.core.errors import MkmquadError
    from mkmquad_cli.pipelines.load import InputOptions, open_input

    sk = sio.Skeleton(nodes=["nose", "LFpaw", "RFpaw"])
    video = sio.Video(filename="walk.mp4")
    frames = [sio.LabeledFrame(video=video, frame_idx=f, instances=[
        sio.PredictedInstance.from_numpy(np.array([[f, 1.0], [2, 3], [5, 6]]), sk,
                                         point_scores=np.ones(3))]) for f in (0, 1, 2, 50)]
    path = tmp_path / "far.slp"
    sio.Labels(labeled_frames=frames).save(str(path))
    with pytest.raises(MkmquadError) as e:
        open_input(path, InputOptions(fps=30, max_frames=20))
    assert str(e.value) == (f"{path}: the SLEAP file declares 51 frames, over the limit of 20 "
                            "(raise it with --max-frames)")
    assert open_input(path, InputOptions(fps=30, max_frames=100)).points.n_frames == 51
