"""Issue 26, point 5: huge finite values. Root positions of 1e300 in a BVH, or a 1.797e308
cell in a DLC CSV, gave strides of speed, stride length and Froude number inf (exit 0); BVH
offsets of 1e154 an internal IndexError in gait/strides.py, DLC x, y of 1e308 on 5 frames an
internal LinAlgError in detect/ground.py. A coordinate beyond what can be analysed (1e12 in
the file's units) is now a one-line error naming the file, the point and the frame; and the
fuzz harness's finds of the same family (a C3D whose float32 overflowed, a limb with unknown
samples and no contact, a movement file's names and confidences) each have a test here."""

from __future__ import annotations

import numpy as np
import pytest
from fuzzseeds import _tracked, _trot, c3d_seed, dlc_csv, movement_seed, side_view
from testdata import DOG_SAMPLE

from mkmquad_cli import MkmquadError, TrackOptions, load
from mkmquad_cli.pipelines.load import MAX_COORDINATE


@pytest.fixture(scope="module")
def trot():
    names, pos = _tracked(_trot())
    return names, pos, side_view(pos)


def bvh_with(tmp_path, edit) -> str:
    """The dog sample with its MOTION rows edited (``edit(k, cells)``) or its text."""
    text = DOG_SAMPLE.read_text()
    head, motion = text.split("MOTION\n", 1)
    lines = motion.split("\n")
    for k in range(2, len(lines)):
        if lines[k].strip():
            cells = lines[k].split()
            edit(k - 2, cells)
            lines[k] = " ".join(cells)
    p = tmp_path / "huge.bvh"
    p.write_text(head + "MOTION\n" + "\n".join(lines))
    return p


def refused(path, match, options=TrackOptions(fps=30)):
    with pytest.raises(MkmquadError, match=match) as e:
        load(path, options)
    assert str(e.value).startswith(f"{path}: ") and "\n" not in str(e.value)
    return str(e.value)


def test_root_positions_of_1e300_are_refused_not_strides_of_infinite_speed(tmp_path):
    def edit(k, cells):
        cells[0] = repr(float(cells[0]) * 1e300)
    msg = refused(bvh_with(tmp_path, edit), "frame 0: a coordinate of")
    assert msg.endswith(f"beyond the {MAX_COORDINATE:g} (in the file's units) that can be "
                        "analysed")
    one = bvh_with(tmp_path, lambda k, c: c.__setitem__(0, "1e300") if k == 100 else None)
    refused(one, r"point 'Hips', frame 100: a coordinate of 1e\+300")


def test_offsets_of_1e154_are_refused_not_an_internal_error(tmp_path):
    text = DOG_SAMPLE.read_text()
    at = text.index("OFFSET", text.index("JOINT LeftForeArm"))
    end = text.index("\n", at)
    p = tmp_path / "off.bvh"
    p.write_text(text[:at] + "OFFSET 0.0 -1e154 0.0" + text[end:])
    refused(p, r"point 'LeftForeArm', frame 0: a coordinate of -?[0-9.]+e\+15[34]")


def test_a_dlc_cell_of_1_797e308_and_x_y_of_1e308_on_five_frames(tmp_path, trot):
    names, _, xy = trot
    big = xy.copy()
    big[10, 3, 0] = 1.797e308
    p = tmp_path / "cell.csv"
    p.write_bytes(dlc_csv(names, big))
    refused(p, rf"point {names[3]!r}, frame 10: a coordinate of 1\.797e\+308")
    five = xy.copy()
    five[20:25] = 1e308
    p.write_bytes(dlc_csv(names, five))
    refused(p, r"frame 20: a coordinate of 1e\+308")
    fine = xy * 1e6  # large, not absurd: read, and its strides finite
    p.write_bytes(dlc_csv(names, fine))
    from mkmquad_cli import classify_detection, limb_map_of, open_input, run_detect

    src = open_input(p)
    ga = classify_detection(run_detect(src, limb_map_of(src)))
    assert ga.strides and all(np.isfinite(s.speed) for s in ga.strides)


def test_a_c3d_whose_float32_overflowed_reads_those_samples_as_missing(tmp_path, trot):
    pytest.importorskip("ezc3d", reason="the c3d extra is not installed")
    names, pos, _ = trot
    big = pos.copy()
    big[5:9, 2] = 1e300  # stored as float32: inf
    p = tmp_path / "s.c3d"
    p.write_bytes(c3d_seed(tmp_path, names, big))
    pts = load(p).points
    assert np.isnan(pts.positions[5:9, 2]).all() and not np.isinf(pts.positions).any()
    assert np.isfinite(pts.positions[:5]).all()


def test_a_limb_with_unknown_samples_and_no_contact_is_no_internal_error():
    """The fuzz harness's C3D of case 57 (seed 18): a hoof missing for a while and never down
    made `_doubtful_frames` index an empty array (the issue's IndexError)."""
    from mkmquad_cli.gait.strides import analyze_gait

    stance = {"LF": [(0, 10), (30, 40), (60, 70)], "RF": [(15, 25), (45, 55)],
              "LH": [(15, 25), (45, 55)], "RH": []}
    ga = analyze_gait(stance, 30.0, 80, unknown={"RH": [(5, 9), (70, 75)]})
    assert ga.strides and all(s.touchdown["RH"] is None for s in ga.strides)


