"""Option values converted without pydantic, as typer would convert them.

typer 0.29 converts every value that is not a flag through a pydantic ``TypeAdapter`` built on
first use: importing pydantic and building an adapter per option cost about a third of a
second of CPU at every command (measured with ``python -X importtime`` and cProfile; the
baseline, ``import numpy, pandas``, is about a second). The kinds of value our commands take —
text, whole and real numbers with their bounds, paths, a choice among names, a list of text —
are converted here with pydantic's rules (surrounding blanks dropped, ASCII digits only, ``_``
between digits, ``2.0`` a whole number; the upper bound checked before the lower, so NaN fails
the first bound it meets) and its messages word for word, so that nothing a user sees changes:
``tests/unit/cli/test_coerce.py`` runs every option of every command through both on many
values and compares. Any other kind (a custom parser, a tuple, a date, a flag given a text)
keeps typer's own conversion, built by typer on first use as before.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from typer.core import TyperCommand

try:  # typer's private runtime-conversion layer (0.2x); absent elsewhere: typer's own stays
    from typer._click.exceptions import BadParameter
    from typer._click.utils import _escape_control_characters
    from typer._coercion import RuntimeParam
    from typer._param_types import coerce_cli_choice, coerce_cli_path, lenient_issubclass
    from typer._typing import get_args, get_origin, is_literal_type, literal_values
except ImportError:  # pragma: no cover - another typer layout
    RuntimeParam = None

_INT_MESSAGE = "Input should be a valid integer, unable to parse string as an integer"
_FLOAT_MESSAGE = "Input should be a valid number, unable to parse string as a number"
_WHOLE_DECIMAL = re.compile(r"[+-]?[0-9]+(?:_[0-9]+)*\.0+")


class _Invalid(Exception):
    """A value refused, with the message typer would give."""


def _bound(b: float) -> str:
    return str(int(b)) if float(b).is_integer() else repr(float(b))


def _number(kind: type, low, high):
    def convert(value: Any) -> Any:
        if isinstance(value, str):
            text = value.strip()
            try:
                if not text.isascii():
                    raise ValueError
                if kind is int:
                    x = int(text) if not _WHOLE_DECIMAL.fullmatch(text) else int(text.split(".")[0])
                else:
                    x = float(text)
            except ValueError:
                raise _Invalid(_INT_MESSAGE if kind is int else _FLOAT_MESSAGE) from None
        elif kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            x = float(value)
        elif kind is int and isinstance(value, int) and not isinstance(value, bool):
            x = value
        else:
            raise NotImplementedError  # not a command-line value: typer's own conversion
        if high is not None and not x <= high:
            raise _Invalid(f"Input should be less than or equal to {_bound(high)}")
        if low is not None and not x >= low:
            raise _Invalid(f"Input should be greater than or equal to {_bound(low)}")
        return x

    return convert


def _text(value: Any) -> str:
    if isinstance(value, bytes):
        raise NotImplementedError
    if value is None:
        raise _Invalid("Value error, None is not a valid string")
    return str(value)


def _converter(annotation: Any, info) -> Any:
    """The conversion of one value of ``annotation``, or None where typer's own is kept."""
    if annotation is str:
        return lambda value, param, ctx: _text(value)
    if annotation is bool:
        def flag(value, param, ctx):
            if not isinstance(value, bool):
                raise NotImplementedError  # a text for a flag (an environment variable)
            return value

        return flag
    if annotation in (int, float) and not info.clamp:
        number = _number(annotation, info.min, info.max)
        return lambda value, param, ctx: number(value)
    if is_literal_type(annotation):
        choices = literal_values(annotation)

        def choice(value, param, ctx):
            try:
                return coerce_cli_choice(value, choices=choices, case_sensitive=info.case_sensitive,
                                         ctx=ctx)
            except ValueError as e:
                raise _Invalid(f"Value error, {e}") from None

        return choice
    if lenient_issubclass(annotation, Path) and info.path_type is None:
        def path(value, param, ctx):
            if isinstance(value, str):
                value = annotation(value)
            elif not isinstance(value, annotation):
                raise NotImplementedError
            return coerce_cli_path(value, info, path_type=annotation, param=param, ctx=ctx)

        return path
    return None


def plain_runtime_param(descriptor) -> Any:
    """A typer ``RuntimeParam`` converting like typer's for the kinds above, else None."""
    if RuntimeParam is None:
        return None
    info, annotation = descriptor.parameter_info, descriptor.annotation
    if descriptor.file_annotation is not None or info.parser is not None or info.formats:
        return None
    if get_origin(annotation) is list:
        (item,) = get_args(annotation) or (None,)
        one = _converter(item, info) if item is str else None
        if one is None:
            return None

        def convert(value, param, ctx):
            items = value if isinstance(value, (list, tuple)) else [value]
            return [one(v, param, ctx) for v in items]
    else:
        convert = _converter(annotation, info)
        if convert is None:
            return None
    return _Plain(parameter_info=info, annotation=annotation, convert=convert)


if RuntimeParam is not None:

    @dataclass(frozen=True)
    class _Plain(RuntimeParam):
        """typer's conversion contract (None, several values) around our conversion."""

        convert: Any = None

        def _coerce_value(self, value: Any, param, ctx) -> Any:
            try:
                return self.convert(value, param, ctx)
            except _Invalid as e:
                raise BadParameter(_escape_control_characters(str(e)), ctx=ctx, param=param) from None
            except NotImplementedError:  # an unusual value (not from a command line)
                from typer._coercion import build_runtime_param

                return build_runtime_param(param.type_descriptor)._coerce_value(value, param, ctx)


def use_plain_conversion(params) -> None:
    """Give each parameter built by typer our conversion where it applies."""
    for param in params:
        descriptor = getattr(param, "type_descriptor", None)
        if descriptor is None or getattr(param, "_runtime_param", 1) is not None:
            continue
        plain = plain_runtime_param(descriptor)
        if plain is not None:
            param._runtime_param = plain


class PlainCommand(TyperCommand):
    """typer's command, its values (``--help`` included) converted by `plain_runtime_param`."""

    def parse_args(self, ctx, args):
        use_plain_conversion(self.get_params(ctx))
        return super().parse_args(ctx, args)
