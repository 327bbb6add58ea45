"""Issue 18, point 9: a short, long or truncated row is an error naming its line (never NaN
cells and exit 0), non-ASCII digits are not numbers, comma+tab tables are read."""

from __future__ import annotations

import numpy as np
import pytest
from testdata import shared_file

from mkmquad_cli import TrackFormatError, TrackOptions, load

DLC_HEAD = "scorer,s,s,s,s,s,s\nbodyparts,nose,nose,nose,paw,paw,paw\ncoords,x,y,likelihood,x,y,likelihood\n"


def load_text(tmp_path, text: str | bytes, name="t.csv", options=TrackOptions(fps=30)):
    p = tmp_path / name
    p.write_bytes(text.encode() if isinstance(text, str) else text)
    return load(p, options).points


@pytest.mark.parametrize("sep", [",", "\t", ";", " "])
def test_short_row_in_a_marker_table_names_its_line(tmp_path, sep):
    rows = ["a_x a_y b_x b_y".split(), "1 2 3 4".split(), "5 6 7".split(), "9 10 11 12".split()]
    text = "\n".join(sep.join(r) for r in rows) + "\n"
    with pytest.raises(TrackFormatError, match=r"t.csv:3: row has 3 fields, the first row 4"):
        load_text(tmp_path, text)


def test_long_row_and_truncated_file(tmp_path):
    with pytest.raises(TrackFormatError, match=r":3: row has 5 fields"):
        load_text(tmp_path, "a_x,a_y,b_x,b_y\n1,2,3,4\n5,6,7,8,9\n")
    with pytest.raises(TrackFormatError, match=r":4: .*truncated"):
        load_text(tmp_path, "a_x,a_y,b_x,b_y\n1,2,3,4\n5,6,7,8\n9,10")
    # without a header, the first row sets the count
    with pytest.raises(TrackFormatError, match=r":2: row has 2 fields"):
        load_text(tmp_path, "1,2,3,4,5,6\n1,2\n", options=TrackOptions(fps=30, dims=3))


def test_dlc_csv_cut_mid_row(tmp_path):
    good = DLC_HEAD + "0,1,2,0.9,3,4,0.9\n1,5,6,0.9,7,8,0.9\n"
    pts = load_text(tmp_path, good)
    np.testing.assert_array_equal(pts.positions[1], [[5, 6], [7, 8]])
    for cut in (len(good) - 5, len(good) - 9):
        with pytest.raises(TrackFormatError, match=r":5: row has \d fields.*truncated"):
            load_text(tmp_path, good[:cut])


def test_blank_lines_and_crlf_are_not_rows(tmp_path):
    pts = load_text(tmp_path, "a_x,a_y\r\n1,2\r\n\r\n3,4\r\n\r\n")
    np.testing.assert_array_equal(pts.positions[:, 0], [[1, 2], [3, 4]])


def test_quoted_names_with_separators_still_counted(tmp_path):
    pts = load_text(tmp_path, '"a,1_x","a,1_y"\n1,2\n3,4\n')
    assert pts.names == ("a,1",)
    with pytest.raises(TrackFormatError, match=r":3: row has 1 fields"):
        load_text(tmp_path, '"a,1_x","a,1_y"\n1,2\n3\n')


@pytest.mark.parametrize("digit", ["\u0661", "\uff11", "\u0967"])  # Arabic-Indic, fullwidth, Devanagari
def test_non_ascii_digits_are_not_numbers(tmp_path, digit):
    with pytest.raises(TrackFormatError, match=r":3: column 'a_x' holds a non-numeric value"):
        load_text(tmp_path, f"a_x,a_y\n1,2\n{digit},4\n")
    with pytest.raises(TrackFormatError, match="non-numeric"):
        load_text(tmp_path, DLC_HEAD + f"0,1,2,0.9,3,4,0.9\n1,{digit},6,0.9,7,8,0.9\n")
    with pytest.raises(TrackFormatError):  # nor a header-less first row of them
        load_text(tmp_path, f"{digit},2,3\n4,5,6\n", options=TrackOptions(fps=30, dims=3))


