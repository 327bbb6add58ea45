"""Explicit limb mappings: a TOML/JSON mapping file, or ``--limb LF=A,B,C`` options."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..core.errors import LimbMapError


def read_limb_file(path: str | Path) -> dict[str, str | list[str]]:
    """A TOML mapping: ``[limbs]`` with ``LF = "LeftHand_end"`` or ``LF = ["LeftShoulder", …]``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise LimbMapError(f"cannot read limb file: {e.strerror}", path) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise LimbMapError(f"not valid TOML: {e}", path) from None
    limbs = data.get("limbs")
    if not isinstance(limbs, dict) or not limbs:
        raise LimbMapError("expected a [limbs] table (LF = \"point\" or LF = [\"a\", \"b\"])", path)
    out: dict[str, str | list[str]] = {}
    for k, v in limbs.items():
        if isinstance(v, str) or (isinstance(v, list) and v and all(isinstance(x, str) for x in v)):
            out[k] = v
        else:
            raise LimbMapError(f"limb {k}: expected a point name or a list of names", path)
    return out


def parse_limb_options(items: list[str]) -> dict[str, str]:
    """``["LF=LeftHand_end", ...]`` → ``{"LF": "LeftHand_end"}``."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not value:
            raise LimbMapError(f"--limb expects LIMB=POINT (e.g. LF=LeftHand_end), got {item!r}")
        out[key.strip()] = value.strip()
    return out
