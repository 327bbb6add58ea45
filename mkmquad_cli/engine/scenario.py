"""Scenario files for `mkmquad animate` (TOML; the format is in docs/engine.md).

The reader validates everything before anything is loaded: types, ranges, names that refer to
each other (a command's character and motion), and the files it points to (relative to the
scenario's folder). Any problem is a `ScenarioError` naming the file, the line where TOML
gives one, and the field (``character[2].position``).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..core.errors import MkmquadError

#: Limits that keep a hostile scenario from asking for unbounded time or memory.
MAX_DURATION_S = 24 * 3600.0
MAX_FPS = 1000.0
MAX_FRAMES = 10_000_000
MAX_CHARACTERS = 100_000
MAX_COMMANDS = 1_000_000
MAX_TEXT_BYTES = 16 * 1024 * 1024
#: characters × frames: what a run records (about 600 bytes per character-frame) and steps.
MAX_CHARACTER_FRAMES = 2_000_000
#: positions are within this distance of the origin (units of the scene).
MAX_COORDINATE = 1e6
ACTIONS = ("start", "stop", "priority", "gait", "speed", "turn")
#: Body classes of the locomotion model (`gait.locomotion`; data/locomotion.toml).
BODY_CLASSES = ("mammal", "ungulate", "graviportal")
TERRAINS = ("flat", "slope", "heightmap")
PATTERNS = ("plantigrade", "digitigrade", "unguligrade")


class ScenarioError(MkmquadError):
    """A scenario file is malformed or refers to something that is not there."""


@dataclass(frozen=True)
class Terrain:
    kind: str = "flat"
    height: float = 0.0  # flat: the ground's height
    slope_deg: float = 0.0  # slope: rise along direction_deg (degrees about the up axis)
    direction_deg: float = 0.0
    heightmap: Path | None = None  # heightmap: an image (.png/.jpg …) or a .npy array
    cell: float = 1.0  # heightmap: ground distance between two samples
    scale: float = 1.0  # heightmap: height of a sample of value 1 (images: of full white)


@dataclass(frozen=True)
class Character:
    name: str
    skeleton: Path | None
    morphology: Path | None
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heading_deg: float = 0.0
    pattern: str | None = None
    body_class: str | None = None  # the locomotion model's class (default: from its body)


@dataclass(frozen=True)
class Command:
    at_s: float
    character: str
    action: str
    motion: str | None = None
    priority: tuple[float, ...] = (1.0,) * 5  # per part: root, LF, RF, LH, RH
    speed: float | None = None  # speed: target speed in the character's units per second
    accel: float | None = None  # speed, start: the acceleration bound, units per second²
    heading_deg: float | None = None  # turn: the heading to turn to (degrees about up)
    turn_rate_deg_s: float | None = None  # turn: how fast (degrees per second)


@dataclass(frozen=True)
class Scenario:
    source: Path
    duration_s: float
    fps: float
    terrain: Terrain
    motions: dict[str, Path]
    characters: tuple[Character, ...]
    commands: tuple[Command, ...] = field(default_factory=tuple)

    @property
    def n_frames(self) -> int:
        return int(round(self.duration_s * self.fps)) + 1


def read_scenario(path: str | Path, check_files: bool = True) -> Scenario:
    """Read and validate a scenario; with ``check_files`` the files it names must exist."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as e:
        raise ScenarioError(f"cannot open: {e.strerror}", path) from None
    if size > MAX_TEXT_BYTES:
        raise ScenarioError(f"{size} bytes: a scenario is at most {MAX_TEXT_BYTES} bytes", path)
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ScenarioError(f"not UTF-8 text (byte {e.start})", path, _line_of(raw, e.start)) \
            from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise ScenarioError(f"not valid TOML: {_tidy(str(e))}", path,
                            int(m.group(1)) if m else None) from None
    except RecursionError:
        raise ScenarioError("not valid TOML: nested too deeply", path) from None
    return _build(doc, path, check_files)


def _line_of(raw: bytes, offset: int) -> int:
    return raw.count(b"\n", 0, offset) + 1


def _tidy(message: str) -> str:
    return re.sub(r"\s*\(at line \d+, column \d+\)", "", message)


