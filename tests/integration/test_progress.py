"""Progress on the long steps (issue 21 §3): the pipelines call a hook with each step's name (a
notebook passes none and sees nothing), the CLI turns it into a bar on a terminal only: not
with --quiet, not when stdout or stderr is a pipe."""

from __future__ import annotations

import io
import os
import pty
import select
import subprocess
import sys
from pathlib import Path

import pytest
from testdata import DOG_SAMPLE

from mkmquad_cli.cli import habits
from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.pipelines import analyze, classify, detect, encode
from mkmquad_cli.pipelines.load import open_input

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def dog():
    src = open_input(DOG_SAMPLE)
    return src, find_limb_map(src.points)


def test_detect_classify_and_encode_name_each_step_as_it_starts(dog):
    src, lm = dog
    seen: list[str] = []
    det = detect.run_detect(src, lm, progress=seen.append)
    assert seen == ["detecting supports"]
    detect.run_detect(src, lm, auto=True, progress=seen.append)
    assert seen[1:] == ["detecting supports", "proposing thresholds"]
    assert len(seen) - 1 <= detect.STEPS
    seen.clear()
    encode.encode_source(src, det, progress=seen.append)
    assert seen == ["the skeleton's joints", "encoding"] and len(seen) == encode.STEPS
    seen.clear()
    found = classify.footfalls(DOG_SAMPLE, progress=seen.append)
    assert seen == ["reading", "detecting supports", "classifying gaits"]
    assert len(found.gait.strides) == 10 and len(seen) <= classify.STEPS
    detect.run_detect(src, lm)  # no hook: nothing to pass, nothing printed


def test_analyze_names_every_figure_in_order(dog, tmp_path):
    src, lm = dog
    seen: list[str] = []
    analyze.run_analyze(src, lm, tmp_path, progress=seen.append, formats=("md",))
    figures = [s for s in seen if s.startswith("figure: ")]
    assert figures == ["figure: detector view", "figure: footfall diagram", "figure: gait graph",
                       "figure: support strip", "figure: joint angles", "figure: stick figures"]
    assert seen[0] == "detecting supports" and seen[-1] == "writing the report"
    assert len(seen) <= analyze.STEPS


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_the_step_bar_counts_finished_steps_and_ends_full(monkeypatch):
    monkeypatch.setattr(sys, "stdout", _Tty())
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    with habits.steps(4, "working") as hook:
        hook("one")
        hook("two")
    text = err.getvalue()
    assert "working" in text and "two" in text and "100%" in text
    monkeypatch.setattr(sys, "stdout", io.StringIO())  # piped: the hook works, no bar
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    with habits.steps(4, "working") as hook:
        hook("one")
    assert err.getvalue() == ""


def _on_a_terminal(args: list[str]) -> tuple[int, str, str]:
    """Run the CLI with stdout and stderr on two pseudo-terminals; what each received."""
    m_out, s_out = pty.openpty()
    m_err, s_err = pty.openpty()
    env = dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="100")
    p = subprocess.Popen([sys.executable, "-m", "mkmquad_cli", *args], stdout=s_out,
                         stderr=s_err, stdin=subprocess.DEVNULL, env=env)
    os.close(s_out)
    os.close(s_err)
    got = {m_out: b"", m_err: b""}
    live = set(got)
    while live:
        ready, _, _ = select.select(list(live), [], [], 120)
        if not ready:
            p.kill()
            break
        for fd in ready:
            try:
                data = os.read(fd, 65536)
            except OSError:  # the child closed its side
                data = b""
            if data:
                got[fd] += data
            else:
                live.discard(fd)
    p.wait(60)
    for fd in got:
        os.close(fd)
    return p.returncode, got[m_out].decode(errors="replace"), got[m_err].decode(errors="replace")


@pytest.mark.slow
def test_a_bar_on_a_terminal_none_with_quiet_none_in_a_pipe(tmp_path):
    code, out, err = _on_a_terminal(["detect", str(DOG_SAMPLE)])
    assert code == 0 and "pattern:" in out
    assert "detecting" in err and "detecting supports" in err and "100%" in err
    code, out, err = _on_a_terminal(["detect", str(DOG_SAMPLE), "-q"])
    assert code == 0 and "pattern:" in out and err == ""
    piped = subprocess.run([sys.executable, "-m", "mkmquad_cli", "encode", str(DOG_SAMPLE), "-o",
                            str(tmp_path / "d.s4d")], capture_output=True, text=True,
                           env=dict(os.environ, PYTHONPATH=str(ROOT)), stdin=subprocess.DEVNULL)
    assert piped.returncode == 0 and "spine points" in piped.stdout
    assert piped.stderr == "", piped.stderr  # no bar, no label, in a pipe
