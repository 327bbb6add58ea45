"""The scenario reader: a valid scene reads; every damaged or hostile one ends in a one-line
`ScenarioError` naming the file (and the line or field), within a bounded time and memory."""

from __future__ import annotations

import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from testdata import DATA, bounded
from tiers import cases, spread

from mkmquad_cli.engine import scenario as sc
from mkmquad_cli.engine.scenario import ScenarioError, read_scenario

FOLDER = DATA / "scenario"
HERD = (FOLDER / "herd.toml").read_text()


def read_or_clean_error(tmp_path, data: bytes | str, name="s.toml"):
    """Write the scene beside the real fixtures' folder layout and read it."""
    p = tmp_path / name
    (tmp_path / "horse.toml").write_bytes((FOLDER / "horse.toml").read_bytes())
    (tmp_path / "walk.s4d").write_bytes((DATA / "s4d" / "v1.0_synth_walk.s4d").read_bytes())
    raw = data.encode() if isinstance(data, str) else data
    p.write_bytes(raw.replace(b"../s4d/v1.0_synth_walk.s4d", b"walk.s4d"))
    try:
        return bounded(lambda: read_scenario(p), seconds=5.0)
    except ScenarioError as e:
        assert e.file == str(p) and "\n" not in e.message
        return None


def test_the_fixture_reads(tmp_path):
    s = read_scenario(FOLDER / "herd.toml")
    assert s.duration_s == 6.0 and s.fps == 60 and s.n_frames == 361
    assert [c.name for c in s.characters] == ["mare", "colt"]
    assert s.terrain.kind == "slope" and s.terrain.slope_deg == 4.0
    assert [c.action for c in s.commands] == ["start", "start", "speed"]
    assert s.motions["walk"].is_file()


@pytest.mark.parametrize("edit,message", [
    (("duration_s = 6.0", "duration_s = -1"), "scene.duration_s must be in (0, 86400]"),
    (("fps = 60", "fps = 1e9"), "scene.fps must be in (0, 1000]"),
    (("duration_s = 6.0", "duration_s = 90000.0"), "scene.duration_s must be in (0, 86400]"),
    (('action = "speed"', 'action = "fly"'), "command[2].action must be one of"),
    (('character = "colt"\naction = "speed"', 'character = "foal"\naction = "speed"'),
     "command[2].character names 'foal'"),
    (('motion = "walk"\npriority', 'motion = "gallop"\npriority'), "command[0].motion names"),
    (('morphology = "horse.toml"\nposition = [0.0, 0.0, 0.0]',
      'morphology = "horse.toml"\nposition = [0.0, 0.0]'), "character[0].position"),
    (('name = "colt"', 'name = "mare"'), "names 'mare' twice"),
    (('walk = "walk.s4d"', 'walk = "missing.s4d"'), "motions.walk names 'missing.s4d'"),
    (("slope_deg = 4.0", "slope_deg = 4.0\nbumps = 3"), "terrain.bumps is not a known field"),
    (('kind = "slope"', 'kind = "heightmap"'), "terrain.heightmap is missing"),
    (("at_s = 3.0", "at_s = 30.0"), "command[2].at_s must be in"),
    # a field of another action is refused, not dropped (a speed on a turn was ignored)
    (('action = "speed"', 'action = "turn"\nheading_deg = 90'),
     "command[2].speed has no meaning for turn (it is a field of start and speed)"),
    (('motion = "walk"\npriority', 'heading_deg = 30\nmotion = "walk"\npriority'),
     "command[0].heading_deg has no meaning for start (it is a field of turn)"),
    # two whole turns a second at most (a horse told 5,000 deg/s spun round in 0.07 s)
    (('action = "speed"\nspeed = 1.2', 'action = "turn"\nheading_deg = 90\n'
      'turn_rate_deg_s = 5000'), "command[2].turn_rate_deg_s must be in (0, 720]"),
])
def test_each_mistake_is_named(tmp_path, edit, message):
    text = HERD.replace("../s4d/v1.0_synth_walk.s4d", "walk.s4d")
    assert edit[0] in text, edit
    p = tmp_path / "s.toml"
    (tmp_path / "horse.toml").write_bytes((FOLDER / "horse.toml").read_bytes())
    (tmp_path / "walk.s4d").write_bytes((DATA / "s4d" / "v1.0_synth_walk.s4d").read_bytes())
    p.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(ScenarioError, match=re.escape(message)):
        read_scenario(p)