class _Fields:
    """Typed access to a TOML table, every failure naming the field."""

    def __init__(self, table, where: str, path: Path):
        if not isinstance(table, dict):
            raise ScenarioError(f"{where} must be a table", path)
        self.t, self.where, self.path = table, where, path

    def fail(self, key: str, what: str):
        name = ".".join(p for p in (self.where, key) if p)
        raise ScenarioError(f"{name} {what}", self.path)

    def number(self, key: str, default=None, lo=-math.inf, hi=math.inf, positive=False,
               required=False) -> float:
        v = self.t.get(key, default)
        if v is None:
            if required:
                self.fail(key, "is missing")
            return default
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(key, f"must be a finite number, not {v!r:.40}")
        if (positive and v <= 0) or not (lo <= v <= hi):
            if positive:
                bounds = "positive" if hi == math.inf else f"in (0, {hi:g}]"
            else:
                bounds = f"in [{lo:g}, {hi:g}]"
            self.fail(key, f"must be {bounds}, not {v!r:.40}")
        return float(v)

    def text(self, key: str, default=None, choices=None, required=False) -> str | None:
        v = self.t.get(key, default)
        if v is None:
            if required:
                self.fail(key, "is missing")
            return default
        if not isinstance(v, str) or not v.strip():
            self.fail(key, f"must be a non-empty string, not {v!r:.40}")
        if choices is not None and v not in choices:
            self.fail(key, f"must be one of {', '.join(choices)}, not {v!r:.40}")
        return v

    def file(self, key: str, check: bool, required=False) -> Path | None:
        v = self.text(key, required=required)
        if v is None:
            return None
        p = Path(v)
        p = p if p.is_absolute() else self.path.parent / p
        if check and not p.is_file():
            self.fail(key, f"names {v!r}, which is not a file (looked for {str(p)!r})")
        return p

    def unknown(self, allowed: set[str]) -> None:
        extra = sorted(set(self.t) - allowed)
        if extra:
            self.fail(extra[0], f"is not a known field (known: {', '.join(sorted(allowed))})")


def _tables(top: _Fields, doc: dict, key: str, limit: int, at_least_one: bool = False) -> list:
    """The ``[[key]]`` list of tables, bounded in length."""
    raw = doc.get(key, [])
    if not isinstance(raw, list) or (at_least_one and not raw):
        top.fail(key, f"must be a list of tables ([[{key}]])"
                 + (", at least one" if at_least_one else ""))
    if len(raw) > limit:
        top.fail(key, f"lists {len(raw)} {key}s; at most {limit}")
    return raw


