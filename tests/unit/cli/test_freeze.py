"""Issue 28: a command's process puts what it imported out of the garbage collector's sight
(`gc.freeze`: the parent before forking, analyze after its imports), and a command called in
a longer-lived process (this test's, a notebook's) freezes nothing: a frozen cycle would never
be freed there."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mkmquad_cli.cli.common import freeze_imports

ROOT = Path(__file__).resolve().parents[3]

PROBE = """
import gc, os, sys
from mkmquad_cli.cli.common import freeze_imports
from mkmquad_cli.cli.guard import run_guarded

def command():
    before = gc.get_freeze_count()
    freeze_imports()
    sys.stdout.write(f"{before} {gc.get_freeze_count()}\\n")

run_guarded(command)
"""


def test_no_freeze_outside_a_command_process():
    before = gc.get_freeze_count()
    freeze_imports()
    assert gc.get_freeze_count() == before


@pytest.mark.parametrize("fork", [True, False], ids=["forked child", "MKMQUAD_NO_FORK"])
def test_a_command_process_freezes_its_imports(fork):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("MKMQUAD_NO_FORK", None)
    if not fork:
        env["MKMQUAD_NO_FORK"] = "1"
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                         env=env, check=True).stdout.split()
    before, after = int(out[0]), int(out[1])
    # forked: the parent froze its imports before the fork; either way the command's own
    # freeze leaves every object alive then frozen (the typer and mkmquad modules: thousands)
    assert after > 1000 and after >= before
    assert (before > 1000) == fork


LEAVE = """
import atexit, sys
from mkmquad_cli.cli.guard import run_guarded

atexit.register(lambda: sys.stderr.write("torn down\\n"))

def command():
    sys.stdout.write("the child's output")
    sys.stderr.write("the child's warning\\n")
    raise SystemExit(7)

run_guarded(command)
"""


def test_the_waiting_parent_ends_at_once_with_the_childs_status():
    """The parent is not torn down (its atexit handlers and module teardown skipped: CPU no
    one sees), the child's output and exit status come through whole."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("MKMQUAD_NO_FORK", None)
    r = subprocess.run([sys.executable, "-c", LEAVE], capture_output=True, text=True, env=env)
    assert r.returncode == 7
    assert r.stdout == "the child's output"
    assert r.stderr == "the child's warning\n"