def test_comma_tab_reference_tables_are_read():
    path = shared_file("dog_mann_reference/dog_walk00_joint_pos.txt")
    pts = load(path, TrackOptions(fps=60, units="m")).points
    raw = np.loadtxt(path, delimiter=",")
    assert raw.shape == (593, 81)
    assert pts.positions.shape == (593, 27, 3)
    np.testing.assert_array_equal(pts.positions.reshape(593, 81), raw)


# --------------------------------------------------------------------------- --ragged fill


FILL = TrackOptions(fps=30, ragged="fill")


@pytest.mark.parametrize("sep", [",", "\t", ";", " "])
def test_ragged_fill_reads_short_rows_as_missing_and_counts_the_cells(tmp_path, sep):
    rows = ["a_x a_y b_x b_y".split(), "1 2 3 4".split(), "5 6 7".split(), "9 10".split(),
            "13 14 15 16".split()]
    text = "\n".join(sep.join(r) for r in rows) + "\n"
    pts = load_text(tmp_path, text, options=FILL)
    np.testing.assert_array_equal(pts.positions[:, 0], [[1, 2], [5, 6], [9, 10], [13, 14]])
    np.testing.assert_array_equal(pts.positions[:, 1], [[3, 4], [np.nan, np.nan], [np.nan, np.nan],
                                                        [15, 16]])
    said = [w for w in pts.meta["warnings"] if "--ragged fill" in w]
    assert said == ["3 missing cell(s) in 2 short row(s) (the first at line 3) read as missing "
                    "samples (--ragged fill)"]


def test_ragged_fill_still_refuses_a_long_row_and_says_nothing_when_whole(tmp_path):
    with pytest.raises(TrackFormatError, match=r":3: row has 5 fields.*long row$"):
        load_text(tmp_path, "a_x,a_y,b_x,b_y\n1,2,3,4\n5,6,7,8,9\n", options=FILL)
    pts = load_text(tmp_path, "a_x,a_y\n1,2\n3,4\n", options=FILL)
    assert not any("ragged" in w for w in pts.meta["warnings"])
    with pytest.raises(TrackFormatError, match=r"short row \(--ragged fill reads"):
        load_text(tmp_path, "a_x,a_y\n1,2\n3\n")  # the default names the option


def test_ragged_fill_on_a_cut_dlc_csv_and_a_quoted_table(tmp_path):
    good = DLC_HEAD + "0,1,2,0.9,3,4,0.9\n1,5,6,0.9,7,8,0.9\n"
    pts = load_text(tmp_path, good[:-7], options=FILL)  # "1,5,6,0.9,7": 2 cells gone
    np.testing.assert_array_equal(pts.positions[1], [[5, 6], [np.nan, np.nan]])
    assert any(w.startswith("2 missing cell(s) in 1 short row(s) (the first at line 5)")
               for w in pts.meta["warnings"])
    pts = load_text(tmp_path, '"a,1_x","a,1_y"\n1,2\n3\n', options=FILL)
    np.testing.assert_array_equal(pts.positions[:, 0], [[1, 2], [np.nan, np.nan]])
    assert any(w.startswith("1 missing cell(s) in 1 short row(s) (the first at line 3)")
               for w in pts.meta["warnings"])


def test_ragged_option_on_the_command_line(tmp_path):
    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app

    p = tmp_path / "t.csv"
    p.write_text("a_x,a_y,b_x,b_y\n" + "".join(f"{i},{i},{i},{i}\n" for i in range(20))
                 + "20,20\n")
    res = CliRunner().invoke(app, ["info", str(p), "--fps", "30", "--ragged", "fill", "--json"])
    assert res.exit_code == 0, res.output
    assert "2 missing cell(s) in 1 short row(s) (the first at line 22)" in res.stdout
    res = CliRunner().invoke(app, ["info", str(p), "--fps", "30"])
    assert res.exit_code != 0 and "t.csv:22: row has 2 fields" in res.output
    res = CliRunner().invoke(app, ["info", str(p), "--ragged", "pad"])
    assert res.exit_code == 2 and "'error', 'fill'" in res.output.replace('"', "'") or \
        "error, fill" in res.output