def _build(doc: dict, path: Path, check: bool) -> Scenario:
    top = _Fields(doc, "", path)
    top.unknown({"scene", "terrain", "motions", "character", "command"})
    scene = _Fields(doc.get("scene", {}), "scene", path)
    scene.unknown({"duration_s", "fps"})
    duration = scene.number("duration_s", required=True, positive=True, hi=MAX_DURATION_S)
    fps = scene.number("fps", 60.0, positive=True, hi=MAX_FPS)
    if duration * fps > MAX_FRAMES:
        scene.fail("duration_s", f"× fps asks for {duration * fps:.3g} frames; at most "
                                 f"{MAX_FRAMES}")
    terrain = _terrain(_Fields(doc.get("terrain", {}), "terrain", path), check)
    # [motions] may be empty: the characters are then driven by speed and play the
    # locomotion model's own cycles (`start` without a motion)
    motions_t = _Fields(doc.get("motions", {}), "motions", path)
    motions = {name: motions_t.file(name, check, required=True) for name in motions_t.t}
    for name in motions:
        if name.startswith("model:"):
            motions_t.fail(name, "is a reserved name (the model's own cycles are model:...)")
    chars_raw = _tables(top, doc, "character", MAX_CHARACTERS, at_least_one=True)
    characters = []
    for i, c in enumerate(chars_raw):
        f = _Fields(c, f"character[{i}]", path)
        f.unknown({"name", "skeleton", "morphology", "position", "heading_deg", "pattern",
                   "class"})
        name = f.text("name", required=True)
        skeleton, morphology = f.file("skeleton", check), f.file("morphology", check)
        if (skeleton is None) == (morphology is None):
            f.fail("skeleton", "or morphology: give exactly one")
        pos = f.t.get("position", [0.0, 0.0, 0.0])
        if not (isinstance(pos, list) and len(pos) == 3 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                and abs(v) <= MAX_COORDINATE for v in pos)):
            f.fail("position", f"must be 3 numbers within ±{MAX_COORDINATE:g}, not {pos!r:.40}")
        characters.append(Character(name, skeleton, morphology, tuple(float(v) for v in pos),
                                    f.number("heading_deg", 0.0, lo=-360.0, hi=360.0),
                                    f.text("pattern", choices=PATTERNS),
                                    f.text("class", choices=BODY_CLASSES)))
    names = [c.name for c in characters]
    work = len(characters) * (int(round(duration * fps)) + 1)
    if work > MAX_CHARACTER_FRAMES:
        top.fail("character", f"× frames asks for {len(characters)} × "
                              f"{int(round(duration * fps)) + 1} = {work} character-frames; at "
                              f"most {MAX_CHARACTER_FRAMES} (shorten the scene or the crowd)")
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        top.fail("character", f"names {dup!r} twice")
    commands_raw = _tables(top, doc, "command", MAX_COMMANDS)
    commands = []
    for i, c in enumerate(commands_raw):
        f = _Fields(c, f"command[{i}]", path)
        f.unknown({"at_s", "character", "action", "motion", "priority", "speed", "accel",
                   "heading_deg", "turn_rate_deg_s"})
        who = f.text("character", required=True)
        if who not in names:
            f.fail("character", f"names {who!r}, which is not a character of the scene")
        action = f.text("action", required=True, choices=ACTIONS)
        motion = f.text("motion", required=action == "gait")
        if motion is not None and motion not in motions:
            f.fail("motion", f"names {motion!r}, which is not in [motions]")
        if action == "priority" and "priority" not in f.t:
            f.fail("priority", "is missing")
        if action in ("speed", "turn") and motion is not None:
            f.fail("motion", f"has no meaning for {action} (the model picks the gait)")
        for key, actions in _ONLY.items():  # a field of another action is not dropped silently
            if key in f.t and action not in actions:
                f.fail(key, f"has no meaning for {action} (it is a field of "
                            f"{' and '.join(actions)})")
        commands.append(Command(
            f.number("at_s", required=True, lo=0.0, hi=duration), who, action, motion,
            _priorities(f), f.number("speed", required=action == "speed", lo=0.0, hi=1e6),
            f.number("accel", positive=True, hi=1e6),
            f.number("heading_deg", required=action == "turn", lo=-1e6, hi=1e6),
            f.number("turn_rate_deg_s", positive=True, hi=MAX_TURN_RATE_DEG_S)))
    commands.sort(key=lambda c: c.at_s)  # stable: equal times keep the file's order
    return Scenario(path, duration, fps, terrain, motions, tuple(characters), tuple(commands))


PARTS = ("root", "LF", "RF", "LH", "RH")
#: The fields that belong to some actions only (a `speed` on a `turn` was dropped without a
#: word).
_ONLY = {"speed": ("start", "speed"), "accel": ("start", "speed"), "heading_deg": ("turn",),
         "turn_rate_deg_s": ("turn",)}
#: The fastest turn a scene may ask (degrees per second: two whole turns a second; a horse told
#: 5,000 spun round in 0.07 s, its joints popping at 130 leg lengths per second).
MAX_TURN_RATE_DEG_S = 720.0


def _priorities(f: _Fields) -> tuple[float, ...]:
    """``priority = 2`` (every part) or ``priority = {root = 1, LF = 3}`` (parts not named: 1)."""
    v = f.t.get("priority", 1.0)
    if isinstance(v, dict):
        g = _Fields(v, f"{f.where}.priority", f.path)
        g.unknown(set(PARTS))
        return tuple(g.number(p, 1.0, lo=-1e6, hi=1e6) for p in PARTS)
    return (f.number("priority", 1.0, lo=-1e6, hi=1e6),) * len(PARTS)


def _terrain(f: _Fields, check: bool) -> Terrain:
    f.unknown({"kind", "height", "slope_deg", "direction_deg", "heightmap", "cell", "scale"})
    kind = f.text("kind", "flat", choices=TERRAINS)
    heightmap = f.file("heightmap", check, required=kind == "heightmap")
    scale = f.number("scale", 1.0, lo=-1e6, hi=1e6)
    if check and kind == "heightmap":  # its header, dtype and values, before any run
        from .terrain import load_heightmap

        load_heightmap(heightmap, scale)
    return Terrain(kind, f.number("height", 0.0, lo=-MAX_COORDINATE, hi=MAX_COORDINATE),
                   f.number("slope_deg", 0.0, lo=-60.0, hi=60.0),
                   f.number("direction_deg", 0.0, lo=-360.0, hi=360.0), heightmap,
                   f.number("cell", 1.0, positive=True, hi=1e6),
                   f.number("scale", 1.0, lo=-1e6, hi=1e6))
