"""The writer round-trips: read -> write -> read gives the same skeleton and bit-identical values."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from testdata import DATA, DOG_SAMPLE, shared_file

from mkmquad_cli import Motion, read_bvh, write_bvh
from mkmquad_cli.core.skeleton import Skeleton


def assert_same(a: Motion, b: Motion):
    sa, sb = a.skeleton, b.skeleton
    assert sa.names == sb.names
    np.testing.assert_array_equal(sa.parents, sb.parents)
    np.testing.assert_array_equal(sa.offsets, sb.offsets)
    assert sa.channels == sb.channels
    np.testing.assert_array_equal(sa.is_end_site, sb.is_end_site)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.frame_time == b.frame_time


@pytest.mark.parametrize("path", [DOG_SAMPLE, DATA / "human_mixamo_freebvh.bvh"])
def test_round_trip_real_files(tmp_path, path):
    a = read_bvh(path)
    write_bvh(a, tmp_path / "out.bvh")
    assert_same(a, read_bvh(tmp_path / "out.bvh"))


def test_round_trip_cat_with_position_channels_everywhere(tmp_path):
    a = read_bvh(shared_file("cat_keyed/defaultAnim_Walk.bvh"))
    write_bvh(a, tmp_path / "cat.bvh")
    assert_same(a, read_bvh(tmp_path / "cat.bvh"))


def test_writer_is_atomic(tmp_path, monkeypatch):
    """A failure while writing leaves no file and no temp file behind."""
    import mkmquad_cli.io.bvh as bvh

    a = read_bvh(DOG_SAMPLE)

    def boom(out, values, chunk=4096):
        out.write("partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(bvh, "_write_rows", boom)
    with pytest.raises(RuntimeError):
        write_bvh(a, tmp_path / "x.bvh")
    assert list(tmp_path.iterdir()) == []


finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e300,
                   max_value=1e300)


@settings(max_examples=60, deadline=None)
@given(values=st.lists(st.lists(finite, min_size=9, max_size=9), min_size=0, max_size=5),
       frame_time=st.floats(min_value=1e-6, max_value=10, allow_nan=False),
       offsets=st.lists(finite, min_size=9, max_size=9))
def test_round_trip_any_values(tmp_path_factory, values, frame_time, offsets):
    sk = Skeleton(
        names=("Root", "Mid", "Mid_end"),
        parents=np.array([-1, 0, 1]),
        offsets=np.array(offsets, dtype=float).reshape(3, 3),
        channels=(("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),
                  ("Yrotation", "Xrotation", "Zrotation"), ()),
        is_end_site=np.array([False, False, True]),
    )
    m = Motion(sk, np.array(values, dtype=float).reshape(-1, 9), frame_time)
    p = tmp_path_factory.mktemp("rt") / "m.bvh"
    write_bvh(m, p)
    assert_same(m, read_bvh(p))