def test_movement_names_are_cleaned_and_confidences_judged(tmp_path, trot):
    pytest.importorskip("xarray", reason="the movement extra is not installed")
    from mkmquad_cli.core.points import Points
    from mkmquad_cli.io.movement import write_movement

    names, _, xy = trot
    conf = np.full(xy.shape[:2], 0.95)
    conf[3, 1] = np.nan
    conf[4, 2] = 0.3
    hostile = ["a\x1b[31mred", *names[1:]]
    write_movement(Points(tuple(hostile), xy, 30.0, "-y", "px", conf, source="s", format="dlc"),
                   tmp_path / "m.nc")
    pts = load(tmp_path / "m.nc").points
    assert pts.names[0] == "a[31mred"  # the escape character removed, as every reader does
    assert np.isnan(pts.positions[3, 1]).all() and pts.confidence[3, 1] == 0.0
    assert np.isnan(pts.positions[4, 2]).all()  # under --min-likelihood
    assert np.isfinite(pts.positions[5]).all()
    conf[6, 0] = np.inf
    write_movement(Points(tuple(names), xy, 30.0, "-y", "px", conf, source="s", format="dlc"),
                   tmp_path / "m.nc")
    refused(tmp_path / "m.nc", rf"keypoint {names[0]!r}, frame 6: confidence inf")
    twice = [*names[:-1], names[0]]
    write_movement(Points(tuple(twice), xy, 30.0, "-y", "px", source="s", format="dlc"),
                   tmp_path / "m.nc")
    refused(tmp_path / "m.nc", "two points are named")


def test_a_movement_file_is_parsed_with_its_size_checked_and_no_link_followed(tmp_path, trot):
    pytest.importorskip("xarray", reason="the movement extra is not installed")
    import h5py

    names, _, xy = trot
    p = tmp_path / "m.nc"
    p.write_bytes(movement_seed(tmp_path, names, xy))
    refused(p, "the position variable declares 82 frames, over the limit of 50",
            TrackOptions(max_frames=50))
    with h5py.File(p, "a") as h5:
        h5["elsewhere"] = h5py.ExternalLink("/etc/passwd", "/x")
    refused(p, "refused: 'elsewhere' is an external link to '/etc/passwd'")


def test_an_s4d_its_reader_would_refuse_is_never_written(tmp_path):
    """The fuzz harness's BVH of case 1,246 (seed 7): a joint name of 5,000 characters was
    encoded into an S4D file that every command then refused."""
    from dataclasses import replace

    from testdata import DATA

    from mkmquad_cli.io.s4d import S4DFormatError, read_s4d, write_s4d

    nm = read_s4d(DATA / "s4d" / "v1.0_synth_walk.s4d")
    sk = nm.skeleton
    bad = replace(nm, skeleton=replace(sk, names=(sk.names[0], "x" * 5000, *sk.names[2:])))
    with pytest.raises(S4DFormatError) as e:
        write_s4d(bad, tmp_path / "bad.s4d")
    assert str(e.value) == (f"{tmp_path / 'bad.s4d'}: cannot write this motion as S4D: header: "
                            "skeleton is invalid (names must be unique, printable strings)")
    assert not list(tmp_path.iterdir())


def test_a_truncated_c3d_is_refused_not_read_short(tmp_path, trot):
    """The grown harness (seed 3): ezc3d read a C3D cut in its data section as a shorter
    motion, in silence (82 frames -> 39). The header's frame count is checked."""
    pytest.importorskip("ezc3d", reason="the c3d extra is not installed")
    names, pos, _ = trot
    data = c3d_seed(tmp_path, names, pos)
    p = tmp_path / "cut.c3d"
    p.write_bytes(data)
    assert load(p).points.n_frames == 82
    p.write_bytes(data[:len(data) // 2])
    refused(p, "C3D file truncated: its header declares 82 frames, the file holds 39")


def test_no_reference_touchdown_and_no_point_at_all(tmp_path):
    """The grown harness's last finds (seed 26): a table scaled to 1e-300 whose reference limb
    never touched down made `_pick` index an empty stride list (m = -1 read as a stride; case
    247), and a C3D whose point count was damaged to 0 an internal error in the limb map
    (case 8,765)."""
    from mkmquad_cli.gait.strides import analyze_gait

    ga = analyze_gait({"LF": [(5, 10), (20, 25)], "RF": [], "LH": [], "RH": []}, 30.0, 40)
    assert ga.strides == []
    pytest.importorskip("ezc3d", reason="the c3d extra is not installed")
    p = tmp_path / "none.c3d"
    p.write_bytes(c3d_seed(tmp_path, [], np.zeros((5, 0, 3))))
    refused(p, "the file holds no points")


@pytest.mark.slow  # (3.3 s: the movement reader's imports in a child)
def test_a_damaged_movement_file_is_one_line_not_h5netcdf_traceback(tmp_path, trot):
    """The grown harness (seed 18): h5netcdf, failing to open a damaged .nc, printed
    "Exception ignored ... AttributeError: 'File' object has no attribute '_writable'" on
    stderr (kept: tests/data/fuzz/movement_h5netcdf_traceback.nc, the harness's movement seed
    with byte 501 XOR 172). The file now parses in a child, after h5py's own checks."""
    pytest.importorskip("xarray", reason="the movement extra is not installed")
    import subprocess
    import sys

    from testdata import DATA, REPO

    names, _, xy = trot
    data = movement_seed(tmp_path, names, xy)
    cuts = []
    for cut in (len(data) // 2, len(data) - 100, 600):
        cuts.append(tmp_path / f"cut{cut}.nc")
        cuts[-1].write_bytes(data[:cut])
    for p in [DATA / "fuzz" / "movement_h5netcdf_traceback.nc", *cuts]:
        res = subprocess.run([sys.executable, "-m", "mkmquad_cli", "info", str(p)],
                             capture_output=True, text=True, cwd=REPO, timeout=120)
        assert res.returncode == 1, res.stdout
        assert res.stderr.count("\n") == 1 and res.stderr.startswith(f"mkmquad: error: {p}: ")
