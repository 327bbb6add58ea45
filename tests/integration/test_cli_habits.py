"""The command line keeps the habits of its ecosystem (issue 21, section 3): `-` for standard
input and output, a closed pipe ends quietly, exit codes by kind, no temporary file name and no
numpy warning in front of the user, -V, typer's completion, --quiet/--verbose on every command,
progress bars only on a terminal."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import typer.main
from testdata import DATA, DOG_SAMPLE, REPO
from typer.testing import CliRunner

from mkmquad_cli import __version__
from mkmquad_cli.cli import habits
from mkmquad_cli.cli.app import app

runner = CliRunner()
HORSE_OPTS = ["--columns", "Head,Withers,Sacrum,FL,FR,HL,HR", "--fps", "60", "--units", "m",
              "--up", "z"]


def _mkmquad(*args, env=None, **kw):
    full = {k: v for k, v in os.environ.items() if k != "MKMQUAD_DEBUG"}
    full.update(PYTHONPATH=str(REPO), **(env or {}))
    return subprocess.Popen([sys.executable, "-W", "default", "-m", "mkmquad_cli", *args],
                            env=full, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


def test_dash_v_beside_version_and_typer_completion():
    assert runner.invoke(app, ["-V"]).output.strip() == f"mkmquad {__version__}"
    assert runner.invoke(app, ["--version"]).output.strip() == f"mkmquad {__version__}"
    helptext = runner.invoke(app, ["--help"]).output
    assert "--install-completion" in helptext and "--show-completion" in helptext
    # typer finds the shell from the process tree (shellingham), so ask from a bash, as a user
    # does: under a runner with no shell above it the answer depends on who started the tests
    if shutil.which("mkmquad") is None:
        pytest.skip("the mkmquad command is not installed")
    # (a second command keeps bash from exec'ing mkmquad in its place)
    res = subprocess.run(["bash", "-c", "mkmquad --show-completion; exit $?"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "_MKMQUAD_COMPLETE=complete_bash" in res.stdout, res.stderr


def test_every_command_has_quiet_verbose_and_an_example():
    names = list(typer.main.get_command(app).commands)  # the lazily built ones too
    assert len(names) >= 13  # info points analyze batch detect classify plot synth track encode …
    for name in names:
        out = runner.invoke(app, [name, "--help"]).output
        assert "-q, --quiet" in out and "-v, --verbose" in out, name
        assert "Example" in out, name


@pytest.mark.slow  # three whole commands in fresh processes
def test_quiet_silences_the_wrote_line_and_verbose_says_the_steps(tmp_path):
    fig = tmp_path / "f.png"
    res = runner.invoke(app, ["plot", str(DOG_SAMPLE), "--kind", "strip", "-o", str(fig)])
    assert res.exit_code == 0 and f"wrote {fig}" in res.stderr
    res = runner.invoke(app, ["plot", str(DOG_SAMPLE), "--kind", "strip", "-o", str(fig), "-q"])
    assert res.exit_code == 0 and res.stderr == ""
    res = runner.invoke(app, ["plot", str(DOG_SAMPLE), "--kind", "strip", "-o", str(fig), "-v"])
    assert "mkmquad: drawing the strip figure" in res.stderr
    res = runner.invoke(app, ["plot", str(DOG_SAMPLE), "-o", str(fig), "-q", "-v"])
    assert res.exit_code == 2 and "do not go together" in res.stderr


def test_progress_bars_only_when_both_streams_are_terminals(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stdout", io.StringIO())  # a pipe or a file: no bar
    monkeypatch.setattr(sys, "stderr", Tty())
    with habits.progress(3, "x") as bar:
        assert isinstance(bar, habits._NoBar)
    monkeypatch.setattr(sys, "stdout", Tty())
    with habits.progress(3, "x") as bar:
        assert not isinstance(bar, habits._NoBar)
        bar.update(1)
    habits.LEVEL["value"] = -1  # --quiet
    try:
        with habits.progress(3, "x") as bar:
            assert isinstance(bar, habits._NoBar)
    finally:
        habits.LEVEL["value"] = 0


def test_points_and_classify_write_to_standard_output_with_a_dash():
    res = runner.invoke(app, ["points", str(DOG_SAMPLE), "-o", "-"])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(io.StringIO(res.stdout))
    assert len(df) == 548 and list(df.columns[:3]) == ["frame", "time", "Hips_x"]
    res = runner.invoke(app, ["classify", str(DOG_SAMPLE), "-o", "-"])
    assert res.exit_code == 0, res.output
    strides = pd.read_csv(io.StringIO(res.stdout))
    assert len(strides) == 10 and "period_s" in strides.columns  # only the table on stdout


def test_reading_standard_input_with_its_format():
    data = DOG_SAMPLE.read_bytes()
    res = runner.invoke(app, ["info", "-", "--format", "bvh", "--json"], input=data)
    assert res.exit_code == 0, res.output
    import json

    assert json.loads(res.stdout)["frames"] == 548
    res = runner.invoke(app, ["info", "-"], input=data)
    assert res.exit_code == 2 and "needs the input format" in res.stderr
    res = runner.invoke(app, ["info", "-", "--format", "bvh"], input=b"garbage\n")
    assert res.exit_code == 1
    assert res.stderr.startswith("mkmquad: error: <stdin>:1:") and "tmp" not in res.stderr


def test_exit_codes_by_kind_and_no_temporary_names(tmp_path):
    assert runner.invoke(app, ["info", str(DOG_SAMPLE), "--no-such-option"]).exit_code == 2
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT x\n")
    res = runner.invoke(app, ["info", str(bad)])
    assert res.exit_code == 1 and res.stderr.startswith(f"mkmquad: error: {bad}")
    target = tmp_path / "no" / "such" / "x.csv"
    res = runner.invoke(app, ["points", str(DOG_SAMPLE), "-o", str(target)])
    assert res.exit_code == 1
    assert res.stderr.strip() == f"mkmquad: error: cannot write {target}: no such folder"


@pytest.mark.slow
def test_a_closed_pipe_ends_quietly_with_the_shell_status():
    proc = _mkmquad("points", str(DOG_SAMPLE), "-o", "-")
    head = proc.stdout.read(100)  # the reader takes a line or so, then goes away (| head)
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert head.startswith(b"frame,time,")
    assert proc.returncode == 141 and err == b"", err.decode()


@pytest.mark.slow
def test_no_numpy_runtime_warning_reaches_the_terminal(tmp_path):
    table = np.loadtxt(DATA / "Horse1_M1_walk1_kinematics.txt", delimiter=",")
    table[:, 0:3] = np.nan  # the head marker never tracked: all-NaN slices in numpy
    path = tmp_path / "horse_no_head.txt"
    np.savetxt(path, table, fmt="%.6f", delimiter=",")
    _, err = _mkmquad("info", str(path), *HORSE_OPTS).communicate(timeout=120)
    assert b"Warning" not in err, err.decode()
    # The case is real: with MKMQUAD_DEBUG=1 the same command shows numpy's warning.
    _, err = _mkmquad("info", str(path), *HORSE_OPTS,
                      env={"MKMQUAD_DEBUG": "1"}).communicate(timeout=120)
    assert b"RuntimeWarning" in err