def test_toml_errors_carry_the_line(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[scene]\nduration_s = 6.0\nfps = = 60\n")
    with pytest.raises(ScenarioError) as e:
        read_scenario(p)
    assert e.value.line == 3 and str(p) in str(e.value)


def test_a_missing_file_whose_name_holds_a_newline_is_named_on_one_line(tmp_path):
    """A motion path with an escaped newline (a corrupted byte made one, found by
    test_corrupted_bytes): the error names the path it looked for escaped, on one line."""
    p = tmp_path / "s.toml"
    p.write_text(HERD.replace("../s4d/v1.0_synth_walk.s4d", "../s4d/v1.0_s\\nth_walk.s4d"))
    (tmp_path / "horse.toml").write_bytes((FOLDER / "horse.toml").read_bytes())
    with pytest.raises(ScenarioError) as e:
        read_scenario(p)
    assert "which is not a file (looked for '" in e.value.message and "\n" not in e.value.message


def test_truncations_at_every_byte(tmp_path):
    raw = HERD.encode()
    results = [read_or_clean_error(tmp_path, raw[:n]) for n in spread(range(len(raw)), fast=150)]
    assert results[-1] is None or results[-1].characters  # cut inside the last field


@settings(max_examples=cases(1500), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_corrupted_bytes(tmp_path, data):
    raw = bytearray(HERD.encode())
    for _ in range(data.draw(st.integers(1, 6))):
        raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    read_or_clean_error(tmp_path, bytes(raw))


VALUES = st.one_of(st.integers(-2**70, 2**70), st.floats(allow_nan=True, allow_infinity=True),
                   st.booleans(), st.text(max_size=8).map(lambda t: '"' + t.replace('"', "")
                                                          .replace("\\", "") + '"'),
                   st.just("[]"), st.just("[1, [2, [3]]]"), st.just("{a = 1}"),
                   st.just("1979-05-27T07:32:00Z"))


@settings(max_examples=cases(1500), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_every_field_given_junk(tmp_path, data):
    lines = HERD.splitlines()
    fields = [i for i, line in enumerate(lines) if " = " in line]
    i = data.draw(st.sampled_from(fields))
    key = lines[i].split(" = ")[0]
    value = data.draw(VALUES)
    value = str(value).lower() if isinstance(value, bool) else str(value)
    lines[i] = f"{key} = {value}"
    read_or_clean_error(tmp_path, "\n".join(lines))


def test_binary_junk_wrong_encodings_and_deep_nesting(tmp_path):
    for junk in (b"\x00\xff" * 500, HERD.encode("utf-16"), HERD.encode("latin-1") + b"\xe9\xff",
                 b"a = " + b"[" * 100_000 + b"]" * 100_000,
                 b"x = " + b"{a = " * 50_000 + b"1" + b"}" * 50_000):
        assert read_or_clean_error(tmp_path, junk) is None


def test_hostile_counts_are_refused_within_bounds(tmp_path, monkeypatch):
    head = HERD.split("[[command]]")[0]
    monkeypatch.setattr(sc, "MAX_COMMANDS", 50)
    many = head + "".join('[[command]]\nat_s = 0.0\ncharacter = "mare"\naction = "stop"\n'
                          for _ in range(51))
    assert read_or_clean_error(tmp_path, many) is None
    huge = head.replace("fps = 60", "fps = 1000").replace("duration_s = 6.0",
                                                          "duration_s = 86000.0")
    p = tmp_path / "h.toml"
    p.write_text(huge.replace("../s4d/v1.0_synth_walk.s4d", str(DATA / "s4d" /
                                                              "v1.0_synth_walk.s4d")))
    (tmp_path / "horse.toml").write_bytes((FOLDER / "horse.toml").read_bytes())
    with pytest.raises(ScenarioError, match="frames"):
        bounded(lambda: read_scenario(p), megabytes=20)
    monkeypatch.setattr(sc, "MAX_TEXT_BYTES", 100)
    with pytest.raises(ScenarioError, match="at most 100 bytes"):
        read_scenario(FOLDER / "herd.toml")
