"""The CLI's own value conversion (cli/coerce.py) gives what typer's pydantic conversion gives:
the same value of the same type, or the same error with the same message, for every option of
every command on many values — typos, blanks, bounds, NaN and infinities, non-ASCII digits."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import typer.main
from testdata import DOG_SAMPLE

pytest.importorskip("typer._coercion", reason="a typer without its pydantic conversion layer")
from typer._click import Context  # noqa: E402
from typer.core import build_runtime_param  # noqa: E402

from mkmquad_cli.cli.app import app  # noqa: E402
from mkmquad_cli.cli.coerce import plain_runtime_param  # noqa: E402

NUMBERS = ["1", "1.5", " 2 ", "2.0", "3.000", "1e3", "1E3", "inf", "-inf", "Infinity", "nan",
           "NaN", "1_000", "1__0", "_1", "+3", "-0", "0", "0.001", "0.0009", "0x10", "\uff11",
           "\u0663", "", " ", "1.", ".5", "1e400", "-1e400", "9" * 30, "2.5e0", "1e-400", "abc",
           "1,5", "3 4", "\t3\n", "1.0000000001", "45", "45.0001", "-45", "-46", "10000", "10001",
           "2000.5", "10", "20.5", "60", "1.0.0"]
TEXTS = ["", "abc", " x ", "\u00e9t\u00e9", "-", "LF", "a,b,c", "\x1b[31mred"]
CHOICE_EXTRA = ["", "zz", "x ", " cm", "CM", "Cm", "DETECT", "lf", "Strip"]


def _params():
    group = typer.main.get_command(app)
    out = [("mkmquad", group, p) for p in group.params]
    for name in group.commands:
        command = group.commands[name]
        out += [(name, command, p) for p in command.params]
    return [(n, c, p) for n, c, p in out if getattr(p, "type_descriptor", None) is not None]


PARAMS = _params()


def _kind(param) -> tuple:
    """What the conversion depends on: the annotation and typer's settings of the parameter."""
    info = param.type_descriptor.parameter_info
    return (repr(param.type_descriptor.annotation), param.multiple, param.nargs,
            *(repr(getattr(info, k, None)) for k in (
                "min", "max", "clamp", "case_sensitive", "exists", "file_okay", "dir_okay",
                "readable", "writable", "resolve_path", "allow_dash", "path_type", "parser")))


KINDS = list({_kind(p): (n, c, p) for n, c, p in PARAMS}.values())  # one of each kind


def _outcome(runtime, value, param, ctx):
    try:
        v = runtime.coerce(value, param=param, ctx=ctx)
    except Exception as e:  # noqa: BLE001 - the error itself is compared
        return ("error", type(e).__name__, getattr(e, "message", str(e)))
    if isinstance(v, float) and math.isnan(v):
        return ("ok", "nan", float)
    return ("ok", v, type(v))


def _values(annotation, tmp_path: Path) -> list:
    origin = getattr(annotation, "__origin__", None)
    if annotation in (int, float):
        return NUMBERS
    if annotation is str:
        return TEXTS
    if annotation is bool:
        return [True, False]
    if origin is list:
        return [["a"], ["a", "b c"], ("x", ""), [], "one"]
    if isinstance(annotation, type) and issubclass(annotation, Path):
        (tmp_path / "d").mkdir(exist_ok=True)
        return [str(DOG_SAMPLE), str(tmp_path / "missing.bvh"), str(tmp_path / "d"), "-", "",
                "a b/c.bvh", DOG_SAMPLE]
    choices = list(getattr(annotation, "__args__", ()))
    return choices + [str(c).upper() for c in choices] + CHOICE_EXTRA


def test_every_option_of_every_command_has_the_plain_conversion():
    """No command falls back to typer's pydantic conversion (that import costs ~0.3 s)."""
    assert len(PARAMS) > 250 and len(KINDS) > 25  # 13 commands, their option sets, -q/-v
    left = [(n, p.name) for n, _, p in PARAMS if plain_runtime_param(p.type_descriptor) is None]
    assert left == []


@pytest.mark.parametrize("where,command,param", KINDS,
                         ids=[f"{n}:{p.name}" for n, _, p in KINDS])
def test_the_plain_conversion_is_typers(where, command, param, tmp_path):
    descriptor = param.type_descriptor
    ours, theirs = plain_runtime_param(descriptor), build_runtime_param(descriptor)
    ctx = Context(command)
    values = _values(descriptor.annotation, tmp_path)
    assert values
    for value in values:
        assert _outcome(ours, value, param, ctx) == _outcome(theirs, value, param, ctx), value
