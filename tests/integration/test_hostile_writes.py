"""Issue 18, points 3 (single file) and 10 (temp files): a native crash in a command is one
line naming the file; temp files of killed writes are removed, at exit on SIGTERM and, when the
process was killed outright, by the next write to the same target."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from testdata import REPO

from mkmquad_cli.io.atomic import atomic_write, remove_stale

ENV = dict(os.environ, PYTHONPATH=str(REPO))


def run(code: str, *args, cwd):
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          cwd=cwd, env=ENV, timeout=120)


@pytest.mark.slow
def test_native_crash_in_a_command_is_one_line(tmp_path):
    (tmp_path / "t.csv").write_text("a_x,a_y\n1,2\n")
    res = run("import os, signal, sys\n"
              "import mkmquad_cli.cli.app as app\n"
              "app.open_input = lambda *a, **k: os.kill(os.getpid(), signal.SIGSEGV)\n"
              "sys.argv = ['mkmquad', 'info', 't.csv']\n"
              "app.main()\n", cwd=tmp_path)
    assert res.returncode == 3
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("mkmquad: error: t.csv: the process crashed (SIGSEGV)")
    ok = subprocess.run([sys.executable, "-m", "mkmquad_cli", "info", "t.csv", "--fps", "3"],
                        capture_output=True, text=True, cwd=tmp_path, env=ENV, timeout=120)
    assert ok.returncode == 0 and "frames    1 at 3 fps" in ok.stdout


@pytest.mark.slow
def test_sigterm_during_a_write_leaves_no_temp_file(tmp_path):
    code = ("import sys, time\n"
            "from mkmquad_cli.cli.guard import run_guarded\n"
            "from mkmquad_cli.io.atomic import atomic_write\n"
            "def command():\n"
            "    with atomic_write('out.csv') as f:\n"
            "        f.write('half')\n"
            "        print('writing', flush=True)\n"
            "        time.sleep(60)\n"
            "run_guarded(command)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path, env=ENV,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    assert list(tmp_path.glob(".out.csv.*.part"))
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(60) == 128 + signal.SIGTERM
    assert not list(tmp_path.glob(".out.csv.*.part")) and not (tmp_path / "out.csv").exists()


def test_stale_temp_files_of_dead_writers_are_removed_by_the_next_write(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    stale = tmp_path / f".out.csv.{dead}.abc123.part"
    live = tmp_path / f".out.csv.{os.getppid()}.def456.part"  # a live process's write
    old = tmp_path / ".out.csv.zzz999.part"  # the naming before pids, an hour old
    other = tmp_path / f".other.csv.{dead}.abc123.part"  # another target's
    for p in (stale, live, old, other):
        p.write_text("x")
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    with atomic_write(tmp_path / "out.csv") as f:
        f.write("whole\n")
    assert (tmp_path / "out.csv").read_text() == "whole\n"
    assert not stale.exists() and not old.exists()
    assert live.exists() and other.exists()
    assert remove_stale(tmp_path / "out.csv") == []


def cli(*args):
    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app

    return CliRunner().invoke(app, [str(a) for a in args])


def test_an_output_that_is_an_input_or_of_the_wrong_kind_is_refused(tmp_path):
    from testdata import DOG_SAMPLE

    dog = tmp_path / "dog.bvh"
    dog.write_bytes(DOG_SAMPLE.read_bytes())
    before = dog.read_bytes()
    pts = tmp_path / "pts.csv"
    pts.write_text("a_x,a_y\n1,2\n3,4\n")
    for args, message in [
        (("points", pts, "-o", pts, "--fps", 30), "-o is also an input of this command"),
        (("encode", dog, "-o", dog), "-o must end in .s4d (what encode writes there)"),
        (("points", dog, "-o", tmp_path / "p.bvh"), "output must end in .csv, .parquet, .npy"),
        (("synth", "-o", tmp_path / "s.csv"), "-o must end in .bvh"),
        (("batch", tmp_path, "-o", tmp_path / "r.csv"), "inside the folder it reads"),
    ]:
        res = cli(*args)
        assert res.exit_code == 1 and message in res.output, (args, res.output)
    assert dog.read_bytes() == before and pts.read_text() == "a_x,a_y\n1,2\n3,4\n"
    s4d = tmp_path / "m.s4d"
    assert cli("encode", dog, "-o", s4d).exit_code == 0
    res = cli("reconstruct", s4d, "--skeleton", dog, "-o", dog)
    assert res.exit_code == 1 and "is also an input" in res.output
    assert dog.read_bytes() == before


def test_replacing_a_file_the_command_did_not_write_needs_force(tmp_path):
    out = tmp_path / "walk.bvh"
    out.write_text("my own notes\n")
    res = cli("synth", "-o", out)
    assert res.exit_code == 1 and "exists and was not written by mkmquad synth: pass --force" \
        in res.output
    assert out.read_text() == "my own notes\n"
    assert cli("synth", "-o", out, "--force").exit_code == 0
    assert out.read_text().startswith("HIERARCHY")
    assert cli("synth", "-o", out, "--strides", "3").exit_code == 0  # its own file: replaced
    res = cli("encode", out, "-o", tmp_path / "walk.s4d")
    assert res.exit_code == 0
    (tmp_path / "walk.s4d").rename(tmp_path / "moved.bvh")  # another command's file
    res = cli("synth", "-o", tmp_path / "moved.bvh")
    assert res.exit_code == 1 and "--force" in res.output
