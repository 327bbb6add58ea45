"""Malformed track tables end in a clean error (or read), never a traceback."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from testdata import DATA, bounded
from tiers import cases

from mkmquad_cli import MkmquadError, TrackOptions, load

VHDC = (DATA / "Horse1_M1_walk1_kinematics.txt").read_bytes()
OPTS = TrackOptions(columns=("Head", "Withers", "Sacrum", "FL", "FR", "HL", "HR"), fps=60,
                    units="m", up_axis="z")


def load_or_clean_error(tmp_path, data: bytes, name="t.csv", options=TrackOptions(fps=30)):
    p = tmp_path / name
    p.write_bytes(data)
    try:
        return bounded(lambda: load(p, options))
    except MkmquadError as e:
        assert "\n" not in e.message
        return None


def test_truncated_marker_table(tmp_path):
    for cut in np.linspace(0, len(VHDC) - 1, cases(500)).astype(int):
        load_or_clean_error(tmp_path, VHDC[:cut], "h.txt", OPTS)


def test_dlc_csv_header_damage(tmp_path):
    head = (b"scorer,s,s,s\nbodyparts,nose,nose,nose\ncoords,x,y,likelihood\n"
            b"0,1,2,0.9\n1,3,4,0.8\n")
    for cut in range(0, len(head), 3):
        load_or_clean_error(tmp_path, head[:cut] + b"\n")
    load_or_clean_error(tmp_path, head.replace(b"0.8", b"oops"))


@settings(max_examples=cases(1500), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(junk=st.binary(max_size=300))
def test_binary_junk_tables(tmp_path, junk):
    load_or_clean_error(tmp_path, junk)


@settings(max_examples=cases(1000), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cells=st.lists(st.text(alphabet="0123456789.,-eaxnN \\t", max_size=8), min_size=1,
                      max_size=12))
def test_random_header_tables(tmp_path, cells):
    text = "a_x,a_y,b_x,b_y\n" + "\n".join(cells) + "\n"
    load_or_clean_error(tmp_path, text.encode())


def test_junk_with_every_suffix(tmp_path):
    rng = np.random.default_rng(3)
    for suffix in (".h5", ".slp", ".c3d", ".csv", ".tsv", ".txt", ".bvh"):
        for size in (0, 10, 2000):
            load_or_clean_error(tmp_path, rng.integers(0, 256, size).astype(np.uint8).tobytes(),
                                f"junk{suffix}")
    # a real HDF5 file that is not a DeepLabCut table
    import h5py

    with h5py.File(tmp_path / "other.h5", "w") as h5:
        h5["x"] = np.arange(2.0)
    load_or_clean_error(tmp_path, (tmp_path / "other.h5").read_bytes(), "other2.h5")


def test_wrong_encodings_fail_cleanly(tmp_path):
    for encoding in ("utf-16", "utf-32"):
        text = VHDC.decode("utf-8", "replace").encode(encoding)
        assert load_or_clean_error(tmp_path, text, "h.txt", OPTS) is None
    load_or_clean_error(tmp_path, VHDC[:2000] + b"\xe9\xff\xfe" + VHDC[2000:4000], "h.txt", OPTS)
