"""The gait vocabulary (``data/gaits.toml``), loaded once."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from .limbs import LIMBS


@dataclass(frozen=True)
class GaitExample:
    touchdown: dict[str, float]  # limb -> phase of touchdown (LH = 0)
    duty: float
    stride_leglen: float
    period_s_per_sqrt_m: float


@dataclass(frozen=True)
class GaitDefinition:
    name: str
    family: str
    description: str
    example: GaitExample
    aliases: tuple[str, ...] = ()


@lru_cache(maxsize=1)
def gaits() -> dict[str, GaitDefinition]:
    text = resources.files("mkmquad_cli").joinpath("data/gaits.toml").read_text(encoding="utf-8")
    out = {}
    for name, g in tomllib.loads(text).items():
        ex = g["example"]
        td = {k: float(ex["touchdown"][k]) for k in LIMBS}
        out[name] = GaitDefinition(
            name=name, family=g["family"], description=g["description"],
            example=GaitExample(td, float(ex["duty"]), float(ex["stride_leglen"]),
                                float(ex["period_s_per_sqrt_m"])),
            aliases=tuple(g.get("aliases", ())),
        )
    return out


GAIT_NAMES = ("walk", "amble", "pace", "trot", "canter", "transverse_gallop", "rotary_gallop",
              "half_bound", "bound", "pronk")
