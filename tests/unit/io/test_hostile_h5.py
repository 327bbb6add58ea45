"""Issue 18, point 1 (and 4 for HDF5): reading an .h5 never unpickles, never reads another file,
and refuses a declared size over the limits before allocating it."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from h5files import dlc_labels, payload, write_fixed_h5, write_table_h5
from testdata import bounded

from mkmquad_cli import MkmquadError, TrackOptions, load
from mkmquad_cli.io.hdf5 import safe_unpickle
from mkmquad_cli.io.registry import detect_format

LABELS = dlc_labels(["LFhoof", "RFhoof", "nose"])
VALUES = np.arange(5 * 9, dtype=float).reshape(5, 9) + 0.5
VALUES[:, 2::3] = 0.9  # likelihoods


def read_or_clean_error(path):
    try:
        return load(path, TrackOptions(fps=30)).points
    except MkmquadError as e:
        assert "\n" not in str(e) and str(path) in str(e)
        return e


@pytest.mark.parametrize("where", ["root attribute", "table attribute", "object column"])
def test_pickle_payloads_never_run(tmp_path, where):
    marker = tmp_path / "pwned"
    evil = np.bytes_(payload(marker))
    path = tmp_path / "evil.h5"
    if where == "root attribute":  # fired in format sniffing (tables.open_file) before
        write_table_h5(path, LABELS, VALUES, root_attrs={"note": evil})
    elif where == "table attribute":
        write_table_h5(path, LABELS, VALUES, group_attrs={"non_index_axes": evil})
    else:
        write_fixed_h5(path, LABELS, VALUES, object_column=payload(marker))
    assert detect_format(path) == "dlc-h5"
    result = read_or_clean_error(path)
    assert not marker.exists(), "unpickling the file ran code"
    if where == "root attribute":  # an attribute nobody needs: the read is clean
        np.testing.assert_array_equal(result.positions[:, 0], VALUES[:, :2])
    else:
        assert isinstance(result, MkmquadError)
        assert "refused" in str(result) or "never unpickles" in str(result)


def test_restricted_unpickler_refuses_every_global(tmp_path):
    import pickle

    for obj in (print, np.float64(1.0), object(), {1, 2}.__class__, range(3)):
        with pytest.raises(MkmquadError, match="refused"):
            safe_unpickle(pickle.dumps(obj, protocol=2), tmp_path, "x")
    assert safe_unpickle(pickle.dumps([("a", "b", 1, 2.5, None)], protocol=0), tmp_path, "x") \
        == [("a", "b", 1, 2.5, None)]


def test_both_pandas_layouts_read_the_same(tmp_path):
    a = load(write_table_h5(tmp_path / "t.h5", LABELS, VALUES), TrackOptions(fps=30)).points
    b = load(write_fixed_h5(tmp_path / "f.h5", LABELS, VALUES), TrackOptions(fps=30)).points
    assert a.names == b.names == ("LFhoof", "RFhoof", "nose")
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.positions[:, 1], VALUES[:, 3:5])
    np.testing.assert_array_equal(a.confidence, VALUES[:, 2::3])


def test_column_order_follows_the_frame_not_the_block(tmp_path):
    import pickle

    order = LABELS[3:6] + LABELS[:3] + LABELS[6:]
    path = write_table_h5(tmp_path / "o.h5", LABELS, VALUES, group_attrs={
        "non_index_axes": np.bytes_(pickle.dumps([(1, order)], protocol=0))})
    pts = load(path, TrackOptions(fps=30)).points
    assert pts.names == ("RFhoof", "LFhoof", "nose")
    np.testing.assert_array_equal(pts.positions[:, 0], VALUES[:, 3:5])


def test_links_into_other_files_are_refused(tmp_path):
    secret = tmp_path / "secret.bin"
    secret.write_bytes(np.arange(48, dtype="<f8").tobytes())
    ext = write_table_h5(tmp_path / "ext.h5", LABELS, VALUES)
    with h5py.File(ext, "a") as h5:
        h5["elsewhere"] = h5py.ExternalLink(str(tmp_path / "other.h5"), "/x")
    assert "external link" in str(read_or_clean_error(ext))
    raw = write_table_h5(tmp_path / "raw.h5", LABELS, VALUES)
    with h5py.File(raw, "a") as h5:
        h5.create_dataset("leak", shape=(48,), dtype="<f8", external=[(str(secret), 0, 384)])
    assert "another file" in str(read_or_clean_error(raw))


def test_decompression_bomb_refused_before_allocating(tmp_path):
    """10 million declared rows in a few kB: refused with the sizes, without allocating them."""
    path = write_table_h5(tmp_path / "bomb.h5", LABELS, VALUES)
    with h5py.File(path, "a") as h5:
        g = h5["df_with_missing"]
        attrs = dict(g["table"].attrs)
        del g["table"]
        dt = np.dtype([("index", "<i8"), ("values_block_0", "<f8", (9,))])
        t = g.create_dataset("table", shape=(10_000_000,), dtype=dt, chunks=(65536,),
                             compression="gzip")
        for k, v in attrs.items():
            t.attrs[k] = v
    assert path.stat().st_size < 1_000_000
    err = bounded(lambda: read_or_clean_error(path), seconds=5, megabytes=50)
    assert isinstance(err, MkmquadError)
    assert "10000000 frames" in str(err) and "--max-frames" in str(err)
    small = load(write_table_h5(tmp_path / "ok.h5", LABELS, VALUES),
                 TrackOptions(fps=30, max_frames=5)).points
    assert small.n_frames == 5
    with pytest.raises(MkmquadError, match="declares 5 frames, over the limit of 4"):
        load(tmp_path / "ok.h5", TrackOptions(fps=30, max_frames=4))


def test_max_frames_is_a_command_option(tmp_path):
    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app

    path = write_table_h5(tmp_path / "ok.h5", LABELS, VALUES)
    res = CliRunner().invoke(app, ["info", str(path), "--fps", "30", "--max-frames", "4"])
    assert res.exit_code == 1
    assert "declares 5 frames, over the limit of 4 (raise it with --max-frames)" in res.output
    assert CliRunner().invoke(app, ["info", str(path), "--fps", "30"]).exit_code == 0
